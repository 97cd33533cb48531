# cadinspect_module(<name> [FOLDER <path>] DEPS ... [TEST_DEPS ...] [TEST_PROPERTIES ...])
# One static library per module folder src/cadinspect/<name>/, named cadinspect_<name>,
# built from the folder's *.cc files. Files ending in _test.cc form one GoogleTest
# binary <name>_test registered with CTest; files ending in _fuzz.cc are libFuzzer
# entry points built by fuzz/. DEPS are linked publicly: other modules (only those
# above it in docs/ARCHITECTURE.md) and third-party targets. TEST_PROPERTIES are CTest
# properties of every test of the binary (e.g. RESOURCE_LOCK for a shared port).
function(cadinspect_module name)
  cmake_parse_arguments(M "" "FOLDER" "DEPS;TEST_DEPS;TEST_PROPERTIES" ${ARGN})
  if(NOT M_FOLDER)
    set(M_FOLDER ${name})
  endif()
  set(folder ${CMAKE_CURRENT_SOURCE_DIR}/${M_FOLDER})
  file(GLOB all_sources CONFIGURE_DEPENDS ${folder}/*.cc)
  file(GLOB test_sources CONFIGURE_DEPENDS ${folder}/*_test.cc)
  file(GLOB fuzz_sources CONFIGURE_DEPENDS ${folder}/*_fuzz.cc)
  set(sources ${all_sources})
  if(test_sources)
    list(REMOVE_ITEM sources ${test_sources})
  endif()
  if(fuzz_sources)
    list(REMOVE_ITEM sources ${fuzz_sources})
  endif()
  set(target cadinspect_${name})
  add_library(${target} STATIC ${sources})
  target_include_directories(${target} PUBLIC ${CADINSPECT_SOURCE_ROOT})
  target_link_libraries(${target} PUBLIC ${M_DEPS})
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  set_property(GLOBAL APPEND PROPERTY CADINSPECT_FUZZ_SOURCES ${fuzz_sources})
  if(CADINSPECT_TESTS AND test_sources)
    add_executable(${name}_test ${test_sources})
    target_link_libraries(${name}_test PRIVATE ${target} ${M_TEST_DEPS} cadinspect_testing
                                               GTest::gtest GTest::gtest_main)
    gtest_discover_tests(${name}_test DISCOVERY_TIMEOUT 120
      PROPERTIES ENVIRONMENT "CADINSPECT_LOG_LEVEL=warn" ${M_TEST_PROPERTIES})
  endif()
endfunction()
