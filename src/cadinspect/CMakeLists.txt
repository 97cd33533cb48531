# Modules in dependency order: each may use only those listed before it.
cadinspect_module(util DEPS nlohmann_json::nlohmann_json spdlog::spdlog TBB::tbb)

# Test helpers shared by every module's tests (temporary folders, shared data).
add_library(cadinspect_testing INTERFACE)
target_include_directories(cadinspect_testing INTERFACE ${CADINSPECT_SOURCE_ROOT})
target_compile_definitions(cadinspect_testing INTERFACE
  CADINSPECT_SHARED_DIR="${CADINSPECT_SHARED_DIR}" CADINSPECT_REPOSITORY_DIR="${PROJECT_SOURCE_DIR}")

set(CADINSPECT_OCCT_LIBS TKernel TKMath TKG3d TKBRep TKTopAlgo TKMesh TKXSBase TKSTEP TKXDESTEP
    TKXCAF TKLCAF TKCAF TKCDF TKV3d TKService TKPrim)
cadinspect_module(geometry DEPS cadinspect_util Eigen3::Eigen assimp::assimp ${CADINSPECT_OCCT_LIBS})
target_include_directories(cadinspect_geometry PRIVATE ${OpenCASCADE_INCLUDE_DIR})
if(TARGET geometry_test)  # the STEP tests build their fixtures with OpenCASCADE
  target_include_directories(geometry_test SYSTEM PRIVATE ${OpenCASCADE_INCLUDE_DIR})
endif()
cadinspect_module(camera DEPS cadinspect_geometry opencv_core opencv_imgproc opencv_calib3d TEST_DEPS cadinspect_sim)
cadinspect_module(render DEPS cadinspect_camera embree TBB::tbb opencv_core opencv_imgproc)
cadinspect_module(io DEPS cadinspect_render opencv_imgcodecs opencv_videoio opencv_imgproc)
cadinspect_module(sim DEPS cadinspect_io)
# Acquisition: recorded, rendered and live (Aravis) frame sources, and the capture of datasets.
# Its tests and the CLI's camera test start Aravis's fake camera on 127.0.0.1:3956, one at a time.
cadinspect_module(acquire DEPS cadinspect_sim cadinspect_io opencv_imgproc TEST_PROPERTIES RESOURCE_LOCK gige_loopback)
if(CADINSPECT_ARAVIS)
  target_link_libraries(cadinspect_acquire PRIVATE PkgConfig::ARAVIS)
  target_compile_definitions(cadinspect_acquire PRIVATE CADINSPECT_HAVE_ARAVIS)
  # glib's macros (TRUE, MIN, ...) stay out of the other sources' unity batches.
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/acquire/aravis_camera.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
endif()
cadinspect_module(compare DEPS cadinspect_render opencv_imgproc TEST_DEPS cadinspect_sim)
cadinspect_module(plan DEPS cadinspect_compare cadinspect_io GLPK::glpk TBB::tbb TEST_DEPS cadinspect_sim)
cadinspect_module(localize DEPS cadinspect_compare opencv_features2d opencv_calib3d opencv_video PCL::pcl TEST_DEPS cadinspect_sim)
cadinspect_module(inspect_assembly FOLDER inspect/assembly DEPS cadinspect_localize cadinspect_io TEST_DEPS cadinspect_sim cadinspect_plan cadinspect_eval)
cadinspect_module(inspect_pores FOLDER inspect/pores DEPS cadinspect_localize cadinspect_plan cadinspect_sim opencv_imgproc TEST_DEPS cadinspect_sim)
cadinspect_module(locate DEPS cadinspect_localize cadinspect_sim)
cadinspect_module(inspect_handheld FOLDER inspect/handheld DEPS cadinspect_inspect_assembly cadinspect_localize cadinspect_plan cadinspect_io TEST_DEPS cadinspect_sim)
cadinspect_module(inspect_surface FOLDER inspect/surface DEPS cadinspect_io opencv_imgproc opencv_calib3d TEST_DEPS cadinspect_sim)
cadinspect_module(turntable DEPS cadinspect_inspect_surface cadinspect_sim)
cadinspect_module(inspect_lens FOLDER inspect/lens DEPS cadinspect_render cadinspect_plan opencv_imgproc)
cadinspect_module(lens DEPS cadinspect_inspect_lens cadinspect_sim)
cadinspect_module(eval DEPS cadinspect_util)
cadinspect_module(report DEPS cadinspect_locate cadinspect_inspect_assembly cadinspect_inspect_handheld cadinspect_inspect_pores cadinspect_turntable cadinspect_lens cadinspect_eval cadinspect_plan SQLite::SQLite3 TEST_DEPS cadinspect_sim)
