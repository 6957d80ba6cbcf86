// Rasterizer throughput: the light depth pass (2048^2 map) and the camera
// view-sample pass (1280x720) of the mobile study's three scenes (and the bunny
// without its floor), at tile sizes 8..128 with 1 and 2 threads.
// scene index: 0 mobile_bunny, 1 mobile_dragon, 2 mobile_sponza, 3 bunny alone.
//
//   ./build/bench/bench_raster --benchmark_filter=LightDepth/bunny --benchmark_repetitions=5
//
// BM_LightDepthTwoLayers is the same light pass with the second depth layer
// (RasterConfig::secondDepth) that mid-point shadow maps read.
//
// Counters: tris/s (triangles submitted per second) and px/s (image pixels per
// second). Buffers are reused across iterations exactly as across frames, so the
// steady state measured here does not allocate.
#include <benchmark/benchmark.h>

#include "penumbra/core/parallel.h"

#include <limits>
#include <map>
#include <memory>

#include "penumbra/raster/light_map.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/scenes/scene.h"
#include "bench_scenes.h"

namespace penumbra {
namespace {

void setCounters(benchmark::State& state, const RasterStats& s, int w, int h) {
  state.counters["tris/s"] = benchmark::Counter(static_cast<double>(s.trianglesIn), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["px/s"] = benchmark::Counter(static_cast<double>(w) * h, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["bins/tile"] = s.meanTrisPerTile;
  state.counters["overlap"] = s.overlapFactor;  // bin entries per binned triangle (exact)
  // Stage split of the last iteration, in ms (see RasterStats).
  state.counters["setup_ms"] = s.msTransformSetup;
  state.counters["bin_ms"] = s.msBinning;
  state.counters["raster_ms"] = s.msRaster;
  state.counters["resolve_ms"] = s.msResolve;
}

void BM_LightDepth(benchmark::State& state) {
  const bench::BenchScene& L = bench::benchScene(static_cast<int>(state.range(0)));
  const int tile = static_cast<int>(state.range(1)), threads = static_cast<int>(state.range(2));
  ThreadPool arena(threads);
  TileRasterizer r;
  LightDepthMap map;
  const RasterConfig cfg{tile, CullMode::None, false};
  arena.execute([&] { renderLightMap(r, L.light, L.world, cfg, map); });  // warm-up: first-touch allocation
  for (auto _ : state) {
    arena.execute([&] { renderLightMap(r, L.light, L.world, cfg, map); });
    benchmark::DoNotOptimize(map.lsDepth.data());
    benchmark::ClobberMemory();
  }
  setCounters(state, r.stats(), L.light.width, L.light.height);
  std::size_t covered = 0;
  for (float d : map.lsDepth) covered += d < std::numeric_limits<float>::infinity();
  state.counters["covered"] = static_cast<double>(covered) / map.lsDepth.size();
  state.SetLabel(L.label + " 2048^2");
}

// The same pass keeping a second depth layer (RasterConfig::secondDepth, for
// `midpoint`): the cost of the payload against BM_LightDepth.
void BM_LightDepthTwoLayers(benchmark::State& state) {
  const bench::BenchScene& L = bench::benchScene(static_cast<int>(state.range(0)));
  const int tile = static_cast<int>(state.range(1)), threads = static_cast<int>(state.range(2));
  ThreadPool arena(threads);
  TileRasterizer r;
  LightDepthMap map;
  const RasterConfig cfg{tile, CullMode::None, false, true};
  arena.execute([&] { renderLightMap(r, L.light, L.world, cfg, map); });
  for (auto _ : state) {
    arena.execute([&] { renderLightMap(r, L.light, L.world, cfg, map); });
    benchmark::DoNotOptimize(map.lsDepth2.data());
    benchmark::ClobberMemory();
  }
  setCounters(state, r.stats(), L.light.width, L.light.height);
  state.SetLabel(L.label + " 2048^2 two layers");
}

void BM_ViewSamples(benchmark::State& state) {
  const bench::BenchScene& L = bench::benchScene(static_cast<int>(state.range(0)));
  const int tile = static_cast<int>(state.range(1)), threads = static_cast<int>(state.range(2));
  ThreadPool arena(threads);
  TileRasterizer r;
  ViewSampleBuffer vs;
  const RasterConfig cfg{tile, CullMode::None, false};
  arena.execute([&] { renderViewSamples(r, L.camera, L.world, cfg, vs); });
  for (auto _ : state) {
    arena.execute([&] { renderViewSamples(r, L.camera, L.world, cfg, vs); });
    benchmark::DoNotOptimize(vs.samples.data());
    benchmark::ClobberMemory();
  }
  setCounters(state, r.stats(), L.camera.width, L.camera.height);
  state.SetLabel(L.label + " 1280x720");
}

void rasterArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"scene", "tile", "threads"});
  for (int s = 0; s < bench::kNumCases; ++s)
    for (int tile : {8, 16, 32, 64, 128, 256})
      for (int threads : {1, 2}) b->Args({s, tile, threads});
  b->UseRealTime()->Unit(benchmark::kMillisecond);
}

BENCHMARK(BM_LightDepth)->Apply(rasterArgs);
BENCHMARK(BM_LightDepthTwoLayers)->Apply(rasterArgs);
BENCHMARK(BM_ViewSamples)->Apply(rasterArgs);

}  // namespace
}  // namespace penumbra

BENCHMARK_MAIN();
