// Internal: the per-receiver test shared by the methods that pick a map per pixel
// (midpoint, lispsm, psm, cascades, adaptive): the hard test of hard.h, or PCF of
// pcf.h, on any map view (General warped maps included). `filter=hard` is PCF with
// one nearest tap and no receiver plane, which is exactly hard.h's test.
#pragma once

#include <cmath>
#include <numbers>
#include <vector>

#include "penumbra/core/parallel.h"
#include "penumbra/core/random.h"
#include "penumbra/shadows/algorithm.h"
#include "penumbra/shadows/filtering.h"
#include "penumbra/shadows/params.h"
#include "penumbra/shadows/pcf.h"

namespace penumbra::detail {

struct MapFilter {
  bool pcf = false;
  PcfKernel kernel;         // pcf: taps, sampling, bilinear, early out
  double width = 1.0;       // pcf: kernel width in texels (taps x spacing)
  DepthBias bias;
  bool receiverPlane = false;
  /// Whether mapFilterVisibility reads a pyramid (build one only then).
  [[nodiscard]] bool usesPyramid() const { return pcf && pcfUsesPyramid(kernel); }
};

/// filter (hard | pcf), taps, spacing and the bias and kernel parameters of pcf,
/// with the bias defaults given (midpoint's are 0).
inline std::vector<ParamSpec> mapFilterParams(const char* biasDefault = "0.5", const char* slopeDefault = "1") {
  std::vector<ParamSpec> p = {
      {"filter", ParamType::Choice, "hard", "", "hard: one nearest texel (hard.h); pcf: percentage-closer filtering "
                                               "(pcf.h) with the parameters below", {"hard", "pcf"}},
      {"taps", ParamType::Int, "3", "taps", "pcf: kernel taps per side", {}, 1, 63},
      {"spacing", ParamType::Float, "1", "texels", "pcf: distance between neighbouring taps", {}, 0.01, 1e3},
  };
  for (ParamSpec s : pcfCommonParams()) {
    if (s.key == "bias") s.defaultValue = biasDefault;
    if (s.key == "slope_bias") s.defaultValue = slopeDefault;
    if (s.key == "receiver_plane" || s.key == "bilinear" || s.key == "sampling" || s.key == "early_out")
      s.help = "pcf: " + s.help;
    p.push_back(s);
  }
  return p;
}

inline MapFilter mapFilterFrom(const ParamSet& ps) {
  MapFilter f;
  f.pcf = ps.getChoice("filter") == "pcf";
  f.bias = depthBiasFrom(ps);
  if (f.pcf) {
    f.kernel.taps = ps.getInt("taps");
    f.kernel.sampling = ps.getChoice("sampling") == "poisson" ? PcfSampling::Poisson : PcfSampling::Grid;
    f.kernel.bilinear = ps.getBool("bilinear");
    f.kernel.earlyOut = ps.getBool("early_out");
    f.width = f.kernel.taps * ps.getFloat("spacing");
    f.receiverPlane = ps.getBool("receiver_plane");
  } else {
    f.kernel.taps = 1;
    f.kernel.bilinear = false;
    f.kernel.sampling = PcfSampling::Grid;
    f.width = 1.0;
    f.receiverPlane = false;
  }
  return f;
}

/// V of one covered view sample against one map: 0 back-facing, 1 outside the map.
/// `pyramid` (optional; read by pcf kernels of at least kPcfPyramidMinTaps taps, see
/// pcfUsesPyramid) accelerates lit and umbra kernels exactly.
inline double mapFilterVisibility(const ViewSample& s, const LightCentre& light, const LightDepthMap& map,
                                  const MinMaxPyramid* pyramid, const MapFilter& f, std::uint64_t seed,
                                  std::size_t pixel, std::size_t lightIndex) {
  const ReceiverLookup r = lookupReceiver(s, light, map.view, f.bias, f.receiverPlane);
  if (r.kind == ReceiverLookup::Kind::BackFacing) return 0.0;
  if (r.kind == ReceiverLookup::Kind::Outside) return 1.0;
  const double rot = f.pcf && f.kernel.sampling == PcfSampling::Poisson
                         ? 2.0 * std::numbers::pi * randomFloat(seed, pixel, lightIndex, 0, 0)
                         : 0.0;
  return pcfFilter(map, r, f.width, f.kernel, rot, f.pcf ? pyramid : nullptr);
}

/// The per-receiver test of mapFilterVisibility over one map per light: by default
/// the planned map (`lispsm`, `psm`, which differ only in how they plan its view);
/// a method that derives another map from it (`midpoint`) overrides buildMaps and
/// testedMap.
class OneMapFilterAlgorithm : public ShadowAlgorithm {
 public:
  explicit OneMapFilterAlgorithm(const MapFilter& f) : f_(f) {}

  void buildMaps(const ShadowInputs& in) override {
    if (f_.usesPyramid()) pyramid_.build(in.map());
  }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const LightCentre light = in.light.centre();
    const LightDepthMap& map = testedMap(in);
    forEachCoveredSample(in, vis, [&](const ViewSample& s, std::size_t p) {
      return mapFilterVisibility(s, light, map, &pyramid_, f_, in.seed, p, in.lightIndex);
    });
  }

 protected:
  /// The map the receivers are tested against (its pyramid_ built by buildMaps).
  [[nodiscard]] virtual const LightDepthMap& testedMap(const ShadowInputs& in) const { return in.map(); }

  MapFilter f_;
  MinMaxPyramid pyramid_;
};

}  // namespace penumbra::detail
