// `psm`: perspective shadow maps (M. Stamminger, G. Drettakis, "Perspective Shadow
// Maps", SIGGRAPH 2002; §2.3.2 of the mobile study), for directional lights.
//
// The map is rendered in the camera's post-perspective space, where the scene is
// already warped the way the view samples it: there the sun is a point light (in
// front of the camera when it faces the viewer, "beyond infinity" when it is behind,
// a direction when it is perpendicular to the view), and its perspective image,
// fitted to the receivers, gives texels that shrink near the camera. The paper's fix
// for casters behind the camera, the virtual camera moved back until every caster is
// in front of it, is `move_back` (default on). With Penumbra's depth row (the
// light-space depth along each texel's light line; light_views.h) casters behind the
// camera are never lost, so moving back only changes the warp (it weakens it, as the
// paper notes: it reintroduces perspective aliasing). When the sun lies among the
// receivers in post-perspective space (the duelling frusta: the sun in front of the
// viewer, its image inside the view) no single perspective holds them: the uniform
// map is used and the counter `fallback_uniform` is 1.
#include <cmath>

#include "map_filter.h"
#include "penumbra/shadows/light_views.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

namespace {

using namespace detail;

constexpr double kMarginTexels = 4.0;

class Psm final : public OneMapFilterAlgorithm {
 public:
  Psm(const MapFilter& f, bool moveBack) : OneMapFilterAlgorithm(f), moveBack_(moveBack) {}

  void beginFrame(const FrameContext& frame) override { requireLightTypes(frame, "psm", kDirectionalLights); }

  [[nodiscard]] std::vector<LightPass> planLightPasses(const LightPassContext& ctx) const override {
    LightPass p;
    p.label = "psm map";
    p.raster = ctx.raster;
    const std::vector<glm::dvec3> focus = coveredPositions(ctx.view);
    double zn = 0.0, zf = 0.0;
    info_ = WarpInfo{};
    if (!viewDepthRange(ctx.view, zn, zf)) zn = zf = 0.0;
    p.view = psmView(ctx.light, ctx.world, ctx.camera, focus, zn, zf, moveBack_, ctx.light.map.width,
                     ctx.light.map.height, kMarginTexels, &info_);
    return {p};
  }

  [[nodiscard]] Counters counters() const override {
    return {{"warped", info_.warped ? 1.0 : 0.0},
            {"fallback_uniform", info_.fallback ? 1.0 : 0.0},
            {"move_back", info_.moveBack},
            {"light_pps_w", info_.pssLightW},
            {"sin_gamma", info_.sinGamma}};
  }

 private:
  bool moveBack_;
  mutable WarpInfo info_;  // of the last plan, for the counters
};

}  // namespace

AlgorithmInfo psmAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "psm";
  info.summary = "perspective shadow maps: a sun's map rendered in the camera's post-perspective space";
  info.reference = "M. Stamminger, G. Drettakis, Perspective Shadow Maps, SIGGRAPH 2002";
  info.lights = kDirectionalLights;
  info.params = {{"move_back", ParamType::Bool, "true", "",
                  "move the virtual camera back until every caster towards the sun is in front of it (the paper's fix "
                  "for casters behind the camera)",
                  {}}};
  for (auto& p : mapFilterParams()) info.params.push_back(p);
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    return std::make_unique<Psm>(mapFilterFrom(ps), ps.getBool("move_back"));
  };
  return info;
}

}  // namespace penumbra
