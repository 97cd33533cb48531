# Benchmarks: plain executables printing their figures (docs/BENCHMARKS.md).

# Dense rendering of a ~1M-triangle mesh at 2104x1560; --dump-rays writes the rays and
# the mesh for bench/open3d_raycast.py (run both with bench/run_render_bench.sh).
add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE cadinspect_render)

# Assembly inspection per view: 1920x1080, 10 elements (docs/BENCHMARKS.md).
add_executable(inspect_bench inspect_bench.cc)
target_link_libraries(inspect_bench PRIVATE cadinspect_inspect_assembly cadinspect_sim)

# Viewpoint planning: 30 elements x 500 candidates (docs/BENCHMARKS.md).
add_executable(plan_bench plan_bench.cc)
target_link_libraries(plan_bench PRIVATE cadinspect_plan cadinspect_sim)
