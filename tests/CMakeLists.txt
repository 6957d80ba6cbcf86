find_package(GTest REQUIRED)
include(GoogleTest)

add_library(penumbra_test_support STATIC support/test_support.cpp)
target_include_directories(penumbra_test_support PUBLIC support)
target_link_libraries(penumbra_test_support PUBLIC penumbra_study GTest::gtest)
target_compile_definitions(penumbra_test_support PUBLIC
  PENUMBRA_TEST_MESH_DIR="${PENUMBRA_MESH_DIR}"
  PENUMBRA_TEST_SCENE_DIR="${CMAKE_SOURCE_DIR}/scenes/data"
  PENUMBRA_CLI_PATH="$<TARGET_FILE:penumbra>"
  PENUMBRA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# One executable per library folder, mirroring the source layout.
function(penumbra_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE penumbra_test_support GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

penumbra_test(test_core core/sampling_test.cpp core/parallel_test.cpp core/error_test.cpp core/files_test.cpp
              core/large_buffer_test.cpp)
penumbra_test(test_scenes scenes/loader_test.cpp scenes/scene_format_test.cpp scenes/scene_math_test.cpp)
penumbra_test(test_raster raster/coverage_test.cpp raster/conservative_test.cpp raster/depth_test.cpp
              raster/determinism_test.cpp raster/views_test.cpp raster/stats_test.cpp
              raster/tiled_gpu_test.cpp)
penumbra_test(test_rt rt/embree_scene_test.cpp rt/shadow_rays_test.cpp)
penumbra_test(test_shadows shadows/hard_shadow_test.cpp shadows/params_test.cpp shadows/reference_test.cpp
              shadows/filtered_test.cpp shadows/sample_based_test.cpp shadows/conformance_test.cpp
              shadows/directional_test.cpp shadows/warped_test.cpp
              shadows/projection_test.cpp shadows/map_build_test.cpp shadows/blocker_search_test.cpp
              shadows/afsm_kernel_test.cpp)
target_link_libraries(test_shadows PRIVATE penumbra_eval)
penumbra_test(test_eval eval/metrics_test.cpp)
target_link_libraries(test_eval PRIVATE penumbra_eval)
penumbra_test(test_study study/study_test.cpp study/store_test.cpp)
add_dependencies(test_study penumbra)
penumbra_test(test_fuzz fuzz/replay_test.cpp)
target_link_libraries(test_fuzz PRIVATE penumbra_fuzz_harness)
target_compile_definitions(test_fuzz PRIVATE PENUMBRA_FUZZ_DIR="${CMAKE_SOURCE_DIR}/fuzz")
penumbra_test(test_app app/cli_test.cpp app/output_safety_test.cpp)
add_dependencies(test_app penumbra)
target_link_libraries(test_app PRIVATE PkgConfig::OIIO nlohmann_json::nlohmann_json)

# The study report in headless Chromium (Debian's chromium, installed by
# scripts/install-deps.sh): loads from file:// with every image, no console
# messages, and plots that are not blank in a screenshot.
add_test(NAME Report.OpensInHeadlessChromiumWithEveryImageAndNoConsoleErrors
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/study/report_browser_test.py
                 $<TARGET_FILE:penumbra> ${CMAKE_CURRENT_BINARY_DIR}/report_browser_test)
set_tests_properties(Report.OpensInHeadlessChromiumWithEveryImageAndNoConsoleErrors PROPERTIES TIMEOUT 900)

# `penumbra study --executor slurm` against a real one-node Slurm (Debian's slurm-wlm
# and munge, installed by scripts/install-deps.sh) started in a temporary directory:
# three-task arrays, results equal to a local run, a retried array recomputes nothing.
# Skipped (exit 77) when not root: the daemons need it on these machines.
add_test(NAME Slurm.JobArraysGiveTheLocalRunsResults
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/study/slurm_test.sh $<TARGET_FILE:penumbra>)
set_tests_properties(Slurm.JobArraysGiveTheLocalRunsResults PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
