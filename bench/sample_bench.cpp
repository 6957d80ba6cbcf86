// Sample-based algorithms against the Embree reference with the same light
// samples (N = 256, jittered, seed 0): 1280x720, 2 threads, the study's bunny
// (scene 0), dragon (scene 1) and Sponza (scene 2), through the experiment layer's run function
// (study/run.h). Each iteration renders the frame; the (manual) benchmark time is
// the pipeline's map_build (beginFrame: the reference's BVH refit; bitmask's
// pyramid) + light_raster (bitmask's map; none for afsm and the reference, which
// plan no light pass) + shadow stages.
//
//   ./build/bench/bench_samples --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
//
// Counters are the algorithm's own breakdown (stats.json's algorithm_counters) for
// the last iteration: for afsm ms_list_build, ms_region_raster, ms_sample_tests,
// ms_resolve, pair_tests, memory_mb; for the reference rays_traced; for bitmask the
// pyramid nodes its walk visited, the nodes merged into one box, the nodes finer than
// the light's samples (coarse_nodes) and the micropatches of single texels.
#include <benchmark/benchmark.h>

#include "penumbra/core/parallel.h"


#include "bench_scenes.h"
#include "penumbra/shadows/registry.h"
#include "penumbra/study/run.h"

namespace penumbra {
namespace {

const std::vector<std::pair<const char*, std::vector<std::pair<std::string, std::string>>>>& cases() {
  static const std::vector<std::pair<const char*, std::vector<std::pair<std::string, std::string>>>> c = {
      {"reference", {{"samples", "256"}}},
      {"afsm", {{"samples", "256"}}},
      {"afsm", {{"samples", "256"}, {"test", "lut"}}},
      {"bitmask", {{"samples", "256"}}},
      {"bitmask", {{"samples", "256"}, {"merge", "0"}}},
  };
  return c;
}

void BM_SampleBased(benchmark::State& state) {
  const int sceneIndex = static_cast<int>(state.range(0));
  const auto& [name, params] = cases()[state.range(1)];
  const Scene& scene = bench::benchFileScene(sceneIndex);
  ConfiguredAlgorithm a = makeAlgorithm(name, params);
  FrameRenderer renderer(bench::benchOptions());
  (void)runRender(renderer, scene, 0, *a.algorithm, 1);  // warm-up: BVH build, buffers
  Counters counters;
  for (auto _ : state) {
    const RunResult r = runRender(renderer, scene, 0, *a.algorithm, 1);
    state.SetIterationTime((r.mapBuildMs.median + r.lightRasterMs.median + r.shadowMs.median) * 1e-3);
    counters = r.lights[0].counters;
  }
  for (const auto& [k, v] : counters) state.counters[k] = v;
  std::string label = std::string(bench::kCases[sceneIndex]) + " " + name;
  for (const auto& [k, v] : params) label += " " + k + "=" + v;
  state.SetLabel(label);
}

void args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"scene", "case"});
  // bitmask without merging (case 4) only on the bunny: on the dragon one iteration
  // takes about 33 s, on Sponza minutes (see bench/README.md).
  for (int scene : {0, 1, 2})
    for (int i = 0; i < static_cast<int>(cases().size()); ++i)
      if (scene == 0 || i != 4) b->Args({scene, i});
  b->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(2);
}
BENCHMARK(BM_SampleBased)->Apply(args);

}  // namespace
}  // namespace penumbra

BENCHMARK_MAIN();
