#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "harness.h"
#include "penumbra/core/error.h"
#include "penumbra/scenes/mesh.h"

namespace penumbra::fuzz {

namespace {

const char* const kExtensions[] = {".ply", ".off", ".obj", ".stl", ".gltf", ".glb", ".dae", ".fbx",
                                   ".3ds", ".dat", "",     ".PLY", ".x",   ".ase", ".ifc", ".md2"};

std::filesystem::path scratchDir() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    std::filesystem::path d = base / ("penumbra-fuzz-mesh-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

}  // namespace

int meshInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::filesystem::path path =
      scratchDir() / (std::string("input") + kExtensions[data[0] % (sizeof kExtensions / sizeof kExtensions[0])]);
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  try {
    const LoadedMesh m = loadMesh(path, MeshLoadOptions{256u << 20});
    const TriangleMesh& t = m.mesh;
    if (t.triangles.empty()) __builtin_trap();  // loadMesh promises at least one triangle
    if (!t.normals.empty() && t.normals.size() != t.positions.size()) __builtin_trap();
    for (const auto& p : t.positions)
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) __builtin_trap();
    for (const auto& tri : t.triangles) {
      if (tri.x >= t.positions.size() || tri.y >= t.positions.size() || tri.z >= t.positions.size()) __builtin_trap();
      if (tri.x == tri.y || tri.y == tri.z || tri.x == tri.z) __builtin_trap();
    }
  } catch (const InputError&) {
  }
  std::error_code ec;
  std::filesystem::remove(path, ec);
  return 0;
}

}  // namespace penumbra::fuzz
