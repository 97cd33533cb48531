// Process-wide memory settings for programs that handle large images repeatedly.
//
// glibc's malloc returns blocks above its mmap threshold (a few MB) to the system on
// free, so every 1920x1080 float image allocated again costs fresh, zeroed pages: page
// faults, which on the developers' virtual machines serialise across threads (the
// inspection of one view took 130 ms with two threads against 105 ms with one; 58 ms
// with this setting, docs/BENCHMARKS.md). KeepLargeBlocksForReuse raises the mmap
// threshold to glibc's maximum (32 MB) and keeps freed memory in the heap for reuse
// (trim threshold 512 MB): the process's resident size stays at its high-water mark.
#pragma once

namespace cadinspect {

// Returns false where the C library has no such settings (not glibc) or refused them.
bool KeepLargeBlocksForReuse();

}  // namespace cadinspect
