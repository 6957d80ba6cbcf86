#include "penumbra/study/results.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "penumbra/core/error.h"
#include "penumbra/core/timer.h"
#include "penumbra/core/version.h"
#include "penumbra/eval/metrics.h"
#include "penumbra/raster/tiled_gpu.h"
#include "penumbra/study/columns.h"
#include "penumbra/study/run.h"

namespace penumbra {

namespace {

using nlohmann::json;
using ojson = nlohmann::ordered_json;

/// Loads truths and renders for temporal instability. The cells are visited frame
/// by frame (every series at frame f, then f + 1), so each buffer is read once: as the
/// current frame's, then kept for the next frame's previous.
class BufferCache {
 public:
  explicit BufferCache(StudyStore& s) : store_(s) {}
  /// Drops what frames before `frame` loaded; references returned before are invalid.
  void dropBefore(int frame) {
    std::erase_if(truths_, [&](const auto& e) { return e.second.first < frame; });
    std::erase_if(renders_, [&](const auto& e) { return e.second.first < frame; });
  }
  const TruthData& truth(const std::string& key, int frame) {
    auto it = truths_.find(key);
    if (it == truths_.end()) it = truths_.emplace(key, std::pair(frame, store_.loadTruthVisibility(key))).first;
    return it->second.second;
  }
  const std::vector<std::vector<float>>& render(const std::string& key, int frame) {
    auto it = renders_.find(key);
    if (it == renders_.end()) it = renders_.emplace(key, std::pair(frame, store_.loadRender(key).visibility)).first;
    return it->second.second;
  }

 private:
  StudyStore& store_;
  std::map<std::string, std::pair<int, TruthData>> truths_;
  std::map<std::string, std::pair<int, std::vector<std::vector<float>>>> renders_;
};

bool matches(const ojson& row, const CellSelector& s, const std::string& scene) {
  if (row.at("algorithm").get<std::string>() != s.label || row.at("scene").get<std::string>() != scene) return false;
  for (const auto& [axis, value] : s.fixed) {
    if (!row.contains(axis) || row.at(axis).is_null()) return false;
    // Rows hold sweep values as text (sizes as WxH); compare in that form.
    std::string want;
    if (value.is_string()) want = value.get<std::string>();
    else if (value.is_array() && value.size() == 2) want = value[0].dump() + "x" + value[1].dump();
    else want = value.dump();
    if (row.at(axis).get<std::string>() != want) return false;
  }
  return true;
}

// The raster columns (settings raster_stats): exact counters of rasterStatsJson, then
// timings (stage medians and the tile stage's thread busy fractions).
const char* const kRasterCounters[] = {
    "triangles_in",     "triangles_binned",  "culled_face",        "culled_frustum", "culled_no_pixel",
    "degenerate",       "clipped",           "bin_entries",        "overlap_factor", "mean_tris_per_tile",
    "max_tris_per_tile", "tiles_drawn",      "fragments_tested",   "fragments_written", "max_tile_fragments",
    "tile_imbalance",   "bin_bytes",         "tile_buffer_bytes"};
const char* const kRasterTimes[] = {"ms_setup", "ms_binning", "ms_raster", "ms_resolve", "busy_max", "busy_mean"};

std::vector<std::string> rasterColumns(const std::string& prefix) {
  std::vector<std::string> c = {prefix + ".tile_w", prefix + ".tile_h"};
  for (const char* n : kRasterCounters) c.push_back(prefix + "." + n);
  for (const char* n : kRasterTimes) c.push_back(prefix + "." + n);
  return c;
}

void putRasterColumns(ojson& row, const std::string& prefix, const json* s) {
  if (!s) {
    for (const std::string& c : rasterColumns(prefix)) row[c] = nullptr;
    return;
  }
  row[prefix + ".tile_w"] = s->at("tile").at(0);
  row[prefix + ".tile_h"] = s->at("tile").at(1);
  for (const char* n : kRasterCounters) row[prefix + "." + n] = s->at(n);
  const json& ms = s->at("ms");
  row[prefix + ".ms_setup"] = ms.at("transform_setup");
  row[prefix + ".ms_binning"] = ms.at("binning");
  row[prefix + ".ms_raster"] = ms.at("raster");
  row[prefix + ".ms_resolve"] = ms.at("resolve");
  const double wall = ms.value("tile_wall", 0.0);
  double busyMax = 0.0, busySum = 0.0;
  std::size_t n = 0;
  for (const json& b : ms.value("thread_busy", json::array())) {
    busyMax = std::max(busyMax, b.get<double>());
    busySum += b.get<double>();
    ++n;
  }
  row[prefix + ".busy_max"] = wall > 0.0 && n ? ojson(busyMax / wall) : ojson(nullptr);
  row[prefix + ".busy_mean"] = wall > 0.0 && n ? ojson(busySum / static_cast<double>(n) / wall) : ojson(nullptr);
}

// The tiled-GPU memory model (raster/tiled_gpu.h) of the light pass, per payload
// layout, with its defaults (Adreno 630's 1 MiB GMEM, no MSAA).
std::vector<std::string> gpuColumns() {
  std::vector<std::string> c;
  for (const char* l : payloadLayoutNames())
    for (const char* k : {"tiled_write", "tiled", "immediate_write", "immediate", "max_square_tile"})
      c.push_back(std::string("gpu.") + l + "." + k);
  return c;
}

void putGpuColumns(ojson& row, const json* s) {
  if (!s) {
    for (const std::string& c : gpuColumns()) row[c] = nullptr;
    return;
  }
  RasterStats st;
  st.width = s->at("image").at(0).get<int>();
  st.height = s->at("image").at(1).get<int>();
  st.tileWidth = s->at("tile").at(0).get<int>();
  st.tileHeight = s->at("tile").at(1).get<int>();
  st.trianglesBinned = s->at("triangles_binned").get<std::uint64_t>();
  st.binEntries = s->at("bin_entries").get<std::uint64_t>();
  st.fragmentsTested = s->at("fragments_tested").get<std::uint64_t>();
  st.fragmentsWritten = s->at("fragments_written").get<std::uint64_t>();
  for (const char* l : payloadLayoutNames()) {
    const PassTraffic t = passTraffic(st, payloadLayout(l));
    const std::string p = std::string("gpu.") + l + ".";
    row[p + "tiled_write"] = t.tiledWrite();
    row[p + "tiled"] = t.tiled();
    row[p + "immediate_write"] = t.immediateWrite();
    row[p + "immediate"] = t.immediate();
    row[p + "max_square_tile"] = t.maxSquareTile;
  }
}

std::string selectorText(const CellSelector& s) {
  std::string t = s.label;
  for (const auto& [k, v] : s.fixed) t += " " + k + "=" + v.dump();
  return t;
}

}  // namespace

ResultsTable aggregateResults(const StudyPlan& plan, StudyStore& store, double* metricSeconds) {
  const StudySpec& spec = *plan.spec;
  ResultsTable t;
  t.columns = {"study", "scene", "frame", "algorithm", "algo", "params"};
  for (const SweepAxis& a : spec.sweep) t.columns.push_back(a.axis);
  for (const char* c : {"light", "light_name"}) t.columns.emplace_back(c);
  for (const ResultsColumn& c : resultsMetricColumns()) t.columns.push_back(c.name);
  std::vector<std::string> counterNames;
  std::set<std::string> counterSeen;

  // Every cell, loaded once.
  std::vector<json> cells(plan.cells.size());
  for (std::size_t k = 0; k < plan.cells.size(); ++k) {
    std::optional<json> cell = store.loadCell(plan.cells[k].cellKey);
    PENUMBRA_CHECK(cell.has_value(), "cell ", plan.cells[k].cellKey, " missing after the run");
    cells[k] = std::move(*cell);
  }

  // Temporal instability between each cell and the previous cell of its series. The
  // runner stores it in the cell when it had both in memory ("temporal", naming the
  // previous cell's key, which must still be this plan's predecessor); the others are
  // computed here from the stored buffers, frame by frame (every series at a frame
  // before the next frame, so that each buffer is read once).
  const std::vector<std::ptrdiff_t> pred = seriesPredecessors(plan);
  std::vector<std::size_t> order(plan.cells.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return plan.cells[a].frame < plan.cells[b].frame;
  });
  std::map<std::size_t, std::vector<double>> temporal;
  BufferCache cache(store);
  for (std::size_t k : order) {
    if (pred[k] < 0) continue;
    const PlannedCell* c = &plan.cells[k];
    const PlannedCell* p = &plan.cells[static_cast<std::size_t>(pred[k])];
    if (const json& stored = cells[k].value("temporal", json()); stored.is_object() &&
                                                                  stored.value("previous", std::string()) == p->cellKey) {
      temporal[k] = stored.at("lights").get<std::vector<double>>();
      continue;
    }
    cache.dropBefore(p->frame);
    const TruthData& tc = cache.truth(plan.truths[c->truth].key, c->frame);
    const TruthData& tp = cache.truth(plan.truths[p->truth].key, p->frame);
    const std::vector<std::vector<float>>& vc = cache.render(c->renderKey, c->frame);
    const std::vector<std::vector<float>>& vp = cache.render(p->renderKey, p->frame);
    const Stopwatch mw;
    temporal[k] = temporalPerLight(vc, vp, tc, tp);
    if (metricSeconds) *metricSeconds += mw.seconds();
  }

  for (std::size_t k = 0; k < plan.cells.size(); ++k) {
    const PlannedCell& c = plan.cells[k];
    const json* cell = &cells[k];
    const json& r = cell->at("render");
    std::string params;
    for (auto it = cell->at("params").begin(); it != cell->at("params").end(); ++it)
      params += (params.empty() ? "" : ";") + it.key() + "=" + it.value().get<std::string>();
    const json& lights = cell->at("lights");
    for (std::size_t l = 0; l < lights.size(); ++l) {
      const json& L = lights[l];
      ojson row;
      row["study"] = spec.name;
      row["scene"] = cell->at("scene");
      row["frame"] = c.frame;
      row["algorithm"] = cell->at("algorithm");
      row["algo"] = cell->at("algo");
      row["params"] = params;
      for (const SweepAxis& a : spec.sweep) {
        auto v = std::find_if(c.sweep.begin(), c.sweep.end(), [&](const auto& kv) { return kv.first == a.axis; });
        row[a.axis] = v == c.sweep.end() ? ojson(nullptr) : ojson(v->second);
      }
      row["light"] = l;
      row["light_name"] = L.at("light_name");
      const json& m = L.at("metrics");
      for (const ResultsColumn& col : resultsMetricColumns()) {
        if (m.contains(col.name)) row[col.name] = m.at(col.name);
        else row[col.name] = nullptr;
      }
      auto tm = temporal.find(k);
      row["temporal_instability"] =
          tm != temporal.end() && l < tm->second.size() ? ojson(tm->second[l]) : ojson(nullptr);
      for (const char* stage : {"shadow", "map_build", "light_plan", "light_raster"}) {
        const json& s = L.at(std::string(stage) + "_ms");
        row[std::string(stage) + "_ms"] = s.at("median");
        row[std::string(stage) + "_ms_min"] = s.at("min");
      }
      for (const char* stage : {"view_raster", "total", "shadow_stages"}) {
        const json& s = r.at(std::string(stage) + "_ms");
        row[std::string(stage) + "_ms"] = s.at("median");
        row[std::string(stage) + "_ms_min"] = s.at("min");
      }
      const double total = r.at("total_ms").at("median").get<double>();
      row["fps"] = total > 0.0 ? 1000.0 / total : 0.0;
      row["cpu_use"] = r.at("cpu_use");
      for (auto it = L.at("counters").begin(); it != L.at("counters").end(); ++it) {
        const std::string name = "counter." + it.key();
        if (counterSeen.insert(name).second) counterNames.push_back(name);
        row[name] = it.value();
      }
      if (spec.settings.rasterStats) {
        putRasterColumns(row, "view", &r.at("view_raster"));
        const json& passes = L.at("passes");
        putRasterColumns(row, "light", passes.empty() ? nullptr : &passes.at(0).at("raster"));
        row["light.passes"] = passes.size();
        row["light.ms"] = passes.empty() ? ojson(nullptr) : ojson(passes.at(0).at("ms"));
        putGpuColumns(row, passes.empty() ? nullptr : &passes.at(0).at("raster"));
      }
      row["threads"] = r.at("threads");
      row["repeat"] = r.at("repeat");
      row["triangles"] = r.at("triangles");
      row["resolution"] = std::to_string(r.at("width").get<int>()) + "x" + std::to_string(r.at("height").get<int>());
      row["git_revision"] = r.at("git_revision");
      row["scene_hash"] = cell->at("scene_hash");
      row["visibility_hash"] = L.value("visibility_hash", std::string());
      row["key"] = c.cellKey;
      t.rows.push_back(std::move(row));
    }
  }
  for (const std::string& n : counterNames) t.columns.push_back(n);
  if (spec.settings.rasterStats) {
    for (const char* p : {"view", "light"})
      for (const std::string& c : rasterColumns(p)) t.columns.push_back(c);
    t.columns.emplace_back("light.passes");
    t.columns.emplace_back("light.ms");
    for (const std::string& c : gpuColumns()) t.columns.push_back(c);
  }
  for (const char* c : {"threads", "repeat", "triangles", "resolution", "git_revision", "scene_hash", "visibility_hash", "key"})
    t.columns.emplace_back(c);
  return t;
}

std::optional<double> selectMetric(const ResultsTable& table, const CellSelector& selector, const std::string& scene,
                                   const std::string& metric) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const ojson& row : table.rows) {
    if (!matches(row, selector, scene)) continue;
    if (!row.contains(metric) || !row.at(metric).is_number()) continue;
    sum += row.at(metric).get<double>();
    ++n;
  }
  if (n == 0) return std::nullopt;
  return sum / static_cast<double>(n);
}

json resultsJson(const StudyPlan& plan, const ResultsTable& table) {
  const StudySpec& spec = *plan.spec;
  std::vector<std::string> allScenes;
  for (const StudyScene& s : spec.scenes) allScenes.push_back(s.label);

  json claims = json::array();
  for (const Claim& c : spec.claims) {
    const std::vector<std::string>& scenes = c.scenes.empty() ? allScenes : c.scenes;
    json details = json::array();
    bool all = true, missing = false;
    for (const std::string& scene : scenes) {
      const std::optional<double> a = selectMetric(table, c.subject, scene, c.metric);
      if (!a) {
        missing = true;
        details.push_back({{"scene", scene}, {"subject", selectorText(c.subject)}, {"value", nullptr}, {"holds", nullptr}});
        continue;
      }
      if (c.kind == "threshold") {
        const bool holds = c.better == "lower" ? *a < c.value : *a > c.value;
        all = all && holds;
        details.push_back({{"scene", scene}, {"subject", selectorText(c.subject)}, {"value", *a},
                           {"threshold", c.value}, {"holds", holds}});
        continue;
      }
      for (const CellSelector& o : c.others) {
        const std::optional<double> b = selectMetric(table, o, scene, c.metric);
        if (!b) {
          missing = true;
          details.push_back({{"scene", scene}, {"subject", selectorText(c.subject)}, {"value", *a},
                             {"other", selectorText(o)}, {"other_value", nullptr}, {"holds", nullptr}});
          continue;
        }
        const bool holds = c.better == "lower" ? *a * c.factor < *b : *a > *b * c.factor;
        all = all && holds;
        details.push_back({{"scene", scene}, {"subject", selectorText(c.subject)}, {"value", *a},
                           {"other", selectorText(o)}, {"other_value", *b}, {"holds", holds}});
      }
    }
    const std::string status = !all ? "contradicted" : missing ? "not evaluated" : "supported";
    claims.push_back({{"text", c.text},
                      {"kind", c.kind},
                      {"metric", c.metric},
                      {"better", c.better},
                      {"factor", c.factor},
                      {"status", status},
                      {"details", details}});
  }

  json tables = json::array();
  for (const StudyTable& t : spec.tables) {
    const std::vector<std::string>& scenes = t.scenes.empty() ? allScenes : t.scenes;
    json rows = json::array();
    for (const auto& [label, sel] : t.rows) {
      json ours = json::object();
      for (const std::string& m : t.metrics) {
        json v = json::array();
        for (const std::string& scene : scenes) {
          const std::optional<double> x = selectMetric(table, sel, scene, m);
          v.push_back(x ? json(*x) : json(nullptr));
        }
        ours[m] = v;
      }
      json paper = nullptr;
      if (auto it = t.paper.find(label); it != t.paper.end()) {
        paper = json::array();
        for (const auto& x : it->second) paper.push_back(x ? json(*x) : json(nullptr));
      }
      rows.push_back({{"label", label}, {"cells", selectorText(sel)}, {"ours", ours}, {"paper", paper}});
    }
    tables.push_back({{"id", t.id},
                      {"title", t.title},
                      {"scenes", scenes},
                      {"metrics", t.metrics},
                      {"paper_label", t.paperLabel},
                      {"rows", rows}});
  }

  json plots = json::array();
  for (const StudyPlot& p : spec.plots)
    plots.push_back({{"id", p.id}, {"title", p.title}, {"x", p.x}, {"y", p.y}, {"log_x", p.logX}, {"log_y", p.logY},
                     {"scenes", p.scenes}});

  json rows = json::array();
  for (const auto& r : table.rows) rows.push_back(json::parse(r.dump()));
  json sweep = json::array();
  for (const SweepAxis& a : spec.sweep) sweep.push_back(a.axis);
  json algorithms = json::array();
  for (const StudyAlgorithm& a : spec.algorithms) algorithms.push_back({{"label", a.label}, {"algorithm", a.name}});
  json scenes = json::array();
  for (const PlannedScene& s : plan.scenes)
    scenes.push_back({{"label", s.spec->label}, {"path", s.spec->path.string()}, {"frames", s.frames},
                      {"triangles", s.triangles}, {"inputs_hash", hex64(s.inputsHash)}});
  return {{"study", spec.name},
          {"description", spec.description},
          {"notes", spec.notes},
          {"penumbra_version", penumbraVersion()},
          {"git_revision", gitRevision()},
          {"program_hash", hex64(plan.programHash)},
          {"truth", {{"algorithm", spec.truth.algorithm}, {"samples", spec.truth.samples}}},
          {"scale", spec.settings.scale},
          {"scenes", scenes},
          {"algorithms", algorithms},
          {"sweep", sweep},
          {"columns", table.columns},
          {"rows", rows},
          {"claims", claims},
          {"tables", tables},
          {"plots", plots}};
}

}  // namespace penumbra
