# Fuzzing (fuzz/README.md). The harnesses are a library in every build, so the test
# suite replays the seeds and regression inputs everywhere; the libFuzzer
# executables fuzz_<name> exist only with PENUMBRA_FUZZ=ON (the `fuzz` and `asan`
# presets, clang), whose flags instrument every library for coverage
# (-fsanitize=fuzzer-no-link).
add_library(penumbra_fuzz_harness STATIC scene_harness.cpp mesh_harness.cpp study_harness.cpp)
target_include_directories(penumbra_fuzz_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(penumbra_fuzz_harness PUBLIC penumbra_study penumbra_render penumbra_shadows penumbra_scenes)

# One line per target: penumbra_fuzz_target(<name> <harness function of harness.h>).
# fuzz_<name> then fuzzes with the seeds of fuzz/seeds/<name>/ (scripts/fuzz.sh <name>).
function(penumbra_fuzz_target name harness)
  if(NOT PENUMBRA_FUZZ)
    return()
  endif()
  add_executable(fuzz_${name} entry.cpp)
  target_compile_definitions(fuzz_${name} PRIVATE PENUMBRA_FUZZ_HARNESS=${harness})
  target_link_libraries(fuzz_${name} PRIVATE penumbra_fuzz_harness)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endfunction()

if(PENUMBRA_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PENUMBRA_FUZZ needs clang (libFuzzer): use the fuzz preset (cmake --preset fuzz)")
endif()

penumbra_fuzz_target(scene sceneInput)
penumbra_fuzz_target(mesh meshInput)
penumbra_fuzz_target(study studyInput)
