#include "penumbra/study/columns.h"

#include "penumbra/eval/metrics.h"

namespace penumbra {

const std::vector<ResultsColumn>& resultsMetricColumns() {
  static const std::vector<ResultsColumn> columns = [] {
    std::vector<ResultsColumn> c;
    auto region = [&](const std::string& prefix, const std::string& where) {
      c.push_back({prefix + "rmse", "", "root-mean-square of V - V_ref over " + where});
      c.push_back({prefix + "mae", "", "mean |V - V_ref| over " + where});
      c.push_back({prefix + "max_abs", "", "largest |V - V_ref| over " + where});
      c.push_back({prefix + "p99_abs", "", "99th percentile of |V - V_ref| over " + where});
      c.push_back({prefix + "pixels", "pixels", "pixels in " + where});
    };
    region("", "covered pixels");
    region("umbra_", "the truth's umbra (V_ref <= 0.02)");
    region("lit_", "the truth's lit region (V_ref >= 0.98)");
    region("penumbra_", "the truth's penumbra (0.02 < V_ref < 0.98)");
    c.push_back({"light_leak", "fraction", "covered pixels with V - V_ref > 0.1"});
    c.push_back({"over_darkening", "fraction", "covered pixels with V_ref - V > 0.1"});
    c.push_back({"artifacts", "regions", "connected regions (8-connected) of |V - V_ref| > threshold of at least "
                                         "artifact_min_pixels pixels (smooth edge)"});
    c.push_back({"artifact_pixels", "pixels", "pixels in those regions"});
    c.push_back({"overlap_rmse", "", "RMSE where two or more occluders' shadows overlap (homogeneous overlap); "
                                     "empty unless the study sets overlap"});
    c.push_back({"overlap_mae", "", "mean |V - V_ref| over the same region"});
    c.push_back({"overlap_pixels", "pixels", "pixels of the overlap region"});
    c.push_back({"combined_rmse", "", "RMSE of the light-weighted visibility of all lights (multiple lights); "
                                      "the same on every light's row"});
    c.push_back({"combined_mae", "", "mean absolute error of the same"});
    c.push_back({"temporal_instability", "", "mean |(V_t - V_t-1) - (V_ref,t - V_ref,t-1)| over pixels covered in "
                                             "both frames (smooth motion); empty for a scene's first frame"});
    c.push_back({"sample_agreement", "fraction", "(pixel, light sample) pairs whose occlusion bit equals the truth's; "
                                                 "empty unless both keep masks over the same samples"});
    for (const auto& [name, v] : metricColumns(VisibilityMetrics{}, "receiver_"))
      c.push_back({name, "", "the same as " + name.substr(9) + ", over the pixels of the scene's receiver planes "
                             "(scenes.md); empty for scenes without receivers"});
    c.push_back({"mismatch", "fraction", "covered pixels whose binary visibility (V >= 1/2) differs from the truth's "
                                         "(aliasing against a hard truth: afsm or reference with 1 sample)"});
    c.push_back({"mismatch_over_dark", "fraction", "covered pixels with V < 1/2 where the truth is >= 1/2"});
    c.push_back({"mismatch_leak", "fraction", "covered pixels with V >= 1/2 where the truth is < 1/2"});
    c.push_back({"texel_px_median", "pixels", "median texel footprint over the pixels a map decides; empty unless the "
                                              "study sets texel_footprint, and for mapless algorithms"});
    c.push_back({"texel_px_p90", "pixels", "90th percentile of the same"});
    c.push_back({"texel_undersampled", "fraction", "pixels a map decides whose texel footprint exceeds one pixel"});
    for (const char* stage : {"shadow", "map_build", "light_plan", "light_raster", "view_raster", "total"}) {
      c.push_back({std::string(stage) + "_ms", "ms", std::string("median wall time of the ") + stage +
                                                         " stage over the cell's repetitions (shadow, map_build, "
                                                         "light_plan and light_raster: this light; view_raster, "
                                                         "total: the frame)"});
      c.push_back({std::string(stage) + "_ms_min", "ms", "the same, minimum over the repetitions"});
    }
    c.push_back({"shadow_stages_ms", "ms", "median over the repetitions of the frame's shadow work: every light's "
                                           "light_plan + light_raster + map_build + shadow (what a shadow budget covers)"});
    c.push_back({"shadow_stages_ms_min", "ms", "the same, minimum over the repetitions"});
    c.push_back({"fps", "1/s", "1000 / total_ms: frames per second of the whole frame"});
    c.push_back({"cpu_use", "", "process CPU time over wall time during the cell's renders (2 = two cores busy)"});
    return c;
  }();
  return columns;
}

bool isResultsMetric(const std::string& name) {
  if (name.rfind("counter.", 0) == 0 && name.size() > 8) return true;
  for (const ResultsColumn& c : resultsMetricColumns())
    if (c.name == name) return true;
  return false;
}

std::string resultsMetricHelp() {
  return "e.g. rmse, penumbra_rmse, light_leak, artifacts, temporal_instability, sample_agreement, shadow_ms, fps, "
         "counter.<name>; docs/studies.md lists them all";
}

}  // namespace penumbra
