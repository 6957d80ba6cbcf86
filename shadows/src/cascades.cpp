// `cascades`: z-partitioned (cascaded) shadow maps (Lloyd, Tuft, Yoon & Manocha,
// "Warping and Partitioning for Low Error Shadow Maps", EGSR 2006; Lauritzen, Salvi &
// Lefohn, "Sample Distribution Shadow Maps", I3D 2011; Zhang et al., "Parallel-Split
// Shadow Maps", 2006; §2.3.3 of the mobile study). Not to be confused with
// `convolution` (convolution shadow maps, alias `csm`).
//
// The view's depth range [z_n, z_f], fitted to the covered view samples' actual
// nearest and farthest depths (the study's Figure 16), is split into `count` slices
// (split = log, uniform or practical: lambda log + (1 - lambda) uniform; light_views.h).
// Each slice gets its own map fitted to the receivers in it: for a directional light
// an orthographic map (or, with warp=lispsm, each cascade warped by LiSPSM with n_opt
// from the slice's own depths: warping and partitioning together, the study's
// Figure 17); for spot, point and area lights the light's own perspective map cropped
// to the slice's receivers (so every cascade stays inside the light's frustum).
//
// Selection: a view sample at depth z uses cascade i with z_i <= z < z_{i+1}.
// Blending (`blend` > 0): in the last `blend` fraction of cascade i's depth range the
// result is (1 - t) V_i + t V_{i+1}, t rising linearly from 0 to 1 at z_{i+1}; every
// cascade's map also holds the previous cascade's band. With `split_texels` (default)
// the cascades share the light's map texels: each is (W / sqrt(count)) x (H /
// sqrt(count)), so `--map-size 2048` compares one 2048^2 map with four 1024^2 cascades.
#include <cmath>

#include "map_filter.h"
#include "penumbra/shadows/light_views.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

namespace {

using namespace detail;

constexpr double kMarginTexels = 4.0;

enum class Warp { None, Lispsm };

struct Plan {
  std::size_t lightIndex = static_cast<std::size_t>(-1);
  std::vector<double> splits;
  std::vector<int> passOf;  // cascade -> index of its pass in the plan, -1 if it holds no receiver
  std::vector<WarpInfo> warp;
};

class Cascades final : public ShadowAlgorithm {
 public:
  struct Params {
    MapFilter filter;
    int count = 4;
    SplitScheme scheme = SplitScheme::Practical;
    double lambda = 0.5, blend = 0.0;
    Warp warp = Warp::None;
    bool splitTexels = true;
  };
  explicit Cascades(const Params& p) : p_(p) {}

  void beginFrame(const FrameContext& frame) override {
    if (p_.warp == Warp::Lispsm) requireLightTypes(frame, "cascades with warp=lispsm", kDirectionalLights);
  }

  [[nodiscard]] std::vector<LightPass> planLightPasses(const LightPassContext& ctx) const override {
    Plan& plan = plan_;
    plan = Plan{};
    plan.lightIndex = ctx.lightIndex;
    double zn = 0.0, zf = 0.0;
    if (!viewDepthRange(ctx.view, zn, zf)) return {};  // nothing visible: no receiver needs a map
    if (!(zf > zn)) zf = zn * (1.0 + 1e-6) + 1e-12;
    plan.splits = cascadeSplits(zn, zf, p_.count, p_.scheme, p_.lambda);
    plan.passOf.assign(p_.count, -1);
    plan.warp.assign(p_.count, WarpInfo{});
    // Receivers of each cascade, with the previous cascade's blend band.
    std::vector<std::vector<glm::dvec3>> focus(p_.count);
    std::vector<double> lo(p_.count, 1e300), hi(p_.count, -1e300);
    auto add = [&](int c, const ViewSample& s) {
      focus[c].emplace_back(s.wsPos);
      lo[c] = std::min(lo[c], static_cast<double>(s.viewDepth));
      hi[c] = std::max(hi[c], static_cast<double>(s.viewDepth));
    };
    for (const ViewSample& s : ctx.view.samples) {
      if (!s.covered()) continue;
      const int c = cascadeOf(plan.splits, s.viewDepth);
      add(c, s);
      if (cascadeBlendWeight(plan.splits, c, s.viewDepth, p_.blend) > 0.0) add(c + 1, s);
    }
    const double shrink = p_.splitTexels ? 1.0 / std::sqrt(static_cast<double>(p_.count)) : 1.0;
    const int W = std::max(1, static_cast<int>(std::lround(ctx.light.map.width * shrink)));
    const int H = std::max(1, static_cast<int>(std::lround(ctx.light.map.height * shrink)));
    const RasterView base = ctx.light.directional() ? RasterView{} : makeLightView(ctx.light, ctx.world);
    std::vector<LightPass> passes;
    for (int c = 0; c < p_.count; ++c) {
      if (focus[c].empty()) continue;
      LightPass pass;
      pass.label = "cascade " + std::to_string(c);
      pass.raster = ctx.raster;
      if (ctx.light.directional()) {
        if (p_.warp == Warp::Lispsm)
          pass.view = lispsmView(ctx.light, ctx.world, ctx.camera, focus[c], lo[c], hi[c], 0.0, W, H, kMarginTexels,
                                 &plan.warp[c]);
        else
          pass.view = makeDirectionalView(ctx.light, ctx.world, focus[c], W, H, kMarginTexels);
      } else if (!cropToFocus(base, focus[c], W, H, kMarginTexels, pass.view)) {
        continue;  // its receivers are all outside the light's frustum: lit, no map
      }
      plan.passOf[c] = static_cast<int>(passes.size());
      passes.push_back(std::move(pass));
    }
    return passes;
  }

  void buildMaps(const ShadowInputs& in) override {
    PENUMBRA_CHECK(plan_.lightIndex == in.lightIndex, "cascades: maps of light ", in.lightIndex, " without its plan");
    pyramids_.resize(in.maps.size());
    if (f().usesPyramid())
      for (std::size_t m = 0; m < in.maps.size(); ++m) pyramids_[m].build(in.maps[m]);
  }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const LightCentre light = in.light.centre();
    const Plan& plan = plan_;
    forEachCoveredSample(in, vis, [&](const ViewSample& s, std::size_t p) {
      if (plan.splits.empty()) return 1.0;
      auto test = [&](int c) {
        const int m = plan.passOf[c];
        return m < 0 ? 1.0 : mapFilterVisibility(s, light, in.maps[m], &pyramids_[m], f(), in.seed, p, in.lightIndex);
      };
      const int c = cascadeOf(plan.splits, s.viewDepth);
      double v = test(c);
      const double t = cascadeBlendWeight(plan.splits, c, s.viewDepth, p_.blend);
      if (t > 0.0) v = (1.0 - t) * v + t * test(c + 1);
      return v;
    });
  }

  void mapOfPixels(const ShadowInputs& in, std::span<std::int32_t> mapIndex) const override {
    for (std::size_t p = 0; p < in.view.samples.size(); ++p) {
      const ViewSample& s = in.view.samples[p];
      mapIndex[p] = s.covered() && !plan_.splits.empty() ? plan_.passOf[cascadeOf(plan_.splits, s.viewDepth)] : -1;
    }
  }

  [[nodiscard]] Counters counters() const override {
    Counters c{{"cascades", static_cast<double>(p_.count)}};
    for (std::size_t i = 0; i < plan_.splits.size(); ++i) c.emplace_back("split_" + std::to_string(i), plan_.splits[i]);
    if (p_.warp == Warp::Lispsm)
      for (std::size_t i = 0; i < plan_.warp.size(); ++i)
        c.emplace_back("n_" + std::to_string(i), std::isfinite(plan_.warp[i].n) ? plan_.warp[i].n : -1.0);
    return c;
  }

  /// The current plan (tests: which cascade holds which depth).
  [[nodiscard]] const std::vector<double>& splits() const { return plan_.splits; }

 private:
  [[nodiscard]] const MapFilter& f() const { return p_.filter; }
  Params p_;
  mutable Plan plan_;  // of the light being rendered: planLightPasses runs just before its maps are used
  std::vector<MinMaxPyramid> pyramids_;
};

}  // namespace

AlgorithmInfo cascadesAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "cascades";
  info.summary = "cascaded shadow maps: the view depth range split into slices, one fitted map each (z-partitioning)";
  info.reference = "D. B. Lloyd et al., Warping and Partitioning for Low Error Shadow Maps, EGSR 2006; A. Lauritzen, M. "
                   "Salvi, A. Lefohn, Sample Distribution Shadow Maps, I3D 2011; F. Zhang et al., Parallel-Split Shadow "
                   "Maps, 2006";
  info.params = {
      {"count", ParamType::Int, "4", "cascades", "number of depth slices, each with its own map", {}, 1, 8},
      {"split", ParamType::Choice, "practical", "", "split scheme: log, uniform, or practical (lambda log + (1 - "
                                                    "lambda) uniform)", {"log", "uniform", "practical"}},
      {"lambda", ParamType::Float, "0.5", "", "practical split: weight of the logarithmic scheme", {}, 0.0, 1.0},
      {"warp", ParamType::Choice, "none", "", "none: orthographic cascades; lispsm: each cascade warped by LiSPSM "
                                              "(directional lights)", {"none", "lispsm"}},
      {"blend", ParamType::Float, "0", "", "fraction of each cascade's depth range, at its far end, blended into the "
                                           "next", {}, 0.0, 0.5},
      {"split_texels", ParamType::Bool, "true", "", "share the light's map texels: each cascade is (W x H) / count; "
                                                    "false: each is W x H", {}},
  };
  for (auto& p : mapFilterParams()) info.params.push_back(p);
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    Cascades::Params p;
    p.filter = mapFilterFrom(ps);
    p.count = ps.getInt("count");
    const std::string s = ps.getChoice("split");
    p.scheme = s == "log" ? SplitScheme::Logarithmic : s == "uniform" ? SplitScheme::Uniform : SplitScheme::Practical;
    p.lambda = ps.getFloat("lambda");
    p.warp = ps.getChoice("warp") == "lispsm" ? Warp::Lispsm : Warp::None;
    p.blend = ps.getFloat("blend");
    p.splitTexels = ps.getBool("split_texels");
    return std::make_unique<Cascades>(p);
  };
  return info;
}

}  // namespace penumbra
