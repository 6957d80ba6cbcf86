#include <cmath>
#include <string>

#include "harness.h"
#include "penumbra/core/error.h"
#include "penumbra/core/hash.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/scenes/scene.h"
#include "penumbra/shadows/registry.h"

namespace penumbra::fuzz {

namespace {

/// A few small meshes, chosen by the path's hash: a triangle, a quad, a
/// tetrahedron (closed) and one with a degenerate triangle and unused vertices.
LoadedMesh smallMesh(const std::filesystem::path& p, const MeshLoadOptions&) {
  const std::string s = p.string();
  if (s.find("missing") != std::string::npos) fileError(s, "", "mesh file not found");
  LoadedMesh m;
  m.info.path = s;
  switch (fnv1a64(s.data(), s.size()) % 4) {
    case 0:
      m.mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
      m.mesh.triangles = {{0, 1, 2}};
      break;
    case 1:
      m.mesh.positions = {{-1, 0, -1}, {1, 0, -1}, {1, 0, 1}, {-1, 0, 1}};
      m.mesh.normals = {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}, {0, 1, 0}};
      m.mesh.triangles = {{0, 2, 1}, {0, 3, 2}};
      break;
    case 2:
      m.mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
      m.mesh.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
      break;
    default:
      m.mesh.positions = {{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {5, 5, 5}, {1, 0, 0}};
      m.mesh.triangles = {{0, 1, 2}, {0, 4, 1}};
      break;
  }
  m.info.triangles = m.mesh.triangles.size();
  m.info.vertices = m.mesh.positions.size();
  return m;
}

const char* const kAlgorithms[] = {"hard", "pcf", "pcss", "vsm", "esm", "convolution", "bitmask", "afsm", "reference"};

}  // namespace

int sceneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  Scene scene;
  SceneLoadOptions options;
  options.maxBytes = 8u << 20;
  options.meshLoader = smallMesh;
  try {
    scene = parseScene(text, "/fuzz/scene.json", options);
  } catch (const InputError&) {
    return 0;
  }
  // One renderer for the whole process: thread pools are costly to create.
  static FrameRenderer renderer([] {
    RenderOptions o;
    o.threads = 1;
    o.setAllTiles(8);  // several tiles in the 16 x 12 image and the 32 x 32 maps
    o.resolution = glm::ivec2(16, 12);
    o.mapSize = glm::ivec2(32, 32);
    return o;
  }());
  const std::uint64_t h = fnv1a64(data, size);
  std::vector<std::pair<std::string, std::string>> params;
  const char* name = kAlgorithms[h % (sizeof kAlgorithms / sizeof kAlgorithms[0])];
  if (std::string(name) == "reference" || std::string(name) == "afsm" || std::string(name) == "bitmask")
    params.emplace_back("samples", "16");
  try {
    ConfiguredAlgorithm algo = makeAlgorithm(name, params);
    for (const int frame : {0, scene.frameCount() - 1}) {
      const FrameOutput& f = renderer.render(scene, frame, *algo.algorithm);
      for (const LightOutput& l : f.lights)
        for (const float v : l.visibility)
          if (!(v >= 0.0f && v <= 1.0f)) __builtin_trap();  // V outside [0, 1] (or NaN)
      if (frame == scene.frameCount() - 1) break;
    }
  } catch (const InputError&) {
    return 0;  // e.g. analytic-only algorithms, a light without direction at some frame
  }
  return 0;
}

}  // namespace penumbra::fuzz
