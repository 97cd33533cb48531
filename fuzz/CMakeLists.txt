# One libFuzzer executable per *_fuzz.cc of the modules (collected by
# cadinspect_module), linked with the module it sits in and everything below it.
get_property(fuzz_sources GLOBAL PROPERTY CADINSPECT_FUZZ_SOURCES)
foreach(source ${fuzz_sources})
  get_filename_component(name ${source} NAME_WE)
  get_filename_component(folder ${source} DIRECTORY)
  get_filename_component(module ${folder} NAME)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE cadinspect_${module})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endforeach()
