file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(cadinspect ${app_sources})
target_link_libraries(cadinspect PRIVATE cadinspect_sim cadinspect_acquire cadinspect_inspect_assembly cadinspect_inspect_handheld cadinspect_eval cadinspect_report cadinspect_plan cadinspect_inspect_pores cadinspect_locate cadinspect_turntable cadinspect_lens)
target_compile_definitions(cadinspect PRIVATE CADINSPECT_VERSION="${PROJECT_VERSION}" CADINSPECT_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

if(CADINSPECT_TESTS)
  add_test(NAME cli_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli_test.sh $<TARGET_FILE:cadinspect>)
  set_tests_properties(cli_test PROPERTIES ENVIRONMENT "CADINSPECT_SHARED_DIR=${CADINSPECT_SHARED_DIR}" TIMEOUT 900)
  # capture against Aravis's fake GigE Vision camera (aravis-tools), on the loopback's port
  # that the acquire module's tests use too: one at a time.
  add_test(NAME camera_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/camera_test.sh $<TARGET_FILE:cadinspect> ${CADINSPECT_SHARED_DIR})
  set_tests_properties(camera_test PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 RESOURCE_LOCK gige_loopback)
  # report.html in headless Chromium (scripts/setup-deps.sh installs it; fails without it).
  add_test(NAME report_chromium_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/report_chromium_test.sh $<TARGET_FILE:cadinspect>)
  set_tests_properties(report_chromium_test PROPERTIES TIMEOUT 300)
endif()
