find_package(benchmark REQUIRED)

add_executable(bench_raster raster_bench.cpp)
target_link_libraries(bench_raster PRIVATE penumbra_study benchmark::benchmark)
target_compile_definitions(bench_raster PRIVATE PENUMBRA_BENCH_SCENE_DIR="${CMAKE_SOURCE_DIR}/scenes/data")

# Optional peer: Mesa's llvmpipe through EGL surfaceless (Debian: libegl-dev libgl-dev
# libgl1-mesa-dri libegl-mesa0). Skipped with a message when EGL/OpenGL are missing.
pkg_check_modules(PEER_GL QUIET IMPORTED_TARGET egl opengl)
if(PEER_GL_FOUND)
  add_executable(bench_llvmpipe llvmpipe_bench.cpp)
  target_link_libraries(bench_llvmpipe PRIVATE penumbra_render benchmark::benchmark PkgConfig::PEER_GL)
  target_compile_definitions(bench_llvmpipe PRIVATE PENUMBRA_BENCH_SCENE_DIR="${CMAKE_SOURCE_DIR}/scenes/data")
else()
  message(STATUS "EGL/OpenGL not found: bench_llvmpipe (the llvmpipe peer comparison) is not built")
endif()

add_executable(bench_reference reference_bench.cpp)
target_link_libraries(bench_reference PRIVATE penumbra_study benchmark::benchmark embree)
target_compile_definitions(bench_reference PRIVATE PENUMBRA_BENCH_SCENE_DIR="${CMAKE_SOURCE_DIR}/scenes/data")

add_executable(bench_mesh mesh_bench.cpp)
target_link_libraries(bench_mesh PRIVATE penumbra_scenes assimp::assimp benchmark::benchmark)
target_compile_definitions(bench_mesh PRIVATE PENUMBRA_BENCH_MESH_DIR="${PENUMBRA_MESH_DIR}")

add_executable(bench_shadows shadow_bench.cpp)
target_link_libraries(bench_shadows PRIVATE penumbra_study benchmark::benchmark)
target_compile_definitions(bench_shadows PRIVATE PENUMBRA_BENCH_SCENE_DIR="${CMAKE_SOURCE_DIR}/scenes/data")

add_executable(bench_samples sample_bench.cpp)
target_link_libraries(bench_samples PRIVATE penumbra_study benchmark::benchmark)
target_compile_definitions(bench_samples PRIVATE PENUMBRA_BENCH_SCENE_DIR="${CMAKE_SOURCE_DIR}/scenes/data")

add_executable(bench_projection projection_bench.cpp)
target_link_libraries(bench_projection PRIVATE penumbra_render benchmark::benchmark)
