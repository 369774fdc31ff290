# libFuzzer targets over the input paths: scene + material JSON, and mesh files (scripts/fuzz).
foreach(target fuzz_scene fuzz_mesh)
  add_executable(${target} ${target}.cpp)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${target} PRIVATE MATPOINT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
target_link_libraries(fuzz_scene PRIVATE matpoint::scene matpoint::warnings)
target_link_libraries(fuzz_mesh PRIVATE matpoint::geometry matpoint::warnings)
