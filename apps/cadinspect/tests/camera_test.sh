#!/usr/bin/env bash
# `cadinspect capture` against Aravis's fake GigE Vision camera (arv-fake-gv-camera-0.8,
# aravis-tools) on the loopback: a dataset that `info` reads, a wrong camera id (exit 2,
# named), a camera that disappears mid-acquisition (exit 1, no dataset left behind).
# Skipped (exit 77) without the fake camera or without Aravis in the build.
# Usage: camera_test.sh PATH_TO_CADINSPECT SHARED_DIR
set -u
source "$(dirname "$0")/harness.sh" "$@"
shared=$2
if ! command -v arv-fake-gv-camera-0.8 > /dev/null; then echo "skip: arv-fake-gv-camera-0.8 not installed (aravis-tools)"; exit 77; fi
if ! "$bin" capture --help > /dev/null 2>&1; then echo "skip: no capture command"; exit 77; fi

fake_pid=
start_fake() {  # a fake camera for at most 120 s, serial $1
  timeout 120 arv-fake-gv-camera-0.8 -i 127.0.0.1 -s "$1" > "$work/fake.log" 2>&1 &
  fake_pid=$!
  sleep 1
}
stop_fake() { [ -n "$fake_pid" ] && kill "$fake_pid" 2> /dev/null; wait "$fake_pid" 2> /dev/null; fake_pid=; }
trap 'stop_fake; rm -rf "$work"' EXIT

# A small assembly (a box) and the fake camera's 512 x 512 intrinsics.
mkdir -p "$work/asm/meshes"
cat > "$work/asm/meshes/box.obj" << 'OBJ'
v -10 -10 -10
v 10 -10 -10
v 10 10 -10
v -10 10 -10
v -10 -10 10
v 10 -10 10
v 10 10 10
v -10 10 10
f 1 3 2
f 1 4 3
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
OBJ
cat > "$work/asm/assembly.json" << 'JSON'
{"format": "cadinspect.assembly/1", "name": "box", "units": "mm",
 "parts": [{"name": "box", "mesh": "meshes/box.obj", "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": true}]}
JSON
echo '{"format": "cadinspect.camera_calibration/1", "camera": {"model": "pinhole", "width": 512, "height": 512, "fx": 600, "fy": 600, "cx": 255.5, "cy": 255.5, "distortion": [0, 0, 0, 0, 0]}}' > "$work/camera.json"
for i in $(seq 0 399); do echo "[1,0,0,0, 0,-1,0,0, 0,0,-1,$((300 + i)), 0,0,0,1]"; done > "$work/poses.jsonl"

check() {  # check NAME EXPECTED_RC PATTERN -- command...
  local name=$1 expected=$2 pattern=$3
  shift 4
  "$@" > "$work/out" 2> "$work/err"
  local rc=$?
  if [ "$rc" -ne "$expected" ]; then fail "$name: exit $rc, expected $expected"; sed 's/^/  | /' "$work/err" | head -5; return; fi
  if [ -n "$pattern" ] && ! grep -Eq -- "$pattern" "$work/err" "$work/out"; then
    fail "$name: output lacks /$pattern/"; sed 's/^/  | /' "$work/err" "$work/out" | head -5; return
  fi
  pass "$name"
}

start_fake CADCLI1
capture=("$bin" capture --camera aravis:127.0.0.1 --assembly "$work/asm/assembly.json" --intrinsics "$work/camera.json" --timeout-ms 300)
check capture-count-5 0 'wrote .* 5 views from camera Aravis-Fake-CADCLI1' -- "${capture[@]}" --count 5 --pose-from "$work/poses.jsonl" --exposure 2000 --out "$work/ds"
check info-reads-it 0 'views: 5' -- "$bin" info "$work/ds"
check capture-by-serial 0 'wrote .* 2 views' -- "$bin" capture --camera aravis:CADCLI1 --assembly "$work/asm/assembly.json" --intrinsics "$work/camera.json" --count 2 --pose-from - --out "$work/ds_serial" < "$work/poses.jsonl"
check capture-bracket 0 'wrote .* 6 views' -- "${capture[@]}" --count 3 --bracket 1000,8000 --pose-from "$work/poses.jsonl" --out "$work/ds_bracket"
check bracket-ids 0 'v02_e2' -- "$bin" info "$work/ds_bracket"
check wrong-id 2 "aravis:NO-SUCH-42.*no camera" -- "$bin" capture --camera aravis:NO-SUCH-42 --assembly "$work/asm/assembly.json" --intrinsics "$work/camera.json" --count 2 --pose-from "$work/poses.jsonl" --out "$work/ds_wrong"
check wrong-camera-kind 2 '--camera.*aravis or aravis:ID' -- "${capture[@]/aravis:127.0.0.1/usb}" --count 2 --pose-from "$work/poses.jsonl" --out "$work/ds_kind"
echo '{"model": "pinhole", "width": 640, "height": 480, "fx": 600, "fy": 600, "cx": 319.5, "cy": 239.5, "distortion": [0, 0, 0, 0, 0]}' > "$work/wrong_size.json"
check intrinsics-wrong-size 2 'wrong_size.json: key .width.*512 x 512' -- "$bin" capture --camera aravis:127.0.0.1 --assembly "$work/asm/assembly.json" --intrinsics "$work/wrong_size.json" --count 2 --pose-from "$work/poses.jsonl" --out "$work/ds_size"
check poses-run-out 2 'poses.jsonl: key .line 401.' -- "${capture[@]}" --count 401 --pose-from "$work/poses.jsonl" --out "$work/ds_short"
[ ! -e "$work/ds_wrong" ] && [ ! -e "$work/ds_size" ] && [ ! -e "$work/ds_short" ] && pass "failed captures leave no folder" || fail "a failed capture left a folder"
# track live: the fake camera's frames show no assembly, so they are tracked as lost, and
# the command still writes its outputs.
echo '[1,0,0,0, 0,-1,0,0, 0,0,-1,300, 0,0,0,1]' > "$work/first_pose.json"
check track-live 0 '"type":"final"' -- "$bin" track --camera aravis:127.0.0.1 --intrinsics "$work/camera.json" --first-pose "$work/first_pose.json" --assembly "$work/asm/assembly.json" --frames 5 --live --no-video --out "$work/live"
[ "$(grep -c '"type":"frame"' "$work/out")" -eq 5 ] && pass "track-live: 5 frame lines" || fail "track-live: $(grep -c '"type":"frame"' "$work/out") frame lines"
[ -f "$work/live/poses.json" ] && [ -f "$work/live/result.json" ] && pass "track-live wrote poses.json, result.json" || fail "track-live outputs"
check track-live-needs-intrinsics 2 '--intrinsics.*expected with --camera' -- "$bin" track --camera aravis:127.0.0.1 --first-pose "$work/first_pose.json" --assembly "$work/asm/assembly.json" --out "$work/live2"
# calibrate live: the fake camera shows no chessboard, which calibrate says (exit 1).
check calibrate-live-no-board 1 'found in 0 of 3' -- "$bin" calibrate --camera aravis:127.0.0.1 --count 3 --interval 0 --board 9x6:25mm --out "$work/live_camera.json"
# The camera disappears mid-acquisition (400 views at the fake camera's 25 frames a second).
( sleep 2; stop_fake ) &
"${capture[@]}" --count 400 --pose-from "$work/poses.jsonl" --out "$work/ds_gone" > "$work/out" 2> "$work/err"
rc=$?
wait
[ "$rc" -eq 1 ] && grep -q 'camera Aravis-Fake-CADCLI1: no frame' "$work/err" && pass "camera gone: exit 1, named" || { fail "camera gone: exit $rc"; head -3 "$work/err"; }
[ ! -e "$work/ds_gone" ] && [ -z "$(ls -A "$work" | grep -i 'ds_gone')" ] && pass "camera gone: no half-written dataset" || fail "camera gone: a dataset was left"
finish
