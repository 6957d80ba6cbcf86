// Shadow-pass cost of every map-based algorithm on the mobile study's Sponza and
// bunny (1280x720 camera, 2048^2 map, 2 threads), through the experiment layer's
// run function (study/run.h): every iteration renders the whole frame, and the
// benchmark's (manual) time is the frame's map_build + shadow stages only, as the
// pipeline measured them.
//
//   ./build/bench/bench_shadows --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Counters: map_ms (buildMaps) and shadow_ms (computeVisibility), last iteration.
// The target compares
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
//
// BM_BunnyFrame: whole frames of mobile_bunny with pcss and with pcf 5x5, against
// bench_llvmpipe's BM_LlvmpipePcfFrame.
//
// BM_MapBuildBandwidth: the filtered payloads' map builds against a copy loop of the
// same run (issue 13's >= 50% of copy bandwidth), and the same payloads unfiltered;
// BM_MapBuildTrafficFloor: what such a build moves with no arithmetic. The floors
// under issue 13's missed targets: bench/README.md, "The floors under issue 13's last
// targets" (bench/issue13.py prints them).
#include <benchmark/benchmark.h>

#include "penumbra/core/parallel.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <map>
#include <thread>
#include <vector>

#include "bench_scenes.h"
#include "machine_state.h"
#include "penumbra/raster/light_map.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/filtering.h"
#include "penumbra/shadows/registry.h"
#include "penumbra/study/run.h"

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
      {"convolution M=8 5x5", "convolution", {}},
      // The per-receiver work PCSS does before its own steps (receiver lookup with the
      // receiver plane, as pcss's defaults, and one bilinear tap): its floor, for
      // issue 13's <= 3x hard budget (bench/README.md, "The floors under issue 13's
      // last targets").
      {"pcf 1 tap, receiver plane", "pcf", {{"taps", "1"}}},
  };
  return c;
}

void BM_Shadow(benchmark::State& state) {
  const int sceneIndex = static_cast<int>(state.range(0));
  const Case& c = cases()[state.range(1)];
  const Scene& scene = bench::benchFileScene(sceneIndex);
  ConfiguredAlgorithm a = makeAlgorithm(c.algo, c.params);
  FrameRenderer renderer(bench::benchOptions());
  (void)runRender(renderer, scene, 0, *a.algorithm, 1);  // warm-up: first-touch allocation of every buffer
  double mapMs = 0.0, shadowMs = 0.0;
  for (auto _ : state) {
    const RunResult r = runRender(renderer, scene, 0, *a.algorithm, 1);
    mapMs = r.mapBuildMs.median;
    shadowMs = r.shadowMs.median;
    state.SetIterationTime((mapMs + shadowMs) * 1e-3);
  }
  state.counters["map_ms"] = mapMs;
  state.counters["shadow_ms"] = shadowMs;
  state.SetLabel(std::string(bench::kCases[sceneIndex]) + " " + c.label);
}

void args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"scene", "case"});
  for (int scene : {2, 0})
    for (int i = 0; i < static_cast<int>(cases().size()); ++i) b->Args({scene, i});
  b->UseManualTime()->Unit(benchmark::kMillisecond);
}
BENCHMARK(BM_Shadow)->Apply(args);

/// Map builds of the filterable payloads against memory bandwidth, for issue 13's
/// "the map build at >= 50% of memory bandwidth, measured with a copy loop in the same
/// run". The benchmark time is buildMaps (the frame's map_build stage) on the case's
/// scene, 2048^2 map, 2 threads. Counters:
///  * essential_MB: the bytes any build must move: the depth map read once (4 B per
///    texel) and the payload written once (vsm 8 B per texel, vsm sat's table 16 B,
///    esm 4 B, convolution M = 8 64 B);
///  * build_GBps: essential_MB over the build's mean time in the repetition;
///  * copy_GBps: a copy of 256 MiB (read + write counted) by 2 threads, measured right
///    after the build's iterations, the median of 5;
///  * of_copy: build_GBps / copy_GBps, the target's ratio.
struct BandwidthCase {
  const char* label;
  const char* algo;
  std::vector<std::pair<std::string, std::string>> params;
  int payloadBytes;  // per texel
};

double copyGBps() {
  constexpr std::size_t kBytes = std::size_t(256) << 20;
  static std::vector<char> src(kBytes, 1), dst(kBytes, 0);  // touched once, outside the timing
  std::vector<double> runs;
  for (int rep = 0; rep < 5; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    std::thread other([&] { std::memcpy(dst.data() + kBytes / 2, src.data() + kBytes / 2, kBytes / 2); });
    std::memcpy(dst.data(), src.data(), kBytes / 2);
    other.join();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    runs.push_back(2.0 * kBytes / s * 1e-9);
    benchmark::DoNotOptimize(dst.data());
  }
  std::sort(runs.begin(), runs.end());
  return runs[runs.size() / 2];
}

/// The counters of the bandwidth benchmarks: essential_MB, build_GBps (those bytes
/// over the repetition's mean time), copy_GBps (copyGBps(), right after the timing)
/// and of_copy, their ratio.
void setBandwidthCounters(benchmark::State& state, double essentialBytes, double meanMs) {
  const double build = essentialBytes / (meanMs * 1e-3) * 1e-9, copy = copyGBps();
  state.counters["essential_MB"] = essentialBytes / (1 << 20);
  state.counters["build_GBps"] = build;
  state.counters["copy_GBps"] = copy;
  state.counters["of_copy"] = build / copy;
}

void BM_MapBuildBandwidth(benchmark::State& state) {
  static const BandwidthCase kCases[] = {{"vsm 5x5", "vsm", {}, 8},
                                         {"vsm sat", "vsm", {{"sat", "true"}}, 16},
                                         {"esm 5x5", "esm", {}, 4},
                                         {"convolution M=8 5x5", "convolution", {}, 64},
                                         // The same payloads unfiltered (kernel=1): what
                                         // the build costs before its 5 x 5 prefilter.
                                         {"vsm 1x1", "vsm", {{"kernel", "1"}}, 8},
                                         {"esm 1x1", "esm", {{"kernel", "1"}}, 4},
                                         {"convolution M=8 1x1", "convolution", {{"kernel", "1"}}, 64}};
  const BandwidthCase& c = kCases[state.range(1)];
  const int sceneIndex = static_cast<int>(state.range(0));
  const Scene& scene = bench::benchFileScene(sceneIndex);
  ConfiguredAlgorithm a = makeAlgorithm(c.algo, c.params);
  FrameRenderer renderer(bench::benchOptions());
  (void)runRender(renderer, scene, 0, *a.algorithm, 1);  // warm-up: first-touch allocation of every buffer
  double totalMs = 0.0;
  for (auto _ : state) {
    const double mapMs = runRender(renderer, scene, 0, *a.algorithm, 1).mapBuildMs.median;
    totalMs += mapMs;
    state.SetIterationTime(mapMs * 1e-3);
  }
  // Over the repetition's mean build time, the time the benchmark reports (not the last
  // iteration's); with --benchmark_repetitions its median aggregate is then the
  // median over repetitions, as the time's is.
  const double meanMs = totalMs / static_cast<double>(std::max<benchmark::IterationCount>(state.iterations(), 1));
  setBandwidthCounters(state, 2048.0 * 2048.0 * (4.0 + c.payloadBytes), meanMs);
  state.SetLabel(std::string(bench::kCases[sceneIndex]) + " " + c.label);
}
BENCHMARK(BM_MapBuildBandwidth)
    ->ArgNames({"scene", "case"})
    ->ArgsProduct({{2}, {0, 1, 2, 3, 4, 5, 6}})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

/// The memory-traffic floor of a one-pass map build, for BM_MapBuildBandwidth's
/// target: the passes every build of a normalised payload makes, with no arithmetic.
/// depthRange over a 2048^2 map (the real function: the builds normalise by it, so
/// they read the map once before the payload pass), then, in bands of 64 rows on the
/// same 2 threads, each texel's depth written `payload` / 4 times into a payload
/// image (a copy that reads 4 B and writes the payload's bytes). The map holds
/// depths in [1, 2) (synthetic: the floor does not depend on them); both buffers are
/// touched before the timing. Counters as BM_MapBuildBandwidth's, over the same
/// essential bytes, so of_copy is the best any build of that payload could reach in
/// this shape.
template <int C>
void spreadTexels(const float* __restrict d, std::size_t n, float* __restrict out) {
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < C; ++c) out[i * C + c] = d[i];
}

void BM_MapBuildTrafficFloor(benchmark::State& state) {
  const int floats = static_cast<int>(state.range(0)) / 4;
  if (floats != 1 && floats != 2 && floats != 4 && floats != 16) {
    state.SkipWithError("unsupported payload size");
    return;
  }
  constexpr int kSide = 2048;
  constexpr std::size_t kTexels = std::size_t{kSide} * kSide;
  LightDepthMap map;
  map.view.width = map.view.height = kSide;
  map.window = PixelRect{0, 0, kSide, kSide};
  map.lsDepth.resize(kTexels);
  for (std::size_t i = 0; i < kTexels; ++i) map.lsDepth[i] = 1.0f + static_cast<float>(i % 4093) / 4093.0f;
  std::vector<float> payload(kTexels * static_cast<std::size_t>(floats), 0.0f);
  ThreadPool pool(2);
  auto pass = [&] {
    pool.execute([&] {
      const DepthRange range = depthRange(map);
      benchmark::DoNotOptimize(range);
      parallelForRange(0, kSide / 64, 1, [&](std::size_t lo, std::size_t hi) {
        const float* d = map.lsDepth.data() + lo * 64 * kSide;
        float* out = payload.data() + lo * 64 * kSide * static_cast<std::size_t>(floats);
        const std::size_t n = (hi - lo) * 64 * kSide;
        switch (floats) {
          case 1: std::memcpy(out, d, n * sizeof(float)); return;
          case 2: spreadTexels<2>(d, n, out); return;
          case 4: spreadTexels<4>(d, n, out); return;
          default: spreadTexels<16>(d, n, out); return;
        }
      });
    });
  };
  pass();  // warm-up: the pool's threads started, both buffers in their steady state
  double totalMs = 0.0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    pass();
    benchmark::ClobberMemory();
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    totalMs += ms;
    state.SetIterationTime(ms * 1e-3);
  }
  const double meanMs = totalMs / static_cast<double>(std::max<benchmark::IterationCount>(state.iterations(), 1));
  setBandwidthCounters(state, static_cast<double>(kTexels) * (4.0 + 4.0 * floats), meanMs);
  state.SetLabel("range pass + " + std::to_string(4 * floats) + " B payload written per texel, no arithmetic");
}
BENCHMARK(BM_MapBuildTrafficFloor)
    ->ArgName("payload_bytes")
    ->Arg(8)
    ->Arg(16)
    ->Arg(4)
    ->Arg(64)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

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

/// Renders warm frames of `scene` with `algo` for the benchmark loop (one warm-up
/// frame first) and returns the last frame, for its timings and images.
const FrameOutput& timeFrames(benchmark::State& state, FrameRenderer& r, const Scene& scene, ShadowAlgorithm& algo) {
  (void)r.render(scene, 0, algo);  // warm-up
  const FrameOutput* f = nullptr;
  for (auto _ : state) {
    f = &r.render(scene, 0, algo);
    benchmark::DoNotOptimize(f->lights[0].visibility.data());
  }
  return *f;
}

void BM_WarpedFrame(benchmark::State& state) {
  static const char* kScenes[] = {"sun_ground", "sun_sponza"};
  const char* name = kScenes[state.range(0)];
  const WarpedCase& c = warpedCases()[state.range(1)];
  static std::map<std::string, Scene> scenes;
  if (!scenes.count(name)) scenes[name] = loadScene(std::string(PENUMBRA_BENCH_SCENE_DIR) + "/" + name + ".json");
  const Scene& scene = scenes[name];
  ConfiguredAlgorithm a = makeAlgorithm(c.algo, c.params);
  RenderOptions o;
  o.setAllTiles(32);  // (this benchmark's tables were measured at tile 32)
  o.threads = 2;
  o.mapSize = glm::ivec2(2048, 2048);
  FrameRenderer r(o);
  const FrameOutput* f = &timeFrames(state, r, scene, *a.algorithm);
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

/// Whole frames of the mobile bunny (1280 x 720 camera, 2048^2 map, 2 threads, tile
/// 32, warm): world build, view pass, light pass, the algorithm and shading, as
/// FrameRenderer runs them; the benchmark time is the frame's total. For issue 13's
/// "a whole PCSS frame is faster than llvmpipe's PCF 5x5 frame of the same scene"
/// (bench_llvmpipe's BM_LlvmpipePcfFrame), with Penumbra's own PCF 5x5 frame beside it.
/// Counter `shadowed`: the fraction of covered pixels with V < 0.5 (compare with the
/// llvmpipe frame's).
void BM_BunnyFrame(benchmark::State& state) {
  static const Case kFrames[] = {{"pcss 7x7 search, 5x5 pcf", "pcss", {}}, {"pcf 5x5", "pcf", {{"taps", "5"}}}};
  const Case& c = kFrames[state.range(0)];
  const Scene& scene = bench::benchFileScene(0);
  ConfiguredAlgorithm a = makeAlgorithm(c.algo, c.params);
  FrameRenderer r(bench::benchOptions(2));
  const FrameOutput* f = &timeFrames(state, r, scene, *a.algorithm);
  state.counters["view_ms"] = f->timings.viewRaster;
  state.counters["raster_ms"] = f->timings.lightRaster;
  state.counters["build_ms"] = f->timings.mapBuild;
  state.counters["shadow_ms"] = f->timings.shadow;
  state.counters["shade_ms"] = f->timings.shade;
  std::size_t covered = 0, shadowed = 0;
  for (std::size_t p = 0; p < f->view.samples.size(); ++p) {
    if (!f->view.samples[p].covered()) continue;
    ++covered;
    shadowed += f->lights[0].visibility[p] < 0.5f;
  }
  state.counters["shadowed"] = covered ? static_cast<double>(shadowed) / static_cast<double>(covered) : 0.0;
  state.counters["c2c_ns"] = bench::lineTransferNs();  // the machine state (machine_state.h)
  state.SetLabel(std::string("mobile_bunny frame ") + c.label);
}
BENCHMARK(BM_BunnyFrame)->ArgName("case")->DenseRange(0, 1)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace penumbra

BENCHMARK_MAIN();
