cmake_minimum_required(VERSION 3.22)
project(penumbra VERSION 0.1.0 LANGUAGES CXX)

# ---------------------------------------------------------------------------
# Build policy
#   * C++20, Release by default.
#   * Floating point is IEEE with no contraction: -ffp-contract=off keeps a*b+c
#     from being fused into an FMA on one machine and not on another, which is
#     what makes every output bit-identical across machines, thread counts and
#     tile sizes. -ffast-math (and friends) are rejected below.
# ---------------------------------------------------------------------------
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wno-missing-field-initializers
                    -ffp-contract=off -fno-fast-math)
string(FIND "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_RELEASE}" "fast-math" _fm)
if(NOT _fm EQUAL -1)
  message(FATAL_ERROR "-ffast-math breaks Penumbra's determinism guarantee; remove it from CMAKE_CXX_FLAGS")
endif()

option(PENUMBRA_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PENUMBRA_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(PENUMBRA_FUZZ "Build the libFuzzer targets fuzz_<name> (clang; the fuzz and asan presets)" OFF)

# Where the shared real meshes live. Built-in scenes refer to them as ${MESHES}/file;
# the PENUMBRA_MESHES environment variable overrides this at run time.
set(_mesh_default "${CMAKE_SOURCE_DIR}/../shared/data/meshes")
if(NOT EXISTS "${_mesh_default}" AND EXISTS "/work/shared/data/meshes")
  set(_mesh_default "/work/shared/data/meshes")
endif()
set(PENUMBRA_MESH_DIR "${_mesh_default}" CACHE PATH "Directory holding the shared test meshes")
if(NOT EXISTS "${PENUMBRA_MESH_DIR}")
  message(WARNING "Mesh directory ${PENUMBRA_MESH_DIR} not found: real-mesh scenes will report a clear error and real-mesh tests will be skipped")
endif()

# ---------------------------------------------------------------------------
# Dependencies (Debian 12 packages; see scripts/install-deps.sh)
# ---------------------------------------------------------------------------
find_package(embree 3 REQUIRED)
find_package(glm REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(assimp REQUIRED)
find_package(ZLIB REQUIRED)  # the study cache's planes (study/src/store.cpp)
# Boost.Geometry (header-only, Debian's libboost-dev): convex hulls of projection shadows.
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
# Debian 12's OpenImageIOConfig.cmake references a missing /usr/include/opencv4,
# so OpenImageIO comes from pkg-config.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)

# The git revision in stats.json and study documents: core/CMakeLists.txt regenerates
# it at every build (cmake/git_revision.cmake), not only at configure time.
find_package(Git QUIET)

# ---------------------------------------------------------------------------
# Libraries, in dependency order (docs/architecture.md):
#   core <- scenes <- raster, rt <- shadows <- render <- study <- app
#   core <- eval <- study
# core holds the cross-cutting services; it is the only code that includes TBB.
# ---------------------------------------------------------------------------
add_subdirectory(core)
add_subdirectory(scenes)
add_subdirectory(raster)
add_subdirectory(rt)
add_subdirectory(shadows)
add_subdirectory(render)
add_subdirectory(eval)
add_subdirectory(study)
add_subdirectory(app)
add_subdirectory(fuzz)  # the fuzz harnesses (a library in every build) and, with PENUMBRA_FUZZ, fuzz_<name>

if(PENUMBRA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PENUMBRA_BUILD_BENCH)
  add_subdirectory(bench)
endif()
