// `midpoint`: mid-point shadow maps (A. Woo, "The shadow depth map revisited",
// Graphics Gems III, 1992; §2.3.1 of the mobile study).
//
// The light pass keeps the two nearest surfaces of every texel (RasterConfig::
// secondDepth: the rasterizer tracks a second depth layer in the same pass, so no
// second rasterization), and the test compares against their mid-point:
//     lit  <=>  lsDepth(p) - bias <= (z1 + z2) / 2,
// z2 = +infinity where only one surface covers the texel (then nothing behind it can
// be shadowed by it, and the one surface is lit). A lit surface is the first layer,
// so it lies half the layer gap in front of the test depth: no bias is needed where
// the gap is larger than the depth error (the default bias is 0). Where the layers
// meet, at silhouettes and where thin objects touch their receivers, the gap vanishes
// and acne and light leaks return (the study's Figure 12).
//
// Departure: the paper stores the mid-point depth; we keep both layers and average
// at build time (the same), and the test may be PCF over the mid-point map.
#include <algorithm>
#include <cmath>

#include "map_filter.h"
#include "penumbra/core/parallel.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

namespace {

using namespace detail;

class Midpoint final : public OneMapFilterAlgorithm {
 public:
  explicit Midpoint(const MapFilter& f) : OneMapFilterAlgorithm(f) {}

  [[nodiscard]] std::vector<LightPass> planLightPasses(const LightPassContext& ctx) const override {
    LightPass p = defaultLightPass(ctx);
    p.label = "map (two depth layers)";
    p.raster.secondDepth = true;
    return {p};
  }

  void buildMaps(const ShadowInputs& in) override {
    const LightDepthMap& m = in.map();
    PENUMBRA_CHECK(m.lsDepth2.size() == m.lsDepth.size(), "midpoint: the pass kept no second depth layer");
    mid_.view = m.view;
    mid_.lsDepth.resize(m.lsDepth.size());
    parallelFor(0, m.lsDepth.size(), 4096, [&](std::size_t i) {
      const float z1 = m.lsDepth[i], z2 = m.lsDepth2[i];
      // Averaged in double: (z1 + z2) / 2 of two floats is then exact before rounding.
      mid_.lsDepth[i] = std::isfinite(z2) ? static_cast<float>(0.5 * (static_cast<double>(z1) + z2))
                                          : std::numeric_limits<float>::infinity();
    });
    if (f_.usesPyramid()) pyramid_.build(mid_);
  }

 private:
  /// The midpoint depths, tested instead of the planned map.
  [[nodiscard]] const LightDepthMap& testedMap(const ShadowInputs&) const override { return mid_; }
  LightDepthMap mid_;
};

}  // namespace

AlgorithmInfo midpointAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "midpoint";
  info.summary = "mid-point shadow maps: the test depth halfway between the two nearest surfaces of each texel";
  info.reference = "A. Woo, The shadow depth map revisited, Graphics Gems III, 1992";
  info.params = mapFilterParams("0", "0");
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    return std::make_unique<Midpoint>(mapFilterFrom(ps));
  };
  return info;
}

}  // namespace penumbra
