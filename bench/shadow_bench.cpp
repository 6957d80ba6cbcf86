// Shadow-pass cost of every map-based algorithm on the mobile study's Sponza
// (1280x720 camera, 2048^2 map, 2 threads), with the view samples and the light
// map rendered once and reused, so only buildMaps (map_build) and
// computeVisibility (shadow) are timed.
//
//   ./build/bench/bench_shadows --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Counters: map_ms (buildMaps) and shadow_ms (computeVisibility), last iteration;
// the benchmark time is their sum. The target compares
//   pcss (7x7 search, 5x5 PCF) shadow + map  vs  3 x (hard shadow + map).
//
// BM_WarpedFrame: whole frames (FrameRenderer, 2 threads, warm: one frame rendered
// before timing, so buffers are reused as across an animation) of the warped study's
// methods on the sun scenes at equal map texels (--map-size 2048: one 2048^2 map, four
// 1024^2 cascades, sixteen 512^2 pages). Counters per light stage of the last
// iteration: plan_ms (planning and refinement), raster_ms (every light pass),
// build_ms, shadow_ms; the benchmark time is the frame's total.
//
//   ./build/bench/bench_shadows --benchmark_filter=WarpedFrame --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one line)
#include <benchmark/benchmark.h>

#include "penumbra/core/parallel.h"

#include <chrono>
#include <map>

#include "bench_scenes.h"
#include "penumbra/raster/light_map.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {
namespace {

struct Case {
  const char* label;
  const char* algo;
  std::vector<std::pair<std::string, std::string>> params;
};

const std::vector<Case>& cases() {
  static const std::vector<Case> c = {
      {"hard", "hard", {}},
      {"pcf 3x3", "pcf", {{"taps", "3"}}},
      {"pcf 5x5", "pcf", {{"taps", "5"}}},
      {"pcf 7x7", "pcf", {{"taps", "7"}}},
      {"pcss 7x7 search, 5x5 pcf", "pcss", {}},
      {"pcss 7x7 search, 5x5 vsm", "pcss", {{"filter", "vsm"}}},
      {"pcss 7x7 search, 5x5 esm", "pcss", {{"filter", "esm"}}},
      {"pcss vsm sat", "pcss", {{"filter", "vsm"}, {"sat", "true"}}},
      {"vsm 5x5", "vsm", {}},
      {"vsm sat 5x5", "vsm", {{"sat", "true"}}},
      {"esm 5x5", "esm", {}},
      {"csm M=8 5x5", "csm", {}},
  };
  return c;
}

void BM_Shadow(benchmark::State& state) {
  const int sceneIndex = static_cast<int>(state.range(0));
  const Case& c = cases()[state.range(1)];
  const bench::RenderedFrame& p = bench::renderedFrame(sceneIndex);
  const bench::BenchScene& s = bench::benchScene(sceneIndex);
  ConfiguredAlgorithm a = makeAlgorithm(c.algo, c.params);
  ThreadPool arena(2);
  std::vector<float> vis(p.view.samples.size());
  const FrameContext ctx{s.scene, s.world, 0};
  const ShadowInputs in{p.view, s.camera, s.world, s.scene.lights[0], 0, std::span<const LightDepthMap>(&p.map, 1), 0, nullptr};
  double mapMs = 0.0, shadowMs = 0.0;
  arena.execute([&] {
    a.algorithm->beginFrame(ctx);
    a.algorithm->buildMaps(in);  // warm-up: first-touch allocation of the payload buffers
  });
  for (auto _ : state) {
    arena.execute([&] {
      const auto t0 = std::chrono::steady_clock::now();
      a.algorithm->buildMaps(in);
      const auto t1 = std::chrono::steady_clock::now();
      a.algorithm->computeVisibility(in, vis);
      const auto t2 = std::chrono::steady_clock::now();
      mapMs = std::chrono::duration<double, std::milli>(t1 - t0).count();
      shadowMs = std::chrono::duration<double, std::milli>(t2 - t1).count();
    });
    benchmark::DoNotOptimize(vis.data());
  }
  state.counters["map_ms"] = mapMs;
  state.counters["shadow_ms"] = shadowMs;
  state.SetLabel(s.label + " " + c.label);
}

void args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"scene", "case"});
  for (int scene : {2, 0})
    for (int i = 0; i < static_cast<int>(cases().size()); ++i) b->Args({scene, i});
  b->UseRealTime()->Unit(benchmark::kMillisecond);
}
BENCHMARK(BM_Shadow)->Apply(args);

struct WarpedCase {
  const char* label;
  const char* algo;
  std::vector<std::pair<std::string, std::string>> params;
};

const std::vector<WarpedCase>& warpedCases() {
  static const std::vector<WarpedCase> c = {
      {"uniform (hard)", "hard", {}},
      {"lispsm", "lispsm", {}},
      {"psm", "psm", {}},
      {"cascades practical", "cascades", {}},
      {"cascades log", "cascades", {{"split", "log"}}},
      {"cascades + lispsm", "cascades", {{"warp", "lispsm"}}},
      {"adaptive 16 pages", "adaptive", {}},
      {"midpoint", "midpoint", {}},
  };
  return c;
}

void BM_WarpedFrame(benchmark::State& state) {
  static const char* kScenes[] = {"sun_ground", "sun_sponza"};
  const char* name = kScenes[state.range(0)];
  const WarpedCase& c = warpedCases()[state.range(1)];
  static std::map<std::string, Scene> scenes;
  if (!scenes.count(name)) scenes[name] = loadScene(std::string(PENUMBRA_BENCH_SCENE_DIR) + "/" + name + ".json");
  const Scene& scene = scenes[name];
  ConfiguredAlgorithm a = makeAlgorithm(c.algo, c.params);
  RenderOptions o{32, 2, CullMode::None, 0};
  o.mapSize = glm::ivec2(2048, 2048);
  FrameRenderer r(o);
  (void)r.render(scene, 0, *a.algorithm);  // warm-up
  const FrameOutput* f = nullptr;
  for (auto _ : state) {
    f = &r.render(scene, 0, *a.algorithm);
    benchmark::DoNotOptimize(f->lights[0].visibility.data());
  }
  state.counters["plan_ms"] = f->timings.lightPlan;
  state.counters["raster_ms"] = f->timings.lightRaster;
  state.counters["build_ms"] = f->timings.mapBuild;
  state.counters["shadow_ms"] = f->timings.shadow;
  state.SetLabel(std::string(name) + " " + c.label);
}

void warpedArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"scene", "case"});
  for (int scene : {0, 1})
    for (int i = 0; i < static_cast<int>(warpedCases().size()); ++i) b->Args({scene, i});
  b->UseRealTime()->Unit(benchmark::kMillisecond);
}
BENCHMARK(BM_WarpedFrame)->Apply(warpedArgs);

}  // namespace
}  // namespace penumbra

BENCHMARK_MAIN();
