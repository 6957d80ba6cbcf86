// `vsm`: variance shadow maps (Donnelly & Lauritzen, I3D 2006), with minimum
// variance, light-bleeding reduction and the derivative term; documented with the
// rest of the filtered-map family in penumbra/shadows/moments.h.
#include <cmath>
#include <numbers>

#include "penumbra/core/parallel.h"
#include "moment_family.h"

namespace penumbra {

namespace {

using namespace detail;

class Vsm final : public MomentAlgorithm {
 public:
  Vsm(int kernel, PrefilterKind f, bool sat, double minVar, double bleed, bool deriv)
      : MomentAlgorithm(kernel, f, sat), minVar_(minVar), bleed_(bleed), deriv_(deriv) {}
  [[nodiscard]] AlgorithmMemory estimateMemory(const MemoryEstimateContext& ctx) const override {
    // sat: the SummedAreaTable alone (2 doubles per entry; it sums the moment rows as
    // they are made); otherwise the moments and the prefilter's rows.
    if (sat_) return {ctx.allMaps(), false, 0, 16 * ctx.largestMap()};
    return payloadMemory(ctx, 2, 16);
  }
  void buildMaps(const ShadowInputs& in) override {
    range_ = depthRange(in.map());
    const MomentRows moments(in.map(), range_, deriv_);
    if (sat_) {
      sat_table_.build(moments);  // the moments themselves are not kept: lookups read the table
    } else {
      prefilterRows(moments, kernel_, filter_, image_, scratch_);
    }
  }

 protected:
  void moments(const ReceiverLookup& r, double (&m)[2]) const {
    if (sat_) {
      satMean(r, m);
    } else {
      float f[2];
      sampleBilinear(image_, r.sx, r.sy, f);
      m[0] = f[0];
      m[1] = f[1];
    }
  }
  double visibility(double z, const ReceiverLookup& r) const override {
    double m[2];
    moments(r, m);
    return chebyshevVisibility(z, m[0], m[1], minVar_, bleed_);
  }
  [[nodiscard]] std::vector<Aov> aovSpecs() const override {
    return {{"mean_depth", "normalised depth", "filtered first moment at the receiver", {}},
            {"variance", "normalised depth^2", "filtered variance m2 - m1^2 at the receiver, before min_variance", {}},
            {"receiver_depth", "normalised depth", "the receiver's depth compared against the moments", {}}};
  }
  void recordAovs(double z, const ReceiverLookup& r, std::size_t pixel) override {
    double m[2];
    moments(r, m);
    aovs_[0].values[pixel] = static_cast<float>(m[0]);
    aovs_[1].values[pixel] = static_cast<float>(m[1] - m[0] * m[0]);
    aovs_[2].values[pixel] = static_cast<float>(z);
  }

 private:
  double minVar_, bleed_;
  bool deriv_;
};

}  // namespace

AlgorithmInfo vsmAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "vsm";
  info.summary = "variance shadow maps: prefiltered moments, Chebyshev bound, light-bleeding reduction";
  info.reference = "W. Donnelly, A. Lauritzen, Variance Shadow Maps, I3D 2006; A. Lauritzen, GPU Gems 3 ch. 8, 2007";
  info.params = filterParams();
  info.params.push_back({"sat", ParamType::Bool, "false", "", "box-filter through a summed-area table instead of prefiltering", {}});
  info.params.push_back({"min_variance", ParamType::Float, "1e-5", "normalised depth^2",
                         "lower bound on the variance (against self-shadowing)", {}, 0.0, 1.0});
  info.params.push_back({"bleed", ParamType::Float, "0", "", "light-bleeding reduction threshold t in [0, 1); 0 = off",
                         {}, 0.0, 0.999});
  info.params.push_back({"derivative_bias", ParamType::Bool, "true", "", "add (dz/dx^2 + dz/dy^2)/4 to the second moment", {}});
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    return std::make_unique<Vsm>(oddTaps("vsm", ps, "kernel"), prefilterFrom(ps), ps.getBool("sat"), ps.getFloat("min_variance"),
                                 ps.getFloat("bleed"), ps.getBool("derivative_bias"));
  };
  return info;
}

}  // namespace penumbra
