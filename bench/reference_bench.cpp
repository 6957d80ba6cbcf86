// Shadow-ray throughput of the Embree reference, and the cost of its bookkeeping.
//
//   ./build/bench/bench_reference --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Scenes at 1280x720 with N = 256 light samples (scene 0 mobile_bunny, 2 mobile_sponza):
//  * BM_ReferenceFrame/scene/query: the whole reference pass (every pixel).
//  * BM_ReferenceRows/scene: the reference kernel (sample positions, origin offset,
//    horizon test, packet fill, accumulation) on 8 rows spread over the image.
//  * BM_BareOccluded16/scene: rtcOccluded16 alone over the very same rays, collected
//    from those rows first as ready-made RTCRay16 packets.
// rays/s counts rays given to Embree; the bookkeeping overhead is
// BareOccluded16 rays/s / ReferenceRows rays/s - 1.
#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>

#include "penumbra/core/parallel.h"

#include "bench_scenes.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/rt/embree_scene.h"
#include "penumbra/core/sampling.h"
#include "penumbra/rt/shadow_rays.h"
#include "penumbra/shadows/registry.h"
#include "penumbra/render/frame_renderer.h"

namespace penumbra {
namespace {

constexpr int kThreads = 2;
constexpr int kSamples = 256;

struct Prepared {
  ViewSampleBuffer view;
  EmbreeScene embree;
  SamplePositions samples;
  std::vector<int> rows;
};

Prepared& prepared(int sceneIndex) {
  static std::map<int, std::unique_ptr<Prepared>> cache;
  auto& p = cache[sceneIndex];
  if (p) return *p;
  p = std::make_unique<Prepared>();
  const bench::BenchScene& s = bench::benchScene(sceneIndex);
  TileRasterizer r;
  renderViewSamples(r, s.camera, s.world, RasterConfig{}, p->view);
  p->embree.build(s.world);
  p->samples.assign(LightSampleSet({kSamples, SamplePattern::Jittered, 0, false}, 0).worldPositions(s.scene.lights[0].emitter()));
  for (int k = 0; k < 8; ++k) p->rows.push_back(p->view.height * (2 * k + 1) / 16);
  return *p;
}

void BM_ReferenceFrame(benchmark::State& state) {
  const int sceneIndex = static_cast<int>(state.range(0));
  const auto query = static_cast<RayQuery>(state.range(1));
  const bench::BenchScene& s = bench::benchScene(sceneIndex);
  ConfiguredAlgorithm ref = makeAlgorithm(
      "reference", {{"samples", std::to_string(kSamples)},
                    {"query", query == RayQuery::Single ? "single" : query == RayQuery::Stream ? "stream" : "packet16"}});
  RenderOptions options;
  options.threads = kThreads;
  FrameRenderer renderer(options);  // the reference draws no light pass; the camera pass at the default tile
  double rays = 0.0, shadowMs = 0.0;
  for (auto _ : state) {
    const FrameOutput& f = renderer.render(s.scene, 0, *ref.algorithm);
    for (const auto& [k, v] : f.lights[0].counters)
      if (k == "rays_traced") rays = v;
    shadowMs = f.timings.shadow;
    state.SetIterationTime(f.timings.shadow / 1000.0);  // the shadow pass only
  }
  state.counters["rays/s"] = benchmark::Counter(rays, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["rays"] = rays;
  state.counters["shadow_ms"] = shadowMs;
  state.SetLabel(s.label + (query == RayQuery::Single ? " rtcOccluded1" : query == RayQuery::Stream ? " rtcOccluded1M" : " rtcOccluded16"));
}

void BM_ReferenceRows(benchmark::State& state) {
  Prepared& p = prepared(static_cast<int>(state.range(0)));
  ThreadPool arena(kThreads);
  const int W = p.view.width;
  std::atomic<std::uint64_t> rays{0};
  for (auto _ : state) {
    rays = 0;
    arena.execute([&] {
      parallelFor(0, p.rows.size() * W / 64, 1, [&](std::size_t chunk) {
        ShadowRayCounts c;
        std::vector<std::uint64_t> mask(kSamples / 64);
        int sum = 0;
        for (int i = static_cast<int>(chunk) * 64; i < static_cast<int>(chunk + 1) * 64; ++i) {
          const ViewSample& v = p.view.at(i % W, p.rows[i / W]);
          if (!v.covered()) continue;
          sum += traceReceiver(p.embree, v.wsPos, v.wsGeomNormal, p.samples, RayQuery::Packet16, mask, c);
        }
        benchmark::DoNotOptimize(sum);
        rays += c.traced;
      });
    });
  }
  state.counters["rays/s"] = benchmark::Counter(static_cast<double>(rays.load()), benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(bench::benchScene(static_cast<int>(state.range(0))).label + " 8 rows");
}

void BM_BareOccluded16(benchmark::State& state) {
  Prepared& p = prepared(static_cast<int>(state.range(0)));
  const int W = p.view.width;
  // Collect the rays first, exactly as traceReceiver builds them.
  struct Packet {
    alignas(64) RTCRay16 ray;
    alignas(64) int valid[16];
  };
  std::vector<Packet> packets;
  std::uint64_t total = 0;
  for (int row : p.rows)
    for (int x = 0; x < W; ++x) {
      const ViewSample& v = p.view.at(x, row);
      if (!v.covered()) continue;
      const glm::vec3 o = offsetRayOrigin(v.wsPos, v.wsGeomNormal);
      for (int base = 0; base < kSamples; base += 16) {
        Packet pk{};
        int live = 0;
        for (int k = 0; k < 16; ++k) {
          const glm::vec3 s = p.samples.aos[base + k];
          pk.valid[k] = 0;
          if (glm::dot(v.wsGeomNormal, s - v.wsPos) <= 0.0f) continue;
          const glm::vec3 d = s - o;
          pk.ray.org_x[k] = o.x;
          pk.ray.org_y[k] = o.y;
          pk.ray.org_z[k] = o.z;
          pk.ray.dir_x[k] = d.x;
          pk.ray.dir_y[k] = d.y;
          pk.ray.dir_z[k] = d.z;
          pk.ray.tnear[k] = shadowRayTNear(o, false);
          pk.ray.tfar[k] = kShadowRayTFar;
          pk.ray.mask[k] = 0xffffffffu;
          pk.valid[k] = -1;
          ++live;
        }
        if (live) {
          packets.push_back(pk);
          total += static_cast<std::uint64_t>(live);
        }
      }
    }
  std::vector<Packet> work(packets.size());
  ThreadPool arena(kThreads);
  RTCScene scene = p.embree.handle();
  for (auto _ : state) {
    state.PauseTiming();
    std::copy(packets.begin(), packets.end(), work.begin());  // occlusion overwrites tfar
    state.ResumeTiming();
    arena.execute([&] {
      parallelFor(0, work.size() / 64 + 1, 1, [&](std::size_t chunk) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        const std::size_t end = std::min(work.size(), (chunk + 1) * 64);
        for (std::size_t i = chunk * 64; i < end; ++i) rtcOccluded16(work[i].valid, scene, &ctx, &work[i].ray);
      });
    });
  }
  state.counters["rays/s"] = benchmark::Counter(static_cast<double>(total), benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(bench::benchScene(static_cast<int>(state.range(0))).label + " 8 rows");
}

BENCHMARK(BM_ReferenceFrame)
    ->ArgNames({"scene", "query"})
    ->Args({0, static_cast<int>(RayQuery::Packet16)})
    ->Args({0, static_cast<int>(RayQuery::Single)})
    ->Args({0, static_cast<int>(RayQuery::Stream)})
    ->Args({2, static_cast<int>(RayQuery::Packet16)})
    ->Args({2, static_cast<int>(RayQuery::Single)})
    ->Args({2, static_cast<int>(RayQuery::Stream)})
    ->UseManualTime()
    ->Iterations(2)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReferenceRows)->ArgName("scene")->Arg(0)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BareOccluded16)->ArgName("scene")->Arg(0)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace penumbra

BENCHMARK_MAIN();
