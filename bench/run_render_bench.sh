#!/usr/bin/env bash
# Renders the ~1M-triangle benchmark scene with cadinspect (render_bench: the default
# Render, which rasterises this undistorted view, then --raycast, the Embree ray caster)
# and casts the same pixel rays through Open3D's RaycastingScene (open3d_raycast.py),
# which compares its hit distances with the default Render's depth; then prints a table.
#
# Usage: bench/run_render_bench.sh [BUILD_DIR] [RUNS]
#   BUILD_DIR: a configured Release build folder (default: build-render); render_bench
#              is (re)built in it. RUNS: timed runs of each, after 3 warm-up runs (15).
# Needs Debian's python3-open3d (for /usr/bin/python3) and gcc for the mask shim.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build-render}
runs=${2:-15}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

cmake --build "$build" --target render_bench -j"$(nproc)" > "$work/build.log" || {
  cat "$work/build.log"; exit 1; }
gcc -O2 -shared -fPIC "$root/bench/open3d_mask_shim.c" -o "$work/open3d_mask_shim.so" -ldl

echo "== cadinspect render_bench (default Render: rasteriser)"
"$build/bench/render_bench" --runs "$runs" --compare --dump-rays "$work/rays.npy" | tee "$work/ours.txt"
echo "== cadinspect render_bench --raycast (Embree ray caster)"
"$build/bench/render_bench" --runs "$runs" --raycast | tee "$work/raycast.txt"
echo "== Open3D RaycastingScene.cast_rays (same rays, same mesh)"
LD_PRELOAD="$work/open3d_mask_shim.so" /usr/bin/python3 "$root/bench/open3d_raycast.py" \
  "$work/rays.npy" --runs "$runs" | tee "$work/open3d.txt"

get() { grep "^$1=" "$2" | head -1 | cut -d= -f2; }
ours_wall=$(get render_median_s "$work/ours.txt")
ours_cpu=$(get render_cpu_median_s "$work/ours.txt")
ray_wall=$(get render_median_s "$work/raycast.txt")
ray_cpu=$(get render_cpu_median_s "$work/raycast.txt")
theirs_wall=$(get open3d_median_s "$work/open3d.txt")
theirs_cpu=$(get open3d_cpu_median_s "$work/open3d.txt")
agree=$(get agree_fraction "$work/open3d.txt")
echo
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"
printf '| %-44s | %12s | %12s |\n' "3282240 rays, 997542 triangles" "wall median s" "CPU median s"
printf '| %-44s | %12s | %12s |\n' "--------------------------------------------" "------------" "------------"
printf '| %-44s | %12s | %12s |\n' "cadinspect Render, raster (default)" "$ours_wall" "$ours_cpu"
printf '| %-44s | %12s | %12s |\n' "cadinspect Render, --raycast (Embree)" "$ray_wall" "$ray_cpu"
printf '| %-44s | %12s | %12s |\n' "Open3D 0.16 RaycastingScene.cast_rays" "$theirs_wall" "$theirs_cpu"
printf '| %-44s | %12s | %12s |\n' "ratio Open3D / cadinspect raster" \
  "$(awk -v a="$theirs_wall" -v b="$ours_wall" 'BEGIN{printf "%.2fx", a/b}')" \
  "$(awk -v a="$theirs_cpu" -v b="$ours_cpu" 'BEGIN{printf "%.2fx", a/b}')"
printf '| %-44s | %12s | %12s |\n' "ratio Open3D / cadinspect raycast" \
  "$(awk -v a="$theirs_wall" -v b="$ray_wall" 'BEGIN{printf "%.2fx", a/b}')" \
  "$(awk -v a="$theirs_cpu" -v b="$ray_cpu" 'BEGIN{printf "%.2fx", a/b}')"
echo "raster vs Open3D, hit distances agreeing within 1e-3 relative: $agree"
echo "raster vs raycast, same part and triangle: $(get compare_same_part_and_triangle "$work/ours.txt")"
