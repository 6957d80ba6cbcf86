#include "projection_params.h"

#include "penumbra/core/error.h"

namespace penumbra {

std::vector<ParamSpec> vagueParams() {
  return {
      {"shape", ParamType::Choice, "quad", "", "the vague shape: quad (RTShadow's choice, §4.2) or ellipse (§3.3), "
                                               "with the hull's area, centroid and principal axes", {"quad", "ellipse"}},
      {"segments", ParamType::Int, "32", "vertices", "shape=ellipse: vertices of the ellipse polygon", {}, 3, 256},
  };
}

std::vector<ParamSpec> detailedParams() {
  std::vector<ParamSpec> p = {
      {"positions", ParamType::Int, "8", "positions", "K, jitter positions on the light (the paper's example: 8); "
                                                      "jitter=set takes K = samples instead", {}, 1, 4096},
      {"jitter", ParamType::Choice, "centre", "", "jitter positions: centre (clustered toward the light's centre, "
                                                  "§4.4.3), uniform (stratified over the light), set (the shared "
                                                  "light-sample set of the reference)", {"centre", "uniform", "set"}},
      {"centre_sigma", ParamType::Float, "0.25", "light widths", "jitter=centre: standard deviation of the normal "
                                                                 "distribution, truncated at half the light's width",
       {}, 0.01, 100.0},
      {"clip", ParamType::Bool, "true", "", "scissor the jitter passes and the accumulation to the detailed shadows' "
                                            "screen bounds (§4.4.1); false covers the whole image", {}},
  };
  for (ParamSpec s : lightSampleParams()) {
    if (s.key == "seed") s.help = "seed of the jitter positions (every kind), combined with the run's seed";
    else if (s.key == "rotate") s.help = "must stay false: projection shadows use one set of positions for every pixel";
    else s.help = "jitter=set: " + s.help;
    p.push_back(s);
  }
  return p;
}

std::vector<ParamSpec> heuristicParams() {
  return {
      {"budget_ms", ParamType::Float, "4", "ms", "frame budget of the shadow stages (build, passes, visibility) "
                                                 "under the cost model", {}, 0.0, 1e6},
      {"w_distance", ParamType::Float, "1", "", "weight of the distance term (§3.5.1)", {}, 0.0, 1e6},
      {"w_motion", ParamType::Float, "1", "", "weight of the motion term (§3.5.2)", {}, 0.0, 1e6},
      {"w_periphery", ParamType::Float, "1", "", "weight of the periphery term (§3.5.3)", {}, 0.0, 1e6},
      {"w_light_extent", ParamType::Float, "1", "", "weight of the light-extent term (§3.5.4)", {}, 0.0, 1e6},
      {"w_occluder_ratio", ParamType::Float, "1", "", "weight of the occluder-position term (§3.5.5)", {}, 0.0, 1e6},
      {"motion_scale", ParamType::Float, "0.01", "diagonals/frame", "screen speed that halves the motion term", {},
       1e-6, 1e6},
      {"min_penumbra_px", ParamType::Float, "1", "pixels", "detailed only when the estimated penumbra is at least "
                                                           "this wide on screen", {}, 0.0, 1e6},
  };
}

void readProjectionParams(const std::string& algorithm, const ParamSet& ps, ProjectionShadowSettings& s) {
  const auto& v = ps.values();
  if (v.count("shape")) {
    s.vagueShape = ps.getChoice("shape") == "ellipse" ? VagueShape::Ellipse : VagueShape::Quad;
    s.ellipseSegments = ps.getInt("segments");
  }
  if (v.count("jitter")) {
    const std::string& j = ps.getChoice("jitter");
    s.jitter.kind = j == "set" ? JitterKind::Set : j == "uniform" ? JitterKind::Uniform : JitterKind::Centre;
    s.jitter.positions = ps.getInt("positions");
    s.jitter.centreSigma = ps.getFloat("centre_sigma");
    s.jitter.samples = lightSampleSettings(ps);
    s.jitter.seed = s.jitter.samples.seed;
    if (s.jitter.samples.rotatePerPixel)
      paramError(algorithm, "rotate", "true",
                 "projection shadows draw one set of light positions for every pixel; rotate must be false");
    s.clip = ps.getBool("clip");
  }
  if (v.count("budget_ms")) {
    s.budgetMs = ps.getFloat("budget_ms");
    s.weights = {ps.getFloat("w_distance"), ps.getFloat("w_motion"), ps.getFloat("w_periphery"),
                 ps.getFloat("w_light_extent"), ps.getFloat("w_occluder_ratio")};
    s.motionScale = ps.getFloat("motion_scale");
    s.minPenumbraPx = ps.getFloat("min_penumbra_px");
  }
}

}  // namespace penumbra
