// `lispsm`: light space perspective shadow maps (M. Wimmer, D. Scherzer, W.
// Purgathofer, "Light Space Perspective Shadow Maps", EGSR 2004; §2.3.2 of the mobile
// study), for directional lights.
//
// The map of a sun is warped by a perspective P whose axis is perpendicular to the
// light, along the view direction projected onto the plane perpendicular to it, so
// light rays stay parallel (texels stay light lines) while texels near the viewer
// shrink. P's centre lies n before the receivers' near side; n sets the warp:
//     n_opt = (z_n + sqrt(z_n z_f)) / sin(gamma)
// (the paper's optimum; the study's equation (1) is gamma = 90 degrees), with z_n, z_f
// the receivers' actual nearest and farthest camera depths (fitted, as the study's
// Figure 16) and gamma the angle between view and light. n -> infinity is the uniform
// map; when the view is parallel to the light (gamma ~ 0) there is no warp axis and
// the uniform map is used. Geometry and the shared depth row: light_views.h.
#include <cmath>

#include "map_filter.h"
#include "penumbra/shadows/light_views.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

namespace {

using namespace detail;

constexpr double kMarginTexels = 4.0;  // as the default directional map (algorithm.cpp)

class Lispsm final : public OneMapFilterAlgorithm {
 public:
  Lispsm(const MapFilter& f, double n) : OneMapFilterAlgorithm(f), n_(n) {}

  void beginFrame(const FrameContext& frame) override { requireLightTypes(frame, "lispsm", kDirectionalLights); }

  [[nodiscard]] std::vector<LightPass> planLightPasses(const LightPassContext& ctx) const override {
    LightPass p;
    p.label = "lispsm map";
    p.raster = ctx.raster;
    const std::vector<glm::dvec3> focus = coveredPositions(ctx.view);
    double zn = 0.0, zf = 0.0;
    info_ = WarpInfo{};
    if (!viewDepthRange(ctx.view, zn, zf)) {
      p.view = makeDirectionalView(ctx.light, ctx.world, focus, ctx.light.map.width, ctx.light.map.height, kMarginTexels);
      return {p};
    }
    p.view = lispsmView(ctx.light, ctx.world, ctx.camera, focus, zn, zf, n_, ctx.light.map.width, ctx.light.map.height,
                        kMarginTexels, &info_);
    return {p};
  }

  [[nodiscard]] Counters counters() const override {
    return {{"warped", info_.warped ? 1.0 : 0.0},
            {"sin_gamma", info_.sinGamma},
            {"n", std::isfinite(info_.n) ? info_.n : -1.0},
            {"n_opt", std::isfinite(info_.nOpt) ? info_.nOpt : -1.0}};
  }

 private:
  double n_;
  mutable WarpInfo info_;  // of the last plan (the light being rendered), for the counters
};

}  // namespace

AlgorithmInfo lispsmAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "lispsm";
  info.summary = "light space perspective shadow maps: a sun's map warped along the view, n = n_opt by default";
  info.reference = "M. Wimmer, D. Scherzer, W. Purgathofer, Light Space Perspective Shadow Maps, EGSR 2004";
  info.lights = kDirectionalLights;
  info.params = {{"n", ParamType::Float, "0", "scene units",
                  "distance from the warp's centre to the receivers' near side; 0 = n_opt = (z_n + sqrt(z_n z_f)) / "
                  "sin(gamma); larger is weaker (uniform as n -> infinity)",
                  {}, 0.0, 1e12}};
  for (auto& p : mapFilterParams()) info.params.push_back(p);
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    return std::make_unique<Lispsm>(mapFilterFrom(ps), ps.getFloat("n"));
  };
  return info;
}

}  // namespace penumbra
