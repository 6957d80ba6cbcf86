// Rasterizer throughput: the light depth pass (2048^2 map) and the camera
// view-sample pass (1280x720) of the mobile study's three scenes (and the bunny
// without its floor), at tile sizes 8..128 with 1 and 2 threads.
// scene index: 0 mobile_bunny, 1 mobile_dragon, 2 mobile_sponza, 3 bunny alone.
//
//   ./build/bench/bench_raster --benchmark_filter=LightDepth/bunny --benchmark_repetitions=5
//
// BM_LightDepthTwoLayers is the same light pass with the second depth layer
// (RasterConfig::secondDepth) that mid-point shadow maps read. BM_LightDepthTorus
// is the light pass over one torus tessellated into 100k to 1M triangles, for the
// growth of its cost in triangles at a fixed fill.
//
// Counters: tris/s (triangles submitted per second) and px/s (image pixels per
// second). Buffers are reused across iterations exactly as across frames, so the
// steady state measured here does not allocate.
#include <benchmark/benchmark.h>

#include "penumbra/core/parallel.h"

#include <cmath>
#include <limits>
#include <map>
#include <memory>

#include "penumbra/raster/light_map.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/scenes/scene.h"
#include "bench_scenes.h"
#include "machine_state.h"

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
  state.counters["c2c_ns"] = bench::lineTransferNs();  // the machine state (machine_state.h)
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
  state.counters["c2c_ns"] = bench::lineTransferNs();
  state.SetLabel(L.label + " 1280x720");
}

/// A torus (major radius 1, minor 0.35, centred at the origin in the y = 0 plane)
/// of `segments` x `segments` quads, two triangles each: the same shape, and so the
/// same fill, at every density.
WorldGeometry tessellatedTorus(int segments) {
  WorldGeometry w;
  constexpr double kMajor = 1.0, kMinor = 0.35, kTwoPi = 6.283185307179586;
  const int n = segments;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double u = kTwoPi * i / n, v = kTwoPi * j / n;
      const double ring = kMajor + kMinor * std::cos(v);
      w.wsPositions.emplace_back(ring * std::cos(u), kMinor * std::sin(v), ring * std::sin(u));
    }
  auto at = [n](int i, int j) { return static_cast<std::uint32_t>((i % n) * n + (j % n)); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      w.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      w.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  w.wsNormals.assign(w.wsPositions.size(), glm::vec3(0.0f));
  w.triObject.assign(w.triangles.size(), 0u);
  w.boundsMin = glm::vec3(-1.35f, -0.35f, -1.35f);
  w.boundsMax = glm::vec3(1.35f, 0.35f, 1.35f);
  return w;
}

/// The light pass over tessellated tori of about 100k to 1M triangles (issue 10:
/// "the cost grows linearly in triangles"): a 2048^2 perspective map from above and
/// to the side, the torus filling about 40% of it at every density.
void BM_LightDepthTorus(benchmark::State& state) {
  const int segments = static_cast<int>(state.range(0)), tile = static_cast<int>(state.range(1));
  const int threads = static_cast<int>(state.range(2));
  const WorldGeometry world = tessellatedTorus(segments);
  RasterView light;
  light.wsEye = {0.8, 3.0, 1.2};
  light.basis = makeBasis(glm::dvec3(0.0) - light.wsEye, {0, 1, 0});
  light.width = light.height = 2048;
  light.tanHalfX = light.tanHalfY = std::tan(glm::radians(30.0));
  light.nearPlane = 0.5;
  ThreadPool arena(threads);
  TileRasterizer r;
  LightDepthMap map;
  const RasterConfig cfg{tile, CullMode::None, false};
  arena.execute([&] { renderLightMap(r, light, world, cfg, map); });
  for (auto _ : state) {
    arena.execute([&] { renderLightMap(r, light, world, cfg, map); });
    benchmark::DoNotOptimize(map.lsDepth.data());
    benchmark::ClobberMemory();
  }
  setCounters(state, r.stats(), light.width, light.height);
  std::size_t covered = 0;
  for (float d : map.lsDepth) covered += d < std::numeric_limits<float>::infinity();
  state.counters["covered"] = static_cast<double>(covered) / map.lsDepth.size();
  state.counters["triangles"] = static_cast<double>(world.triangles.size());
  state.counters["c2c_ns"] = bench::lineTransferNs();
  state.SetLabel("torus " + std::to_string(world.triangles.size()) + " triangles 2048^2");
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
// 224, 316, 447, 548 and 707 segments: 100k, 200k, 400k, 600k and 1M triangles.
BENCHMARK(BM_LightDepthTorus)
    ->ArgNames({"segments", "tile", "threads"})
    ->ArgsProduct({{224, 316, 447, 548, 707}, {32, 128, 256}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace penumbra

BENCHMARK_MAIN();
