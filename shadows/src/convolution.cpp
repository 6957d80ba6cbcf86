// `convolution` (alias `csm`): convolution shadow maps (Annen et al., EGSR 2007),
// M Fourier terms of the depth test, prefiltered; see penumbra/shadows/moments.h.
// Named `convolution` because "CSM" usually means cascaded shadow maps (`cascades`);
// the mobile study's name `csm` is kept as an alias.
#include <cmath>
#include <numbers>

#include "penumbra/core/parallel.h"
#include "moment_family.h"

namespace penumbra {

namespace {

using namespace detail;

class Convolution final : public MomentAlgorithm {
 public:
  Convolution(int kernel, PrefilterKind f, int terms, double alpha, double offset, double scale)
      : MomentAlgorithm(kernel, f, false), terms_(terms), alpha_(alpha), offset_(offset), scale_(scale) {}
  [[nodiscard]] AlgorithmMemory estimateMemory(const MemoryEstimateContext& ctx) const override {
    return payloadMemory(ctx, 2 * terms_, 0);  // cos and sin of every term
  }
  void buildMaps(const ShadowInputs& in) override {
    range_ = depthRange(in.map());
    const int W = in.map().width(), H = in.map().height(), M = terms_;
    image_.resize(W, H, 2 * M);
    parallelFor(0, static_cast<std::size_t>(H), 1, [&](std::size_t yy) {
      const int y = static_cast<int>(yy);
        for (int x = 0; x < W; ++x) {
          const double d = toCsmDepth(normalizedDepth(in.map(), range_, x, y));
          float* o = image_.at(x, y);
          // cos and sin of (2k - 1) pi d by angle addition: one sincos per texel, then a
          // rotation by 2 pi d per term (in double; the error after 16 terms is ~1e-15).
          const double c1 = std::cos(std::numbers::pi * d), s1 = std::sin(std::numbers::pi * d);
          const double c2 = c1 * c1 - s1 * s1, s2 = 2.0 * s1 * c1;
          double ck = c1, sk = s1;
          for (int k = 1; k <= M; ++k) {
            o[2 * (k - 1)] = static_cast<float>(ck);
            o[2 * (k - 1) + 1] = static_cast<float>(sk);
            const double nc = ck * c2 - sk * s2, ns = sk * c2 + ck * s2;
            ck = nc;
            sk = ns;
          }
        }
    });
    prefilter(image_, kernel_, filter_, scratch_);
  }

 protected:
  double visibility(double z, const ReceiverLookup& r) const override {
    float basis[32];
    sampleBilinear(image_, r.sx, r.sy, basis);
    const double zr = toCsmDepth(z) - offset_;  // in [0, 1 - 2 offset]: d - zr stays in (-1, 1)
    double v = 0.5;
    for (int k = 1; k <= terms_; ++k) {
      const double ck = std::numbers::pi * (2 * k - 1);
      const double damp = std::exp(-alpha_ * (static_cast<double>(k) / terms_) * (static_cast<double>(k) / terms_));
      // sin(c_k (d - z)) = sin(c_k d) cos(c_k z) - cos(c_k d) sin(c_k z), with filtered basis values.
      v += 2.0 / ck * damp * (basis[2 * (k - 1) + 1] * std::cos(ck * zr) - basis[2 * (k - 1)] * std::sin(ck * zr));
    }
    return std::clamp(scale_ * (v - 0.5) + 0.5, 0.0, 1.0);
  }

 private:
  /// Normalised depth mapped into [offset, 1 - offset], so that the offset receiver
  /// depth stays >= 0 and the argument d - z of the period-2 series stays in
  /// (-1, 1), away from the wrap-around point where it is 1/2.
  [[nodiscard]] double toCsmDepth(double zn) const { return offset_ + (1.0 - 2.0 * offset_) * zn; }
  int terms_;
  double alpha_, offset_, scale_;
};

}  // namespace

AlgorithmInfo convolutionAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "convolution";
  info.aliases = {"csm"};
  info.summary = "convolution shadow maps: M Fourier terms of the depth test, prefiltered";
  info.reference = "T. Annen, T. Mertens, P. Bekaert, H.-P. Seidel, J. Kautz, Convolution Shadow Maps, EGSR 2007";
  info.params = filterParams();
  info.params.push_back({"terms", ParamType::Int, "8", "", "M: Fourier terms (2M channels)", {}, 4, 16});
  info.params.push_back({"alpha", ParamType::Float, "1", "", "ringing suppression: term k is scaled by exp(-alpha (k/M)^2)",
                         {}, 0.0, 100.0});
  info.params.push_back({"offset", ParamType::Float, "0.05", "normalised depth",
                         "receiver offset towards the light applied before reconstruction", {}, 0.0, 0.25});
  info.params.push_back({"scale", ParamType::Float, "2", "", "sharpening V = clamp(scale (f - 1/2) + 1/2); 1 = the pure "
                                                             "reconstruction, whose ripples reach 0.98 and 0.02", {}, 1.0, 16.0});
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    return std::make_unique<Convolution>(oddTaps("convolution", ps, "kernel"), prefilterFrom(ps), ps.getInt("terms"), ps.getFloat("alpha"),
                                 ps.getFloat("offset"), ps.getFloat("scale"));
  };
  return info;
}

}  // namespace penumbra
