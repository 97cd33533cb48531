#!/usr/bin/env bash
# Runs every fuzzer in a folder for a bounded time each, seeded with the matching corpus
# from fuzz/corpus/<name>/ (copied, so the repository's seeds are not modified).
# Usage: scripts/run-fuzzers.sh FUZZ_BIN_DIR SECONDS
set -euo pipefail
bin_dir=$1
seconds=${2:-60}
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
status=0
export LSAN_OPTIONS="suppressions=$root/scripts/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
for fuzzer in "$bin_dir"/*_fuzz; do
  name=$(basename "$fuzzer")
  corpus="$work/$name"
  mkdir -p "$corpus"
  if [ -d "$root/fuzz/corpus/$name" ]; then cp "$root/fuzz/corpus/$name"/* "$corpus"/ 2>/dev/null || true; fi
  echo "== $name for ${seconds}s"
  if ! "$fuzzer" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 \
      -artifact_prefix="$work/$name-" "$corpus" > "$work/$name.log" 2>&1; then
    echo "   FAILED: see $work/$name.log and the crash input $work/$name-*"
    tail -20 "$work/$name.log"
    status=1
  else
    grep -E "^#[0-9]+.*DONE|Done [0-9]+ runs" "$work/$name.log" | tail -1 || true
  fi
done
exit $status
