#!/usr/bin/env bash
# Opens report.html in headless Chromium (issue 3, "Done when"): simulates a dataset,
# inspects it with --history, takes a screenshot of the report and dumps its DOM, and
# checks the page shows one row per inspected element, the screenshot is a real image,
# and the history database holds the run. Fails (does not skip) without Chromium:
# scripts/setup-deps.sh installs it. Usage: report_chromium_test.sh PATH_TO_CADINSPECT
set -u
source "$(dirname "$0")/harness.sh" "$@"

chromium=${CADINSPECT_CHROMIUM:-$(command -v chromium || command -v chromium-browser || true)}
if [ -z "$chromium" ]; then
  echo "FAIL chromium not found: install it with scripts/setup-deps.sh (Debian package chromium)"
  exit 1
fi

if ! "$bin" simulate --sample 3 --orbit 2 --defect bolt_1:missing --random-misplaced 1 --out "$work/ds" > "$work/sim.out" 2>&1; then
  fail "simulate"; cat "$work/sim.out"; exit 1
fi
if ! "$bin" inspect "$work/ds" --out "$work/out" --history "$work/history.sqlite" --serial SN-42 > "$work/inspect.out" 2>&1; then
  fail "inspect"; cat "$work/inspect.out"; exit 1
fi
elements=$(sed -nE 's/^([0-9]+) elements:.*/\1/p' "$work/inspect.out")
if [ -n "$elements" ] && [ "$elements" -gt 0 ]; then pass "inspect reports $elements elements"; else fail "inspect printed no element count"; cat "$work/inspect.out"; exit 1; fi
[ -s "$work/out/report.html" ] && pass "inspect wrote report.html" || fail "inspect did not write report.html"

# Chromium's flags: no sandbox (containers, root), no GPU, no network or updates, a
# throw-away profile. timeout guards against a browser that does not exit.
flags=(--headless --no-sandbox --disable-gpu --disable-background-networking --disable-component-update
       --no-first-run --disable-sync --disable-dev-shm-usage --hide-scrollbars)
url="file://$work/out/report.html"
timeout 120 "$chromium" "${flags[@]}" --user-data-dir="$work/profile1" --window-size=1280,2000 \
  --screenshot="$work/shot.png" "$url" > "$work/shot.log" 2>&1
rc=$?
if [ $rc -ne 0 ] || [ ! -f "$work/shot.png" ]; then
  fail "chromium screenshot (exit $rc)"; tail -5 "$work/shot.log" | sed 's/^/  | /'
else
  size=$(stat -c %s "$work/shot.png")
  # A PNG starts with \x89PNG; a blank 1280x2000 page compresses to a few kB, the
  # report (table and view images) to far more.
  if [ "$(head -c 4 "$work/shot.png" | od -An -c | tr -d ' ')" = "211PNG" ] && [ "$size" -gt 10000 ]; then
    pass "screenshot is a PNG of $size bytes"
  else
    fail "screenshot is not a non-trivial PNG ($size bytes)"
  fi
  if [ -n "${CADINSPECT_KEEP_SCREENSHOT:-}" ]; then cp "$work/shot.png" "$CADINSPECT_KEEP_SCREENSHOT"; fi
fi

timeout 120 "$chromium" "${flags[@]}" --user-data-dir="$work/profile2" --dump-dom "$url" > "$work/dom.html" 2> "$work/dom.log"
rc=$?
rows=$(grep -o '<tr class="element"' "$work/dom.html" | wc -l)
if [ $rc -eq 0 ] && [ "$rows" -eq "$elements" ]; then
  pass "the rendered page shows one row per element ($rows)"
else
  fail "the rendered page shows $rows element rows, expected $elements (chromium exit $rc)"; tail -5 "$work/dom.log" | sed 's/^/  | /'
fi
# The page as Chromium parsed it: one view image per view (--orbit 2), a close-up per
# view for each non-conforming element, nothing external.
images=$(grep -o '<img class="view"' "$work/dom.html" | wc -l)
[ "$images" -eq 2 ] && pass "the page has one view image per view" || fail "the page has $images view images, expected 2"
closeups=$(grep -o '<img alt="close-up of ' "$work/dom.html" | wc -l)
[ "$closeups" -ge 1 ] && pass "the page has close-ups of the non-conforming elements ($closeups)" || fail "the page has no close-up"
if grep -qE 'https?://|src="file' "$work/dom.html"; then fail "the page refers to external resources"; else pass "the page is self-contained"; fi
# Non-conforming elements first: bolt_1 is missing, so the first row is not ok.
first=$(grep -o '<tr class="element">.*' "$work/dom.html" | head -1 | grep -oE 'badge (ok|nok|uninspectable)' | head -1)
[ "$first" != "badge ok" ] && [ -n "$first" ] && pass "a non-conforming element comes first ($first)" || fail "the first row is '$first'"

# The history database holds what the run decided (sqlite3, when the shell is installed).
if command -v sqlite3 > /dev/null; then
  runs=$(sqlite3 "$work/history.sqlite" "SELECT count(*) FROM runs WHERE serial = 'SN-42'")
  decided=$(sqlite3 "$work/history.sqlite" "SELECT count(*) FROM decisions")
  bolt=$(sqlite3 "$work/history.sqlite" "SELECT decision FROM decisions WHERE element = 'bolt_1'")
  if [ "$runs" = 1 ] && [ "$decided" = "$elements" ] && [ "$bolt" != ok ] && [ -n "$bolt" ]; then
    pass "history holds the run ($decided decisions, bolt_1 $bolt)"
  else
    fail "history: $runs runs, $decided decisions, bolt_1 '$bolt'"
  fi
else
  echo "skip history check: no sqlite3 shell"
fi

# The hand-held mode's report (issue 18): track a simulated sequence, open report.html,
# and check that Chromium plays its overlay video (the page's own status line turns
# "playable" on the video's loadeddata event), shows one row per element and one image
# per inspected frame, and the tracking-quality plot.
if ! "$bin" simulate --sample 3 --orbit 1 --sequence 30 --defect bolt_1:missing --out "$work/seq" > "$work/seqsim.out" 2>&1; then
  fail "simulate --sequence"; cat "$work/seqsim.out"; exit 1
fi
if ! "$bin" track "$work/seq" --out "$work/track" > "$work/track.out" 2>&1; then
  fail "track"; cat "$work/track.out"; exit 1
fi
video=$(ls "$work/track" | grep -E '^overlay\.(mp4|webm|avi)$' | head -1)
[ "$video" = overlay.mp4 ] && pass "track wrote overlay.mp4" || fail "track wrote '$video', expected overlay.mp4"
inspected=$(sed -nE 's/.* ([0-9]+) inspected;.*/\1/p' "$work/track.out")
url="file://$work/track/report.html"
timeout 120 "$chromium" "${flags[@]}" --user-data-dir="$work/profile3" --virtual-time-budget=10000 --dump-dom "$url" \
  > "$work/track-dom.html" 2> "$work/track-dom.log"
rc=$?
if [ $rc -eq 0 ] && grep -q 'data-state="playable"' "$work/track-dom.html"; then
  pass "Chromium plays the overlay video ($(grep -o 'playable: [0-9][^<]*' "$work/track-dom.html" | head -1))"
else
  fail "Chromium did not play the overlay video (exit $rc): $(grep -o 'id="video-status"[^<]*' "$work/track-dom.html")"
fi
rows=$(grep -o '<tr class="element"' "$work/track-dom.html" | wc -l)
[ "$rows" -eq 8 ] && pass "the track report shows one row per element (8)" || fail "the track report shows $rows element rows, expected 8"
frames=$(grep -o '<img class="frame"' "$work/track-dom.html" | wc -l)
if [ -n "$inspected" ] && [ "$frames" -eq "$inspected" ] && [ "$frames" -gt 0 ]; then
  pass "the track report shows each inspected frame ($frames)"
else
  fail "the track report shows $frames frames, $inspected inspected"
fi
grep -q '<svg class="quality"' "$work/track-dom.html" && pass "the track report plots the tracking quality" || fail "no quality plot"
first=$(grep -o '<tr class="element">.*' "$work/track-dom.html" | head -1 | grep -oE 'badge (ok|nok|uninspectable)' | head -1)
[ "$first" = "badge nok" ] && pass "the missing bolt's row comes first ($first)" || fail "the first row is '$first'"
timeout 120 "$chromium" "${flags[@]}" --user-data-dir="$work/profile4" --window-size=1280,2000 \
  --screenshot="$work/track-shot.png" "$url" > "$work/track-shot.log" 2>&1
size=$(stat -c %s "$work/track-shot.png" 2> /dev/null || echo 0)
if [ "$(head -c 4 "$work/track-shot.png" 2> /dev/null | od -An -c | tr -d ' ')" = "211PNG" ] && [ "$size" -gt 10000 ]; then
  pass "the track report's screenshot is a PNG of $size bytes"
else
  fail "the track report's screenshot is not a non-trivial PNG ($size bytes)"
fi

finish
