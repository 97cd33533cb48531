file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(cadinspect ${app_sources})
target_link_libraries(cadinspect PRIVATE cadinspect_sim)
target_compile_definitions(cadinspect PRIVATE CADINSPECT_VERSION="${PROJECT_VERSION}")
