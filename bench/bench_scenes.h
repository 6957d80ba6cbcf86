// Geometry and views shared by the rasterizer benchmarks and the llvmpipe peer, so
// both renderers draw exactly the same triangles from exactly the same light.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "penumbra/core/parallel.h"

#include "penumbra/raster/light_map.h"
#include "penumbra/raster/view.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/scenes/scene.h"

#ifndef PENUMBRA_BENCH_SCENE_DIR
#error "PENUMBRA_BENCH_SCENE_DIR must be defined"
#endif

namespace penumbra::bench {

struct BenchScene {
  std::string label;
  Scene scene;
  WorldGeometry world;
  RasterView camera, light;  // light: 2048^2 map of the scene's first light
};

/// Cases, by index: the mobile study's three scenes, plus the bunny scene without
/// its floor ("the 69k-triangle bunny" alone, the llvmpipe reference case).
inline constexpr const char* kCases[] = {"mobile_bunny", "mobile_dragon", "mobile_sponza", "mobile_bunny:bunny"};
inline constexpr int kNumCases = 4;

inline const BenchScene& benchScene(int index) {
  static std::map<int, std::unique_ptr<BenchScene>> cache;
  auto& slot = cache[index];
  if (slot) return *slot;
  slot = std::make_unique<BenchScene>();
  const std::string spec = kCases[index];
  const auto colon = spec.find(':');
  const std::string file = spec.substr(0, colon);
  slot->label = spec;
  slot->scene = loadScene(std::string(PENUMBRA_BENCH_SCENE_DIR) + "/" + file + ".json").atFrame(0);
  const Scene full = slot->scene;
  if (colon != std::string::npos) {
    const std::string keep = spec.substr(colon + 1);
    std::erase_if(slot->scene.objects, [&](const Object& o) { return o.name != keep; });
  }
  // Views come from the full scene so that removing the floor changes nothing else.
  WorldGeometry fullWorld;
  buildWorldGeometry(full, fullWorld);
  buildWorldGeometry(slot->scene, slot->world);
  slot->camera = makeCameraView(full.camera, fullWorld);
  slot->light = makeLightView(full.lights[0], fullWorld);
  slot->light.width = slot->light.height = 2048;
  return *slot;
}

/// The scene's view samples and 2048^2 light map, rendered once (2 threads,
/// default raster settings) for the shadow benchmarks, which time what comes after.
struct RenderedFrame {
  ViewSampleBuffer view;
  LightDepthMap map;
};

inline const RenderedFrame& renderedFrame(int index) {
  static std::map<int, std::unique_ptr<RenderedFrame>> cache;
  auto& slot = cache[index];
  if (slot) return *slot;
  slot = std::make_unique<RenderedFrame>();
  const BenchScene& s = benchScene(index);
  ThreadPool arena(2);
  arena.execute([&] {
    TileRasterizer r;
    renderViewSamples(r, s.camera, s.world, RasterConfig{}, slot->view);
    renderLightMap(r, s.light, s.world, RasterConfig{}, slot->map);
  });
  return *slot;
}

/// The benchmark settings for the frame pipeline: the scene file's camera
/// (1280 x 720 for the mobile scenes), every light's map at 2048^2, `threads`.
inline RenderOptions benchOptions(int threads = 2) {
  RenderOptions o;
  o.threads = threads;
  o.mapSize = glm::ivec2(2048, 2048);
  return o;
}

/// The scene file of case `index` (the whole scene, floor included), loaded once.
inline const Scene& benchFileScene(int index) {
  static std::map<int, std::unique_ptr<Scene>> cache;
  auto& slot = cache[index];
  if (!slot) {
    const std::string spec = kCases[index];
    slot = std::make_unique<Scene>(
        loadScene(std::string(PENUMBRA_BENCH_SCENE_DIR) + "/" + spec.substr(0, spec.find(':')) + ".json"));
  }
  return *slot;
}

}  // namespace penumbra::bench
