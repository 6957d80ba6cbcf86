#include "penumbra/shadows/reference.h"

#include <tbb/enumerable_thread_specific.h>

#include <atomic>
#include <chrono>

#include "penumbra/rt/embree_scene.h"

namespace penumbra {

namespace {

RayQuery parseQuery(const std::string& q) {
  if (q == "single") return RayQuery::Single;
  if (q == "stream") return RayQuery::Stream;
  return RayQuery::Packet16;
}

class Reference final : public ShadowAlgorithm {
 public:
  explicit Reference(const ReferenceParams& p) : p_(p) {}

  void beginFrame(const FrameContext& f) override { scene_.build(f.world); }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const auto t0 = std::chrono::steady_clock::now();
    LightSampleSettings s = p_.samples;
    s.seed ^= in.seed;
    const LightSampleSet set(s, in.lightIndex);
    SamplePositions shared;
    shared.assign(set.worldPositions(in.light));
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
    tbb::enumerable_thread_specific<Local> locals([&] {
      Local l;
      l.rotated.resize(N);
      l.mask.resize((N + 63) / 64);
      return l;
    });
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
              set.worldPositions(in.light, p, L.rotated);
              L.samples.assign(L.rotated);
              samples = &L.samples;
            }
            const int visible = traceReceiver(scene_, v.wsPos, v.wsGeomNormal, *samples, p_.query, L.mask, L.counts);
            row[x] = static_cast<float>(visible) / static_cast<float>(N);
            if (p_.dumpMasks) std::copy(L.mask.begin(), L.mask.end(), masks_.pixel(p).begin());
          }
        },
        in.progress);
    ShadowRayCounts total;
    for (const Local& l : locals) {
      total.traced += l.counts.traced;
      total.belowHorizon += l.counts.belowHorizon;
    }
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    counters_ = {{"samples", N},
                 {"rays_traced", static_cast<double>(total.traced)},
                 {"samples_below_horizon", static_cast<double>(total.belowHorizon)},
                 {"rays_per_second", sec > 0.0 ? total.traced / sec : 0.0}};
  }

  [[nodiscard]] std::vector<std::pair<std::string, double>> counters() const override { return counters_; }
  [[nodiscard]] const SampleMasks* sampleMasks() const override { return p_.dumpMasks ? &masks_ : nullptr; }

 private:
  ReferenceParams p_;
  EmbreeScene scene_;
  SampleMasks masks_;
  std::vector<std::pair<std::string, double>> counters_;
};

}  // namespace

AlgorithmInfo referenceAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "reference";
  info.summary = "ground truth: Embree shadow rays to every light sample, V = visible fraction";
  info.reference = "Monte Carlo area-light visibility with stratified samples; Embree 3 (Wald et al. 2014)";
  info.params = {
      {"samples", ParamType::Int, "256", "samples", "light samples per pixel: 1, 16, 64, 128, 256, 1024 or 4096", {}, 1, 4096},
      {"pattern", ParamType::Choice, "jittered", "", "stratification of the samples (rt/light_samples.h)",
       {"jittered", "grid", "centres"}},
      {"rotate", ParamType::Bool, "false", "", "per-pixel Cranley-Patterson rotation of the sample set", {}},
      {"seed", ParamType::Int, "0", "", "sample-set seed, combined with --seed", {}, 0, 4294967295.0},
      {"query", ParamType::Choice, "packet16", "", "Embree query: single (rtcOccluded1), packet16 (rtcOccluded16), "
                                                   "stream (rtcOccluded1M)", {"single", "packet16", "stream"}},
      {"dump_masks", ParamType::Bool, "false", "", "keep per-sample occlusion bits (written as occlusion_masks.bin)", {}},
  };
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    ReferenceParams p;
    p.samples.count = ps.getInt("samples");
    validateSampleCount(p.samples.count, "--param reference.samples");
    p.samples.pattern = parseSamplePattern(ps.getChoice("pattern"));
    p.samples.rotatePerPixel = ps.getBool("rotate");
    p.samples.seed = static_cast<std::uint64_t>(ps.getFloat("seed"));
    p.query = parseQuery(ps.getChoice("query"));
    p.dumpMasks = ps.getBool("dump_masks");
    return std::make_unique<Reference>(p);
  };
  return info;
}

}  // namespace penumbra
