#include "cadinspect/util/memory.h"

#include <cstdlib>  // defines __GLIBC__ where it is glibc

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace cadinspect {

bool KeepLargeBlocksForReuse() {
#if defined(__GLIBC__)
  constexpr int kMmapThreshold = 32 * 1024 * 1024;   // glibc's largest (HEAP_MAX_SIZE / 2 on 64 bits)
  constexpr int kTrimThreshold = 512 * 1024 * 1024;  // freed memory kept below this
  constexpr int kTopPad = 64 * 1024 * 1024;          // heap grown by this much at a time
  return mallopt(M_MMAP_THRESHOLD, kMmapThreshold) == 1 && mallopt(M_TRIM_THRESHOLD, kTrimThreshold) == 1 &&
         mallopt(M_TOP_PAD, kTopPad) == 1;
#else
  return false;
#endif
}

}  // namespace cadinspect
