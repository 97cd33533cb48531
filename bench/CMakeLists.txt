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

# Pore inspection's reference render: 2104x1560 of Sample A (~1.1M triangles), whole,
# greedy sub-images (latency model) and work stealing (docs/BENCHMARKS.md).
add_executable(reference_render_bench reference_render_bench.cc)
target_link_libraries(reference_render_bench PRIVATE cadinspect_sim)

# Pore-wise matching of 2,000 pores vs scipy.optimize.linear_sum_assignment
# (bench/pore_matching_scipy.py with --scipy; docs/BENCHMARKS.md).
add_executable(pore_matching_bench pore_matching_bench.cc)
target_link_libraries(pore_matching_bench PRIVATE cadinspect_inspect_pores)
target_compile_definitions(pore_matching_bench PRIVATE CADINSPECT_BENCH_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# RoboCam coverage planning per iteration on Sample A (docs/BENCHMARKS.md).
add_executable(coverage_bench coverage_bench.cc)
target_link_libraries(coverage_bench PRIVATE cadinspect_plan cadinspect_sim)

# Locating parts (paper 001): 3D detection per scene and stage, 2D refinement per object,
# on the simulated cell; --open3d runs bench/open3d_locate.py (Open3D FPFH + RANSAC + ICP)
# on the same clusters (docs/BENCHMARKS.md).
add_executable(locate_bench locate_bench.cc)
target_link_libraries(locate_bench PRIVATE cadinspect_locate)
target_compile_definitions(locate_bench PRIVATE CADINSPECT_BENCH_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# Turntable surface inspection (paper 002): per stage for a 360-image sequence, beside the single-shot baseline (docs/BENCHMARKS.md).
add_executable(turntable_bench turntable_bench.cc)
target_link_libraries(turntable_bench PRIVATE cadinspect_turntable)

# Headlamp lens inspection (paper 004): planning (GA, greedy, ILP) and per-pose processing beside an OpenCV-only peer (docs/BENCHMARKS.md).
add_executable(lens_bench lens_bench.cc)
target_link_libraries(lens_bench PRIVATE cadinspect_lens)
target_compile_definitions(lens_bench PRIVATE CADINSPECT_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# Hand-held mode per frame: the real cube sequence and a simulated 1920x1080 one
# (docs/BENCHMARKS.md, docs/HANDHELD.md).
add_executable(track_bench track_bench.cc)
target_link_libraries(track_bench PRIVATE cadinspect_inspect_handheld cadinspect_sim)
