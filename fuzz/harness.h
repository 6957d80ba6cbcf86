// The fuzz harnesses: one function per loader, taking the fuzzer's bytes. They are
// a library of their own so that the same code runs under libFuzzer (fuzz_<name>,
// built with the `fuzz` CMake preset) and in the ordinary test suite, which replays
// every committed seed and every regression input (fuzz/regressions/<name>/) in
// every build configuration (tests/fuzz/replay_test.cpp).
//
// Contract of a harness: return 0 for every input. Bad input is an InputError and
// is fine; anything else (another exception, a crash, a sanitizer report, a broken
// output invariant checked by the harness) is a finding.
#pragma once

#include <cstddef>
#include <cstdint>

namespace penumbra::fuzz {

/// The scene-file loader: parseScene on the bytes, then the first and last frames
/// rendered at 16 x 12 pixels with small maps by one of several algorithms chosen
/// from a hash of the input, checking V in [0, 1] everywhere. Mesh entries load one
/// of a few in-memory meshes (no files are read), and the scene's memory limit is
/// 8 MiB, so that every input runs in milliseconds.
int sceneInput(const std::uint8_t* data, std::size_t size);

/// The mesh loader: the first byte picks a file name extension (.ply, .off, .obj,
/// .stl, .gltf, .glb, .dae, .fbx, .3ds, .dat, none, ...), the rest is written to a
/// temporary file that loadMesh reads with a 256 MiB memory limit; a loaded mesh
/// must have finite positions, triangles indexing them and no degenerate triangle.
int meshInput(const std::uint8_t* data, std::size_t size);

/// The study-file loader: parseStudy on the bytes; for studies of small built-in
/// scenes only, also the grid expansion and cell keys (planStudy), which must plan
/// at least one cell with non-empty keys.
int studyInput(const std::uint8_t* data, std::size_t size);

/// Every harness by target name: fuzz_<name>, fuzz/seeds/<name>/,
/// fuzz/regressions/<name>/. Adding a target: write its harness function here,
/// list it below, and add one line to fuzz/CMakeLists.txt (see fuzz/README.md).
using Harness = int (*)(const std::uint8_t*, std::size_t);
struct NamedHarness {
  const char* name;
  Harness run;
};
inline constexpr NamedHarness kHarnesses[] = {{"scene", sceneInput}, {"mesh", meshInput}, {"study", studyInput}};

}  // namespace penumbra::fuzz
