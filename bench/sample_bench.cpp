// Sample-based algorithms against the Embree reference with the same light
// samples (N = 256, jittered, seed 0): 1280x720, 2 threads, the study's bunny
// (scene 0) and Sponza (scene 2). View samples and light maps are rendered once;
// each iteration times beginFrame + buildMaps + computeVisibility (the reference's
// BVH is built once in beginFrame, then refitted; afsm's list build and bitmask's
// pyramid are part of every iteration).
//
//   ./build/bench/bench_samples --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
//
// Counters are the algorithm's own breakdown (stats.json's algorithm_counters) for
// the last iteration: for afsm ms_list_build, ms_region_raster, ms_sample_tests,
// ms_resolve, pair_tests, memory_mb; for the reference rays_traced.
#include <benchmark/benchmark.h>

#include "penumbra/core/parallel.h"

#include <chrono>

#include "bench_scenes.h"
#include "penumbra/raster/light_map.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {
namespace {

const std::vector<std::pair<const char*, std::vector<std::pair<std::string, std::string>>>>& cases() {
  static const std::vector<std::pair<const char*, std::vector<std::pair<std::string, std::string>>>> c = {
      {"reference", {{"samples", "256"}}},
      {"afsm", {{"samples", "256"}}},
      {"afsm", {{"samples", "256"}, {"test", "lut"}}},
      {"bitmask", {{"samples", "256"}}},
  };
  return c;
}

void BM_SampleBased(benchmark::State& state) {
  const int sceneIndex = static_cast<int>(state.range(0));
  const auto& [name, params] = cases()[state.range(1)];
  const bench::RenderedFrame& p = bench::renderedFrame(sceneIndex);
  const bench::BenchScene& s = bench::benchScene(sceneIndex);
  ConfiguredAlgorithm a = makeAlgorithm(name, params);
  ThreadPool arena(2);
  std::vector<float> vis(p.view.samples.size());
  const FrameContext ctx{s.scene, s.world, 0};
  const ShadowInputs in{p.view, s.camera, s.world, s.scene.lights[0], 0, std::span<const LightDepthMap>(&p.map, 1), 0, nullptr};
  arena.execute([&] {
    a.algorithm->beginFrame(ctx);  // warm-up: BVH build, buffers
    a.algorithm->buildMaps(in);
    a.algorithm->computeVisibility(in, vis);
  });
  for (auto _ : state) {
    arena.execute([&] {
      a.algorithm->beginFrame(ctx);
      a.algorithm->buildMaps(in);
      a.algorithm->computeVisibility(in, vis);
    });
    benchmark::DoNotOptimize(vis.data());
  }
  for (const auto& [k, v] : a.algorithm->counters()) state.counters[k] = v;
  std::string label = s.label + " " + name;
  for (const auto& [k, v] : params) label += " " + k + "=" + v;
  state.SetLabel(label);
}

void args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"scene", "case"});
  // bitmask (case 3) only on the bunny: on Sponza one iteration takes minutes
  // (see bench/README.md).
  for (int scene : {0, 2})
    for (int i = 0; i < static_cast<int>(cases().size()); ++i)
      if (scene == 0 || i != 3) b->Args({scene, i});
  b->UseRealTime()->Unit(benchmark::kMillisecond)->Iterations(2);
}
BENCHMARK(BM_SampleBased)->Apply(args);

}  // namespace
}  // namespace penumbra

BENCHMARK_MAIN();
