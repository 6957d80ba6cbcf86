// `reference`: ground-truth visibility with Embree shadow rays.
//
// For every view sample and light, shoot one shadow ray to each of the N samples of
// the light's LightSampleSet (core/sampling.h) and return the visible fraction
// V = visible / N. Ray rules (horizon, origin offset, segment end) are those of
// rt/shadow_rays.h, which every sample-by-sample comparison must share. The Embree
// scene is built once and refitted for each later animation frame. It reads no
// light map, so it plans no light pass.
//
// A directional light's samples are directions (core/sampling.h): each ray leaves
// the receiver towards the sun without end.
//
// This is a Monte Carlo estimate of the area-light visibility, with stratified
// samples: its error against the exact value shrinks as N grows (tested against the
// closed form on the `analytic` scenes).
#include "penumbra/core/parallel.h"
#include "penumbra/core/sampling.h"
#include "penumbra/core/timer.h"
#include "penumbra/rt/embree_scene.h"
#include "penumbra/rt/shadow_rays.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

namespace {

struct ReferenceParams {
  LightSampleSettings samples;          // N = 256, jittered, no rotation
  RayQuery query = RayQuery::Packet16;  // rtcOccluded16 measured fastest (bench/README.md)
  bool dumpMasks = false;               // keep per-sample occlusion bits (SampleMasks)
};

RayQuery parseQuery(const std::string& q) {
  if (q == "single") return RayQuery::Single;
  if (q == "stream") return RayQuery::Stream;
  return RayQuery::Packet16;
}

/// Embree's memory per triangle (its buffers and the BVH), for estimateMemory:
/// measured 62, 46 and 47 bytes per triangle resident after beginFrame on the bunny,
/// Sponza and dragon scenes (69k-237k triangles); the rest allows for the BVH
/// builder's temporary arrays, which were not measured separately.
constexpr std::uint64_t kEmbreeBytesPerTriangle = 160;

class Reference final : public MaplessShadowAlgorithm {
 public:
  explicit Reference(const ReferenceParams& p) : p_(p) {}

  void beginFrame(const FrameContext& f) override { scene_.build(f.world); }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const Stopwatch watch;
    LightSampleSettings s = p_.samples;
    s.seed ^= in.seed;
    const LightSampleSet set(s, in.lightIndex);
    const Emitter emitter = in.light.emitter();
    SamplePositions shared;
    shared.assign(set.worldPositions(emitter), emitter.directional());
    const int N = set.count(), W = in.view.width;
    if (p_.dumpMasks) {
      masks_.resize(in.view.width, in.view.height, N);
      masks_.sampleSet = set.signature();
    }
    struct Local {
      ShadowRayCounts counts;
      std::vector<glm::vec3> rotated;
      SamplePositions samples;
      std::vector<std::uint64_t> mask;
    };
    PerThread<Local> locals([&] {
      Local l;
      l.rotated.resize(N);
      l.mask.resize((N + 63) / 64);
      return l;
    });
    locals.prepare();
    forEachRow(
        in.view, vis,
        [&](int y, std::span<float> row) {
          Local& L = locals.local();
          for (int x = 0; x < W; ++x) {
            const std::size_t p = static_cast<std::size_t>(y) * W + x;
            const ViewSample& v = in.view.samples[p];
            if (!v.covered()) {
              row[x] = 1.0f;
              continue;
            }
            const SamplePositions* samples = &shared;
            if (s.rotatePerPixel) {
              set.worldPositions(emitter, p, L.rotated);
              L.samples.assign(L.rotated, emitter.directional());
              samples = &L.samples;
            }
            const int visible = traceReceiver(scene_, v.wsPos, v.wsGeomNormal, *samples, p_.query, L.mask, L.counts);
            row[x] = static_cast<float>(visible) / static_cast<float>(N);
            if (p_.dumpMasks) std::copy(L.mask.begin(), L.mask.end(), masks_.pixel(p).begin());
          }
        },
        in.progress);
    ShadowRayCounts total;
    locals.forEach([&](const Local& l) {
      total.traced += l.counts.traced;
      total.belowHorizon += l.counts.belowHorizon;
    });
    const double sec = watch.seconds();
    counters_ = {{"samples", N},
                 {"rays_traced", static_cast<double>(total.traced)},
                 {"samples_below_horizon", static_cast<double>(total.belowHorizon)},
                 {"rays_per_second", sec > 0.0 ? total.traced / sec : 0.0}};
  }

  [[nodiscard]] Counters counters() const override { return counters_; }
  [[nodiscard]] const SampleMasks* sampleMasks() const override { return p_.dumpMasks ? &masks_ : nullptr; }
  [[nodiscard]] AlgorithmMemory estimateMemory(const MemoryEstimateContext& ctx) const override {
    // Embree's buffers and BVH (PER_TRIANGLE bytes, see below), masks when kept.
    const std::uint64_t words = (static_cast<std::uint64_t>(p_.samples.count) + 63) / 64;
    return {0, false, p_.dumpMasks ? words : 0,
            kEmbreeBytesPerTriangle * ctx.triangles + 16 * ctx.vertices + (p_.dumpMasks ? 8 * words * ctx.pixels() : 0) +
                (std::uint64_t(8) << 20)};
  }

 private:
  ReferenceParams p_;
  EmbreeScene scene_;
  SampleMasks masks_;
  Counters counters_;
};

}  // namespace

AlgorithmInfo referenceAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "reference";
  info.summary = "ground truth: Embree shadow rays to every light sample, V = visible fraction";
  info.reference = "Monte Carlo area-light visibility with stratified samples; Embree 3 (Wald et al. 2014)";
  info.params = lightSampleParams();
  info.params.insert(info.params.end(), {
      {"query", ParamType::Choice, "packet16", "", "Embree query: single (rtcOccluded1), packet16 (rtcOccluded16), "
                                                   "stream (rtcOccluded1M)", {"single", "packet16", "stream"}},
      {"dump_masks", ParamType::Bool, "false", "", "keep per-sample occlusion bits (written as occlusion_masks.bin)", {}},
  });
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    ReferenceParams p;
    p.samples = lightSampleSettings(ps);
    p.query = parseQuery(ps.getChoice("query"));
    p.dumpMasks = ps.getBool("dump_masks");
    return std::make_unique<Reference>(p);
  };
  return info;
}

}  // namespace penumbra
