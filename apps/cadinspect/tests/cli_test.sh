#!/usr/bin/env bash
# End-to-end tests of the cadinspect program: exit codes (0 success, 1 runtime failure,
# 2 bad usage or input), one-line errors naming the file and key, and the commands'
# outputs. Usage: cli_test.sh PATH_TO_CADINSPECT
set -u
source "$(dirname "$0")/harness.sh" "$@"

check() {  # check NAME EXPECTED_RC STDERR_PATTERN -- command...
  local name=$1 expected=$2 pattern=$3
  shift 4
  "$@" > "$work/out" 2> "$work/err"
  local rc=$?
  if [ "$rc" -ne "$expected" ]; then
    fail "$name: exit $rc, expected $expected"; sed 's/^/  | /' "$work/err" | head -5; return
  fi
  if [ -n "$pattern" ] && ! grep -Eq -- "$pattern" "$work/err" "$work/out"; then
    fail "$name: output lacks /$pattern/"; sed 's/^/  | /' "$work/err" | head -5; return
  fi
  if [ "$expected" -eq 2 ] && [ "$(wc -l < "$work/err")" -ne 1 ]; then
    fail "$name: an input error must be one line on stderr"; cat "$work/err"; return
  fi
  pass "$name"
}

check version 0 '^cadinspect [0-9]+\.[0-9]+' -- "$bin" version
check help 0 'simulate' -- "$bin" help
check help-command 0 '--out' -- "$bin" help render
for command in info render simulate plan pores locate turntable lens demo capture calibrate; do
  check "$command --help" 0 'Usage|OPTIONS|Options' -- "$bin" "$command" --help
done
check no-command 2 'Commands|Subcommands|SUBCOMMANDS' -- "$bin"
check unknown-command 2 'cadinspect' -- "$bin" frobnicate
check unknown-option 2 'cadinspect' -- "$bin" simulate --sample 1 --out "$work/x" --bogus

# simulate, then info and render on what it wrote
check simulate 0 'wrote' -- "$bin" simulate --sample 3 --orbit 2 --defect bolt_1:missing --random-misplaced 1 --out "$work/ds"
for f in assembly.json views.json truth.json images/v00.png images/v01.png; do
  if [ -f "$work/ds/$f" ]; then pass "simulate wrote $f"; else fail "simulate did not write $f"; fi
done
check truth-has-defect 0 '"missing"' -- grep -A2 '"bolt_1"' "$work/ds/truth.json"
check simulate-refuses-overwrite 2 'not empty.*--overwrite' -- "$bin" simulate --sample 3 --orbit 1 --out "$work/ds"
check simulate-overwrite 0 'wrote' -- "$bin" simulate --sample 3 --orbit 1 --out "$work/ds" --overwrite
check info-dataset 0 'views: 1' -- "$bin" info "$work/ds"
check info-assembly 0 'base_plate' -- "$bin" info "$work/ds/assembly.json"
check info-mesh 0 '12 triangles|triangles' -- "$bin" info "$work/ds/meshes/base_plate.stl"
check render 0 'rendered 1 view' -- "$bin" render "$work/ds" --out "$work/render" --hide bolt_2
for f in v00_shaded.png v00_depth.npy v00_depth.png v00_part_id.npy v00_part_id.png v00_triangle_id.npy v00_normal.npy; do
  if [ -s "$work/render/$f" ]; then pass "render wrote $f"; else fail "render did not write $f"; fi
done
check render-unknown-part 2 'hide.*no part named' -- "$bin" render "$work/ds" --out "$work/render2" --hide nope
check simulate-bad-defect 2 'defect' -- "$bin" simulate --sample 3 --defect nope:missing --out "$work/ds3"
check simulate-neither 2 'assembly/--sample' -- "$bin" simulate --out "$work/ds4"

# inspect and evaluate: the a contrario rule by default, the paper's on request
check inspect 0 'elements: .* nok' -- "$bin" inspect "$work/ds" --out "$work/insp"
check inspect-explanation 0 '"explanation"' -- grep '"explanation"' "$work/insp/result.json"
check inspect-rule 0 '"decision_rule": "acontrario"' -- grep '"decision_rule"' "$work/insp/result.json"
check inspect-paper 0 'matched' -- "$bin" inspect "$work/ds" --out "$work/insp_paper" --decision paper
check inspect-bad-rule 2 'decision' -- "$bin" inspect "$work/ds" --out "$work/insp2" --decision guess
check evaluate-both 0 'total \(paper\)' -- "$bin" evaluate --decision both "$work/ds"
check evaluate-decided 0 'decided .*elements, TP' -- "$bin" evaluate "$work/ds"
check evaluate-json 0 '"decided"' -- "$bin" evaluate --json "$work/ds"
cp -r "$work/ds" "$work/tol"
sed -i '0,/"inspect": true/s/"inspect": true/"inspect": true, "tolerance_mm": -1/' "$work/tol/assembly.json"
check assembly-bad-tolerance 2 'tolerance_mm.*> 0 mm' -- "$bin" inspect "$work/tol" --out "$work/insp3"

# bad input names the file and the key
cp -r "$work/ds" "$work/bad"
sed -i '0,/"inspect"/s/"inspect"/"inspekt"/' "$work/bad/assembly.json"
check missing-key 2 'assembly.json: key .parts\[0\]\.inspect.: missing required key' -- "$bin" info "$work/bad"
cp "$work/ds/assembly.json" "$work/bad/assembly.json"
printf '{"format": "cadinspect.views/1", "cameras": ' > "$work/bad/views.json"
check bad-json 2 'views.json: .*not valid JSON' -- "$bin" info "$work/bad"
check missing-file 2 'nothing.json' -- "$bin" info "$work/nothing.json"
check step-missing 2 'nope.stp' -- "$bin" info "$work/nope.stp"

# plan, then simulate from the plan
check plan 0 'wrote .*plan.json' -- "$bin" plan "$work/ds/assembly.json" --camera "$work/ds/views.json" --out "$work/plan.json"
for f in plan.json plan.html; do
  if [ -s "$work/$f" ]; then pass "plan wrote $f"; else fail "plan did not write $f"; fi
done
check plan-format 0 '"cadinspect.plan/1"' -- grep '"format"' "$work/plan.json"
check plan-refuses-overwrite 2 'plan.json.*--overwrite' -- "$bin" plan "$work/ds/assembly.json" --out "$work/plan.json"
check plan-bad-weights 2 'w_visibility' -- "$bin" plan "$work/ds/assembly.json" --out "$work/plan2.json" --weights 0.5 0.5 0.5
check plan-bad-step 2 'longitude' -- "$bin" plan "$work/ds/assembly.json" --out "$work/plan2.json" --longitude-step 0
check plan-not-json 2 'out.*json' -- "$bin" plan "$work/ds/assembly.json" --out "$work/plan.txt"
printf '{"model": "pinhole", "width": 640}' > "$work/camera.json"
check plan-bad-camera 2 'camera.json' -- "$bin" plan "$work/ds/assembly.json" --camera "$work/camera.json" --out "$work/plan3.json"
check simulate-plan 0 'wrote' -- "$bin" simulate --assembly "$work/ds/assembly.json" --plan "$work/plan.json" --out "$work/ds_plan"
views=$(grep -c '"cam_from_world"' "$work/plan.json")
images=$(ls "$work/ds_plan/images" | wc -l)
if [ "$views" -eq "$images" ] && [ "$images" -gt 0 ]; then pass "simulate --plan: one image per planned view ($images)"
else fail "simulate --plan: $images images for $views planned views"; fi
sed -i 's/"cadinspect.plan\/1"/"cadinspect.plan\/9"/' "$work/plan.json"
check simulate-bad-plan 2 'plan.json.*format' -- "$bin" simulate --assembly "$work/ds/assembly.json" --plan "$work/plan.json" --out "$work/ds_plan2"

# pores: the RoboCam loop on a small flat screen
check pores 0 'recall 1.0000, precision 1.0000' -- "$bin" pores --shape flat --width 24 --height 24 --singles 10 --clusters 2 --cluster-size 4 --out "$work/pores"
for f in result.json report.html; do
  if [ -s "$work/pores/$f" ]; then pass "pores wrote $f"; else fail "pores did not write $f"; fi
done
check pores-format 0 '"cadinspect.pores/1"' -- grep '"format"' "$work/pores/result.json"
check pores-bad-shape 2 'shape' -- "$bin" pores --shape sphere --out "$work/pores2"
check pores-bad-loop 2 'loop' -- "$bin" pores --loop fastest --out "$work/pores3"
check pores-bad-pnp-method 2 "pnp.method" -- "$bin" pores --pnp-method fastest --out "$work/pores3b"
check pores-bad-focal 2 'focal' -- "$bin" pores --focal 10 --out "$work/pores4"
check pores-bad-rotation-error 2 "rotation-error" -- "$bin" pores --rotation-error 8 4 --out "$work/pores4b"
check pores-bad-translation-error 2 "translation-error" -- "$bin" pores --translation-error -1 5 --out "$work/pores4c"
check pores-overlap-printed 0 "mean overlap with the planned window" -- "$bin" pores --shape flat --width 24 --height 24 --singles 4 --clusters 1 --cluster-size 2 --rotation-error 0 0 --out "$work/pores4d"
# locate: the paper-001 experiments on the simulated cell
check locate-assembly 0 'assemblies 1 of 1' -- "$bin" locate --simulate 3 --assemblies 1 --out "$work/locate"
check locate-format 0 '"cadinspect.locate/1"' -- grep '"format"' "$work/locate/result.json"
check locate-summary 0 'refined_max_error_mm' -- grep 'refined_max_error_mm' "$work/locate/result.json"
check locate-bad-experiment 2 'simulate' -- "$bin" locate --simulate 4 --out "$work/locate2"
check locate-refuses-overwrite 2 'not empty.*--overwrite' -- "$bin" locate --simulate 3 --assemblies 1 --out "$work/locate"
# locate on a recorded scene: a simulated one written as files, read back as a user's
rec="$work/rec"
check locate-write-sample 0 'wrote a simulated recording' -- "$bin" locate --write-sample --seed 2 --out "$rec"
for f in depth.png depth_camera.json cloud.pcd models/part_a.stl models/part_b.stl truth.json; do
  if [ -s "$rec/$f" ]; then pass "locate --write-sample wrote $f"; else fail "locate --write-sample did not write $f"; fi
done
models=(--model "$rec/models/part_a.stl" --model "$rec/models/part_b.stl")
check locate-depth 0 '2 of 2 objects recognised' -- "$bin" locate --depth "$rec/depth.png" --intrinsics "$rec/depth_camera.json" "${models[@]}" --database "$work/parts.db" --out "$work/loc-depth"
check locate-depth-poses 0 '"sensor_from_object"' -- grep '"sensor_from_object"' "$work/loc-depth/result.json"
check locate-database-written 0 '' -- test -s "$work/parts.db"
check locate-database-other-models 2 'parts.db.*models' -- "$bin" locate --cloud "$rec/cloud.pcd" --model "$rec/models/part_a.stl" --database "$work/parts.db" --out "$work/loc-x1"
check locate-no-model 2 'model' -- "$bin" locate --cloud "$rec/cloud.pcd" --out "$work/loc-x2"
check locate-two-inputs 2 'exactly one' -- "$bin" locate --cloud "$rec/cloud.pcd" --simulate 1 "${models[@]}" --out "$work/loc-x3"
check locate-depth-without-intrinsics 2 'intrinsics' -- "$bin" locate --depth "$rec/depth.png" "${models[@]}" --out "$work/loc-x4"
check locate-bad-units 2 'units' -- "$bin" locate --cloud "$rec/cloud.pcd" --units km "${models[@]}" --out "$work/loc-x5"
check locate-missing-model 2 'nope.stl' -- "$bin" locate --cloud "$rec/cloud.pcd" --model "$work/nope.stl" --out "$work/loc-x6"
check locate-model-as-cloud 2 'part_a.stl' -- "$bin" locate --cloud "$rec/models/part_a.stl" "${models[@]}" --out "$work/loc-x7"
sed 's/"fx"/"focal"/' "$rec/depth_camera.json" > "$work/bad_camera.json"
check locate-bad-intrinsics 2 'bad_camera.json.*fx' -- "$bin" locate --depth "$rec/depth.png" --intrinsics "$work/bad_camera.json" "${models[@]}" --out "$work/loc-x8"
check locate-8-bit-depth 2 'v00.png.*16-bit' -- "$bin" locate --depth "$work/ds/images/v00.png" --intrinsics "$rec/depth_camera.json" "${models[@]}" --out "$work/loc-x9"
check locate-recorded-refuses-overwrite 2 'not empty.*--overwrite' -- "$bin" locate --cloud "$rec/cloud.pcd" "${models[@]}" --out "$work/loc-depth"
# turntable: a coarse simulated turn of the clean part, then the same folder read back as a
# recorded sequence; bad usage and bad sequences are input errors.
check turntable-simulate 0 'clean: 0 defect' -- "$bin" turntable --simulate --parts clean --alpha 12 --calibration-step 30 --out "$work/tt"
check turntable-format 0 '"cadinspect.turntable_result/1"' -- grep '"format"' "$work/tt/result.json"
check turntable-summary 0 '"false_defects"' -- grep '"false_defects"' "$work/tt/result.json"
check turntable-report 0 'Precision and recall against lambda' -- grep -o 'Precision and recall against lambda' "$work/tt/report.html"
check turntable-recorded 0 'clean: 0 defect' -- "$bin" turntable --sequence "$work/tt/sequences/clean" --out "$work/tt2"
check turntable-no-input 2 'simulate' -- "$bin" turntable --out "$work/tt3"
check turntable-bad-part 2 'scratches, dent, clean' -- "$bin" turntable --simulate --parts bent --out "$work/tt4"
check turntable-missing-sequence 2 'turntable.json' -- "$bin" turntable --sequence "$work/nope" --out "$work/tt5"
check turntable-refuses-overwrite 2 'not empty.*--overwrite' -- "$bin" turntable --simulate --parts clean --alpha 12 --out "$work/tt"
# lens: a small lens planned and three simulated lenses (clean, below, above), the third
# also written as a dataset folder and read back as a recorded lens; bad usage, a bad
# guideline and a missing dataset are input errors.
lens_small=(--length 140 --width 70 --population 16 --generations 10)
check lens-simulate 0 'lens_002 \(above\): reject' -- "$bin" lens --simulate --lenses 3 "${lens_small[@]}" --write-dataset 2 --out "$work/ln"
cp "$work/out" "$work/ln.log"
check lens-clean-accepted 0 'lens_000 \(clean\): accept, 0 defect' -- cat "$work/ln.log"
check lens-format 0 '"cadinspect.lens_result/1"' -- grep '"format"' "$work/ln/result.json"
check lens-summary 0 '"ilp_bound"' -- grep '"ilp_bound"' "$work/ln/result.json"
check lens-report 0 'Aspect images' -- grep -o 'Aspect images' "$work/ln/report.html"
check lens-recorded 0 'lens_002: reject, 1 defect.*1 of 1 true' -- "$bin" lens --dataset "$work/ln/dataset/lens_002" --out "$work/ln2"
check lens-no-input 2 'simulate' -- "$bin" lens --out "$work/ln3"
sed 's/"max_linear_mm": 2.0/"max_linear_mm": -2.0/' "$(dirname "$0")/../../../data/lens/guideline.json" > "$work/bad_guideline.json"
check lens-bad-guideline 2 'bad_guideline.json.*zones.yellow.max_linear_mm' -- "$bin" lens --simulate --guideline "$work/bad_guideline.json" --out "$work/ln4"
check lens-missing-dataset 2 'lens.json' -- "$bin" lens --dataset "$work/nope" --out "$work/ln5"
check lens-refuses-overwrite 2 'not empty.*--overwrite' -- "$bin" lens --dataset "$work/ln/dataset/lens_002" --out "$work/ln2"
check pores-export 0 'wrote' -- "$bin" pores --shape flat --width 24 --height 24 --singles 10 --clusters 2 --cluster-size 4 --export "$work/mold" --out "$work/pores5"
for f in nominal/pores.json nominal/flat.stl printed/pores.json printed/flat.stl; do
  if [ -s "$work/mold/$f" ]; then pass "pores --export wrote $f"; else fail "pores --export did not write $f"; fi
done
check pores-from-files 0 'recall 1.0000, precision 1.0000' -- "$bin" pores --pore-list "$work/mold/nominal/pores.json" --printed "$work/mold/printed/pores.json" --out "$work/pores6"
check pores-printed-alone 2 'printed' -- "$bin" pores --printed "$work/mold/printed/pores.json" --out "$work/pores7"
sed 's/"cadinspect.pore-list\/1"/"cadinspect.pore-list\/0"/' "$work/mold/nominal/pores.json" > "$work/mold/nominal/bad.json"
check pores-bad-list 2 'bad.json.*format' -- "$bin" pores --pore-list "$work/mold/nominal/bad.json" --out "$work/pores8"
check pores-refuses-overwrite 2 'not empty.*--overwrite' -- "$bin" pores --shape flat --width 24 --height 24 --out "$work/pores"

shared=${CADINSPECT_SHARED_DIR:-$(dirname "$0")/../../../../shared}
if [ -f "$shared/data/cad/as1-oc-214.stp" ]; then
  check info-step 0 'bolt|nut' -- "$bin" info "$shared/data/cad/as1-oc-214.stp"
else
  echo "skip info-step: $shared/data/cad not found"
fi
mug="$shared/data/pointclouds/table_scene_mug_stereo_textured.pcd"
if [ -f "$mug" ]; then
  # PCL's mug scene (metres, the camera's frame): the table found, the mug its one cluster, not part A.
  check locate-mug-scene 0 '0 of 1 objects recognised, 1 clusters' -- "$bin" locate --cloud "$mug" --units m --model "$rec/models/part_a.stl" --out "$work/loc-mug"
else
  echo "skip locate-mug-scene: $mug not found"
fi

cube_seq="$shared/data/video-dev/cube_seq"
if [ -d "$cube_seq" ]; then
  # The hand-held mode on ViSP's real cube sequence: every frame tracked, both parts ok.
  check track-cube-seq 0 '100 frames, 0 lost, [0-9]+ inspected' -- "$bin" track "$cube_seq" --out "$work/track"
  check track-poses 0 '"cadinspect.track/1"' -- grep '"format"' "$work/track/poses.json"
  check track-photometric-points 0 '"photometric_points": [1-9]' -- grep -m1 '"photometric_points": [1-9]' "$work/track/poses.json"
  check track-result-ok 0 '"inspected_frames"' -- grep '"inspected_frames"' "$work/track/result.json"
  for f in report.html overlay.mp4; do
    if [ -s "$work/track/$f" ]; then pass "track wrote $f"; else fail "track did not write $f"; fi
  done
  check track-refuses-overwrite 2 'not empty.*--overwrite' -- "$bin" track "$cube_seq" --out "$work/track"
else
  echo "skip track-cube-seq: $cube_seq not found"
fi
check simulate-sequence 0 'hand-held sequence of 12 frames' -- "$bin" simulate --sample 3 --orbit 1 --sequence 12 --defect bolt_1:missing --jerk 6 --out "$work/seq"
check simulate-sequence-truth 0 '"cadinspect.sequence_truth/1"' -- grep '"format"' "$work/seq/truth.json"
check track-simulated 0 '12 frames' -- "$bin" track "$work/seq" --out "$work/seqtrack" --inspect-every 3
# --live: one JSON object a line on stdout, one per frame, then the decisions; the
# missing bolt is sent guidance until it is decided.
"$bin" track "$work/seq" --out "$work/seqlive" --inspect-every 3 --live --no-video > "$work/live.out" 2> "$work/live.err"
rc=$?
lines=$(wc -l < "$work/live.out")
frames=$(grep -c '^{.*"type":"frame"' "$work/live.out")
finals=$(grep -c '^{.*"type":"final"' "$work/live.out")
if [ $rc -eq 0 ] && [ "$lines" -eq 13 ] && [ "$frames" -eq 12 ] && [ "$finals" -eq 1 ] && [ "$(tail -1 "$work/live.out" | grep -c '"type":"final"')" -eq 1 ]; then
  pass "track --live prints 12 frame lines and a final line"
else
  fail "track --live: exit $rc, $lines lines, $frames frame lines, $finals final lines"; head -3 "$work/live.err"
fi
if grep -q '"name":"bolt_1","reason":"[a-z ]*","state":"nok"' "$work/live.out"; then
  pass "track --live calls the missing bolt nok as the frames arrive"
else
  fail "track --live never calls the missing bolt nok"; head -c 600 "$work/live.out"
fi
# No frame good enough to inspect (quality 1 is never reached): every element stays
# undecided, and each frame's guidance leads to a viewpoint for each of them.
"$bin" track "$work/seq" --out "$work/seqguide" --min-quality 1 --live --no-video > "$work/guide.out" 2> "$work/guide.err"
guided=$(grep '"type":"frame"' "$work/guide.out" | head -1 | grep -o '"viewpoint":"' | wc -l)
undecided=$(grep '"type":"frame"' "$work/guide.out" | head -1 | grep -o '"state":"undecided"' | wc -l)
if [ "$undecided" -gt 0 ] && [ "$guided" -eq "$undecided" ]; then
  pass "track --live guides each undecided element ($guided)"
else
  fail "track --live: $guided guided of $undecided undecided elements"; head -c 600 "$work/guide.out"
fi
[ ! -e "$work/seqlive/overlay.mp4" ] && pass "track --no-video writes no video" || fail "track --no-video wrote a video"
check plan-for-sequence 0 'wrote .*plan.json' -- "$bin" plan "$work/seq/assembly.json" --camera "$work/ds/views.json" --out "$work/seqplan.json"
check track-with-plan 0 '12 frames' -- "$bin" track "$work/seq" --out "$work/seqplanned" --plan "$work/seqplan.json" --no-video
sed 's/"element": *"bolt_1"/"element": "no_such_part"/' "$work/seqplan.json" > "$work/badplan.json"
check track-plan-unknown-element 2 'badplan.json: key .views\[[0-9]+\].serves\[[0-9]+\].element.*no_such_part' -- "$bin" track "$work/seq" --out "$work/seqbadplan" --plan "$work/badplan.json"
check simulate-bad-occlude 2 'occlude.*FIRST:LAST' -- "$bin" simulate --sample 3 --orbit 1 --sequence 12 --occlude 3-5 --out "$work/seq2"
mkdir -p "$work/badseq"
cp "$work/ds/assembly.json" "$work/badseq/" && cp -r "$work/ds/meshes" "$work/badseq/"
echo '{"format": "cadinspect.sequence/1", "camera": {"model": "pinhole", "width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 32, "cy": 24, "distortion": [0, 0, 0, 0, 0]}, "first_cam_from_world": [1,0,0,0, 0,1,0,0, 0,0,1,300, 0,0,0,1], "frames": ["frames/0.png"]}' > "$work/badseq/sequence.json"
check track-missing-frame 2 'sequence.json: key .frames\[0\].*not found' -- "$bin" track "$work/badseq" --out "$work/track2"
check track-not-a-folder 2 'sequence folder' -- "$bin" track "$work/nothing" --out "$work/track3"
check track-bad-photometric-weight 2 'photometric_weight.*expected >= 0' -- "$bin" track "$work/seq" --out "$work/track4" --photometric-weight -1
# calibrate on simulated chessboard images (the truth: camera_truth.json)
check simulate-boards 0 'wrote 8 board images' -- "$bin" simulate --boards 8 --out "$work/cal"
check calibrate 0 'wrote .*camera.json: fx' -- "$bin" calibrate --images "$work/cal/boards" --board 9x6:25mm --out "$work/cal/camera.json"
if python3 - "$work/cal/camera.json" "$work/cal/camera_truth.json" << 'PY'
import json, sys
got, want = (json.load(open(f))["camera"] for f in sys.argv[1:3])
bad = [k for k in ("fx", "fy", "cx", "cy") if abs(got[k] / want[k] - 1) > 0.005]
rms = json.load(open(sys.argv[1]))["rms_px"]
sys.exit(1 if bad or rms > 0.1 else 0)
PY
then pass "calibrate: fx fy cx cy within 0.5 %, RMS under 0.1 px"; else fail "calibrate: intrinsics or RMS off"; fi
check plan-with-calibrated-camera 0 'wrote .*calplan.json' -- "$bin" plan "$work/ds/assembly.json" --camera "$work/cal/camera.json" --out "$work/calplan.json"
check calibrate-refuses-overwrite 2 'camera.json: exists' -- "$bin" calibrate --images "$work/cal/boards" --board 9x6:25mm --out "$work/cal/camera.json"
check calibrate-bad-board 2 '--board.*9x6:25mm' -- "$bin" calibrate --images "$work/cal/boards" --board 9by6 --out "$work/cal/c2.json"
check calibrate-no-board-found 1 'found in 0 of' -- "$bin" calibrate --images "$work/ds/images" --board 9x6:25mm --out "$work/cal/c3.json"

finish
