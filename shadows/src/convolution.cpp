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
      : MomentAlgorithm(kernel, f, false), b_{terms, alpha, offset, scale} {}
  [[nodiscard]] AlgorithmMemory estimateMemory(const MemoryEstimateContext& ctx) const override {
    return payloadMemory(ctx, 2 * b_.terms, 0);  // cos and sin of every term
  }
  void buildMaps(const ShadowInputs& in) override {
    range_ = depthRange(in.map());
    prefilterRows(ConvolutionRows(in.map(), range_, b_), kernel_, filter_, image_, scratch_);
  }

 protected:
  double visibility(double z, const ReceiverLookup& r) const override {
    float basis[32];
    sampleBilinear(image_, r.sx, r.sy, basis);
    return convolutionVisibility(z, basis, b_);
  }

 private:
  ConvolutionBasis b_;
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
