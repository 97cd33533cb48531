# Shared by the shell tests: `source harness.sh "$@"` after `set -u`. Gives $bin (the
# cadinspect program, the first argument), a $work folder removed at exit, pass NAME /
# fail NAME counters and finish (prints 'N passed, N failed' and sets the exit code).
bin=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
passed=0
failed=0
pass() { echo "ok   $1"; passed=$((passed + 1)); }
fail() { echo "FAIL $1"; failed=$((failed + 1)); }
finish() {
  echo "$passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}
