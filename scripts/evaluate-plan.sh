#!/bin/bash
# Planned views against hand-placed views (issue 4's acceptance check).
#
# For each assembly - the procedural samples of seeds 1-3 (hand-placed: the 4-view orbit
# the demo used before planning) and the three blender-dev plates (hand-placed: their
# datasets' own views.json, taken from assembly.json alone) - it plans the views with
# `cadinspect plan`, simulates the station from the plan and from the hand-placed views
# with the same random defects (one missing, one misplaced, one wrong part per seed), and
# scores both with `cadinspect evaluate`. Prints one line per assembly and a total.
#
#   scripts/evaluate-plan.sh [build/apps/cadinspect/cadinspect] [seeds per assembly (3)]
set -euo pipefail
BIN=${1:-build/apps/cadinspect/cadinspect}
PLAN_ARGS=${PLAN_ARGS:-}  # extra options of `cadinspect plan`, e.g. PLAN_ARGS="--k 3"
SEEDS=${2:-3}
SHARED=${CADINSPECT_SHARED_DIR:-../shared}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

declare -a NAMES ASSEMBLY HAND CAMERA
for s in 1 2 3; do NAMES+=("sample_$s"); ASSEMBLY+=("--sample $s"); HAND+=("--orbit 4"); CAMERA+=(""); done
for d in d1 d2 d3; do
  folder="$SHARED/data/blender-dev/plate_${d}_ok"
  [ -d "$folder" ] || { echo "evaluate-plan: $folder absent, blender plates skipped" >&2; break; }
  NAMES+=("plate_$d"); ASSEMBLY+=("--assembly $folder/assembly.json"); HAND+=("--views $folder/views.json")
  CAMERA+=("--camera $folder/views.json")  # plan for the camera the hand-placed views use
done

score() {  # score <datasets...>: "F uninspectable elements"
  "$BIN" evaluate --json "$@" | /usr/bin/python3 -c '
import json, sys
m = json.load(sys.stdin)
print("%.3f %d %d" % (m["f_score"], m["uninspectable"], m["elements"]))'
}

printf "%-10s %6s %6s %8s %8s %8s %8s\n" assembly views_p views_h F_plan F_hand unins_p unins_h
all_plan=() all_hand=()
for i in "${!NAMES[@]}"; do
  name=${NAMES[$i]}
  plan_args=(${ASSEMBLY[$i]})
  [ "${plan_args[0]}" = "--assembly" ] && plan_target=${plan_args[1]} || plan_target=""
  if [ -n "$plan_target" ]; then
    "$BIN" plan "$plan_target" ${CAMERA[$i]} $PLAN_ARGS --out "$WORK/$name.plan.json" >/dev/null
  else
    # The sample has no assembly.json of its own: write one with a one-view simulation.
    "$BIN" simulate ${ASSEMBLY[$i]} --orbit 1 --out "$WORK/$name.cad" >/dev/null
    "$BIN" plan "$WORK/$name.cad/assembly.json" $PLAN_ARGS --out "$WORK/$name.plan.json" >/dev/null
  fi
  plan_sets=() hand_sets=()
  for seed in $(seq 1 "$SEEDS"); do
    defects=(--random-missing 1 --random-misplaced 1 --random-wrong 1 --seed "$seed")
    "$BIN" simulate ${ASSEMBLY[$i]} --plan "$WORK/$name.plan.json" "${defects[@]}" --out "$WORK/plan/${name}_$seed" >/dev/null
    "$BIN" simulate ${ASSEMBLY[$i]} ${HAND[$i]} "${defects[@]}" --out "$WORK/hand/${name}_$seed" >/dev/null
    plan_sets+=("$WORK/plan/${name}_$seed") hand_sets+=("$WORK/hand/${name}_$seed")
  done
  read -r fp up n <<<"$(score "${plan_sets[@]}")"
  read -r fh uh _ <<<"$(score "${hand_sets[@]}")"
  vp=$(/usr/bin/python3 -c "import json;print(len(json.load(open('$WORK/$name.plan.json'))['views']))")
  vh=$(/usr/bin/python3 -c "import json;print(len(json.load(open('${hand_sets[0]}/views.json'))['views']))")
  printf "%-10s %6s %6s %8s %8s %8s %8s\n" "$name" "$vp" "$vh" "$fp" "$fh" "$up" "$uh"
  all_plan+=("${plan_sets[@]}") all_hand+=("${hand_sets[@]}")
done
read -r fp up n <<<"$(score "${all_plan[@]}")"
read -r fh uh _ <<<"$(score "${all_hand[@]}")"
printf "%-10s %6s %6s %8s %8s %8s %8s   (%s elements each)\n" all "" "" "$fp" "$fh" "$up" "$uh" "$n"
