cmake_minimum_required(VERSION 3.22)
project(cadinspect VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CADINSPECT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CADINSPECT_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(CADINSPECT_TESTS "Build the tests" ON)
option(CADINSPECT_BENCH "Build the benchmarks" ON)
option(CADINSPECT_NATIVE "Optimise for this machine's CPU (-march=native)" OFF)
# Unity build (issue 20): each target's sources compiled in batches of a few files, so
# that the heavy headers (OpenCV, Eigen, PCL, OpenCASCADE, CLI11) are parsed once per
# batch, not once per file. Halves a first build on two cores; the batches are small
# enough to keep both cores busy. OFF for quicker incremental builds while developing
# (one edited file recompiles alone). docs/BENCHMARKS.md, "First build".
option(CADINSPECT_UNITY "Compile each target's sources in batches (unity build)" ON)
set(CADINSPECT_UNITY_BATCH 6 CACHE STRING "Sources per unity batch")
if(CADINSPECT_UNITY AND NOT CADINSPECT_FUZZ)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE ${CADINSPECT_UNITY_BATCH})
endif()

if(CADINSPECT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(CADINSPECT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "CADINSPECT_FUZZ needs clang (CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(CADINSPECT_NATIVE)
  add_compile_options(-march=native)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio video features2d calib3d)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(assimp REQUIRED)
find_package(OpenCASCADE REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(CLI11 QUIET)
# Aravis (GenICam cameras, issue 22): on when found; scripts/setup-deps.sh installs it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS IMPORTED_TARGET aravis-0.8)
option(CADINSPECT_ARAVIS "Live GenICam cameras through Aravis (libaravis-dev)" ${ARAVIS_FOUND})
if(CADINSPECT_ARAVIS AND NOT ARAVIS_FOUND)
  message(FATAL_ERROR "CADINSPECT_ARAVIS is on but aravis-0.8 was not found (apt-get install libaravis-dev)")
endif()
# GLPK (ILP optimum of the view planner's set cover) ships no CMake package.
find_path(GLPK_INCLUDE_DIR glpk.h REQUIRED)
find_library(GLPK_LIBRARY glpk REQUIRED)
add_library(GLPK::glpk UNKNOWN IMPORTED)
set_target_properties(GLPK::glpk PROPERTIES IMPORTED_LOCATION ${GLPK_LIBRARY}
                      INTERFACE_INCLUDE_DIRECTORIES ${GLPK_INCLUDE_DIR})
# PCL (point clouds: FPFH, VFH, SAC-IA, ICP, segmentation). Found by hand: PCL's own
# CMake package configures VTK, Qt and OpenNI, which we do not use, and takes seconds.
find_path(PCL_INCLUDE_DIR pcl/point_types.h PATH_SUFFIXES pcl-1.13 pcl-1.12 REQUIRED)
add_library(PCL::pcl INTERFACE IMPORTED)
set(CADINSPECT_PCL_LIBS)
foreach(component common features filters io kdtree search sample_consensus segmentation registration octree)
  find_library(PCL_${component}_LIBRARY pcl_${component} REQUIRED)
  list(APPEND CADINSPECT_PCL_LIBS ${PCL_${component}_LIBRARY})
endforeach()
# FLANN's kd-tree is also built in our own code (localize/point_cloud.cc, without OpenMP);
# FLANN's headers call LZ4 (libflann-dev brings liblz4-dev).
find_library(LZ4_LIBRARY lz4 REQUIRED)
list(APPEND CADINSPECT_PCL_LIBS ${LZ4_LIBRARY})
set_target_properties(PCL::pcl PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${PCL_INCLUDE_DIR}
                      INTERFACE_LINK_LIBRARIES "${CADINSPECT_PCL_LIBS}")

include(cmake/CadinspectModule.cmake)

if(CADINSPECT_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

# The source root lets every file include "cadinspect/<module>/<file>.h".
set(CADINSPECT_SOURCE_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Tests that read ../shared/data find it through this definition.
set(CADINSPECT_SHARED_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../shared)

add_subdirectory(src/cadinspect)
add_subdirectory(apps/cadinspect)
if(CADINSPECT_BENCH)
  add_subdirectory(bench)
endif()
if(CADINSPECT_FUZZ)
  add_subdirectory(fuzz)
endif()
