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
# (docs/BENCHMARKS.md, docs/HANDHELD.md). With ViSP (Debian's libvisp-dev, an optional
# peer: scripts/setup-deps.sh --bench) it also runs ViSP's vpMbEdgeTracker on the real
# sequence; without it the bench says so and runs without the peer.
add_executable(track_bench track_bench.cc)
target_link_libraries(track_bench PRIVATE cadinspect_inspect_handheld cadinspect_sim)
# Found inside a function: VISPConfig.cmake sets CMAKE_CXX_STANDARD to 17 and adds
# -fopenmp and -fPIC to CMAKE_CXX_FLAGS, which would otherwise hold for every bench here.
# Its imported targets (visp_mbt, ...) are directory-scoped and remain visible.
function(cadinspect_find_visp)
  find_package(VISP QUIET COMPONENTS visp_core visp_me visp_mbt)
  set(CADINSPECT_VISP_FOUND ${VISP_FOUND} PARENT_SCOPE)
  set(CADINSPECT_VISP_VERSION "${VISP_VERSION}" PARENT_SCOPE)
  set(CADINSPECT_VISP_LIBRARIES "${VISP_LIBRARIES}" PARENT_SCOPE)
  set(CADINSPECT_VISP_INCLUDE_DIRS "${VISP_INCLUDE_DIRS}" PARENT_SCOPE)
endfunction()
cadinspect_find_visp()
if(CADINSPECT_VISP_FOUND)
  message(STATUS "track_bench: ViSP ${CADINSPECT_VISP_VERSION} found, vpMbEdgeTracker peer on")
  # ViSP 3.5's headers do not compile as C++20: the peer is its own C++17 library.
  add_library(track_bench_visp STATIC track_bench_visp.cc)
  set_target_properties(track_bench_visp PROPERTIES CXX_STANDARD 17)
  target_include_directories(track_bench_visp SYSTEM PRIVATE ${CADINSPECT_VISP_INCLUDE_DIRS})
  target_link_libraries(track_bench_visp PUBLIC opencv_core PRIVATE ${CADINSPECT_VISP_LIBRARIES})
  target_compile_definitions(track_bench PRIVATE CADINSPECT_HAVE_VISP)
  target_link_libraries(track_bench PRIVATE track_bench_visp)
else()
  message(STATUS "track_bench: ViSP not found (libvisp-dev), no vpMbEdgeTracker peer")
endif()

# Model-based PnP per image and stage on Sample A (issue 20): the paper's render rounds
# beside the keyframe method on the same captures (docs/BENCHMARKS.md).
add_executable(pnp_bench pnp_bench.cc)
target_link_libraries(pnp_bench PRIVATE cadinspect_inspect_pores cadinspect_sim)
