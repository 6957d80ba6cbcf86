// `esm`: exponential shadow maps (Annen et al., GI 2008), stored as exp(c (z - 1))
// and filtered linearly (c <= 80) or in log space; see penumbra/shadows/moments.h.
#include <cmath>
#include <numbers>

#include "penumbra/core/parallel.h"
#include "moment_family.h"

namespace penumbra {

namespace {

using namespace detail;

class Esm final : public MomentAlgorithm {
 public:
  Esm(int kernel, PrefilterKind f, bool sat, double c, bool study) : MomentAlgorithm(kernel, f, sat), c_(c), study_(study) {}
  [[nodiscard]] AlgorithmMemory estimateMemory(const MemoryEstimateContext& ctx) const override {
    // ExactSummedAreaTable: 24 bytes per entry; log space (c > 80) filters in place
    // through a second image.
    AlgorithmMemory a = payloadMemory(ctx, 1, 24);
    if (!sat_ && !linear()) a.bytes += 4 * ctx.largestMap();
    return a;
  }
  void buildMaps(const ShadowInputs& in) override {
    range_ = depthRange(in.map());
    if (sat_) {
      buildExpLogImage(in.map(), range_, c_, image_);
      // exp(c (z - 1)) lies in (0, 1] but spans e^-c..1: a double table's box sums
      // cancel to rounding residue in front of lit surfaces (V = 0 there), so the
      // table holds the values exactly (ExactSummedAreaTable).
      exactSat_.build(image_, [](double l) { return std::exp(l); });
    } else if (linear()) {
      // exp(c (z - 1)) in (0, 1] stays a normal float for c <= kLinearMaxExponent, so
      // it can be filtered linearly (cheaper than log space, same result up to rounding).
      prefilterRows(ExpRows(in.map(), range_, c_, true), kernel_, filter_, image_, scratch_,
                    /*runningSum=*/false);  // values span 1e-35..1
    } else {
      buildExpLogImage(in.map(), range_, c_, image_);
      prefilterLogSpace(image_, kernel_, filter_, scratch_.image);
    }
  }

 protected:
  double visibility(double z, const ReceiverLookup& r) const override {
    double logMean;
    if (sat_) {
      const double h = 0.5 * kernel_;
      const double m = exactSat_.boxMean(r.sx - h, r.sy - h, r.sx + h, r.sy + h);
      logMean = m > 0.0 ? std::log(m) : -1e30;
    } else if (linear()) {
      float m;
      sampleBilinear(image_, r.sx, r.sy, &m);
      logMean = m > 0.0f ? std::log(static_cast<double>(m)) : -1e30;
    } else {
      logMean = sampleBilinearLog(image_, r.sx, r.sy);
    }
    return esmVisibility(z, logMean, c_, study_);
  }

 private:
  static constexpr double kLinearMaxExponent = 80.0;  // exp(-80) = 1.8e-35 > FLT_MIN
  [[nodiscard]] bool linear() const { return c_ <= kLinearMaxExponent; }
  ExactSummedAreaTable exactSat_;
  double c_;
  bool study_;
};

}  // namespace

AlgorithmInfo esmAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "esm";
  info.summary = "exponential shadow maps: exp(c z) filtered in log space";
  info.reference = "T. Annen, T. Mertens, H.-P. Seidel, E. Flerackers, J. Kautz, Exponential Shadow Maps, GI 2008";
  info.params = filterParams();
  info.params.push_back({"sat", ParamType::Bool, "false", "",
                         "box-filter through an exact summed-area table instead of prefiltering (exponent <= 80)", {}});
  info.params.push_back({"exponent", ParamType::Float, "80", "1 / normalised depth", "c: sharpness of the exponential test",
                         {}, 0.1, 1000.0});
  info.params.push_back({"clamp", ParamType::Choice, "none", "", "study: the mobile study's clamp(exp, 0.5, 1) remapped to V",
                         {"none", "study"}});
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    if (ps.getBool("sat") && ps.getFloat("exponent") > 80.0)
      paramError("esm", "exponent", ps.values().at("exponent"),
                 "sat=true supports exponents up to 80 (the table holds exp(c (z - 1)) in fixed point down to "
                 "e^-110); without sat, larger exponents are filtered in log space");
    return std::make_unique<Esm>(oddTaps("esm", ps, "kernel"), prefilterFrom(ps), ps.getBool("sat"), ps.getFloat("exponent"),
                                 ps.getChoice("clamp") == "study");
  };
  return info;
}

}  // namespace penumbra
