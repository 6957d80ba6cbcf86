#include "penumbra/study/runner.h"

#include <signal.h>
#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif
#include <fcntl.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>

#include <OpenImageIO/hash.h>

#include "penumbra/core/error.h"
#include "penumbra/core/files.h"
#include "penumbra/core/hash.h"
#include "penumbra/core/parallel.h"
#include "penumbra/core/timer.h"
#include "penumbra/core/version.h"
#include "penumbra/study/columns.h"
#include "penumbra/study/outputs.h"
#include "penumbra/study/report.h"
#include "penumbra/study/results.h"

namespace penumbra {

namespace {

using nlohmann::json;
using ojson = nlohmann::ordered_json;

std::string paramString(const ParamSet& p) {
  std::string s;
  for (const auto& [k, v] : p.values()) s += (s.empty() ? "" : ";") + k + "=" + v;
  return s;
}

json timing(const TimingStats& t) { return {{"median", t.median}, {"min", t.min}}; }

json sizeJson(const std::optional<glm::ivec2>& s) { return s ? json::array({s->x, s->y}) : json(nullptr); }

std::string formatSeconds(double s) {
  char buf[64];
  if (s < 60) std::snprintf(buf, sizeof buf, "%.0f s", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(s / 60), static_cast<int>(s) % 60);
  else std::snprintf(buf, sizeof buf, "%dh%02dm", static_cast<int>(s / 3600), static_cast<int>(s / 60) % 60);
  return buf;
}

std::string describeCell(const StudyPlan& plan, const PlannedCell& c) {
  std::string s = plan.scenes[c.scene].spec->label + " frame " + std::to_string(c.frame) + " " +
                  plan.spec->algorithms[c.algorithm].label;
  std::string sw;
  for (const auto& [k, v] : c.sweep) sw += (sw.empty() ? "" : ", ") + k + "=" + v;
  if (!sw.empty()) s += " (" + sw + ")";
  return s;
}

/// Keeps a few renderers alive, keyed by their options, so that consecutive cells
/// with the same settings reuse buffers (no first-touch page faults) and pools.
class RendererCache {
 public:
  FrameRenderer& get(const RenderOptions& o) {
    std::ostringstream k;
    k << o.tileSize << 'x' << o.tileHeight << '/' << o.lightTileSize << 'x' << o.lightTileHeight << '/' << o.threads << '/' << static_cast<int>(o.cull) << '/' << o.seed << '/'
      << (o.resolution ? o.resolution->x : 0) << 'x' << (o.resolution ? o.resolution->y : 0) << '/'
      << (o.mapSize ? o.mapSize->x : 0) << 'x' << (o.mapSize ? o.mapSize->y : 0) << '/' << o.sizeScale << '/'
      << o.aovs << '/' << o.texelFootprint;
    const std::string key = k.str();
    for (auto it = entries_.begin(); it != entries_.end(); ++it)
      if (it->first == key) {
        std::rotate(entries_.begin(), it, it + 1);  // most recent first
        return *entries_.front().second;
      }
    if (entries_.size() >= kKeep) entries_.pop_back();
    entries_.insert(entries_.begin(), {key, std::make_unique<FrameRenderer>(o)});
    return *entries_.front().second;
  }

 private:
  static constexpr std::size_t kKeep = 3;
  std::vector<std::pair<std::string, std::unique_ptr<FrameRenderer>>> entries_;
};

json renderMeta(const RunResult& run, const ConfiguredAlgorithm& a, const RenderOptions& o) {
  json lights = json::array();
  for (std::size_t l = 0; l < run.lights.size(); ++l) {
    const LightRun& L = run.lights[l];
    json counters = json::object();
    for (const auto& [k, v] : L.counters) counters[k] = v;
    json passes = json::array();
    for (const LightPassOutput& p : L.passes)
      passes.push_back({{"label", p.label}, {"tile_size", p.raster.tileSize},
                        {"tile", {p.raster.tileWidth(), p.raster.tileRows()}}, {"ms", p.ms},
                        {"raster", rasterStatsJson(p.stats)}});
    // Texel footprints depend on the render alone, so they travel with it (a stored
    // render measured against another truth keeps them).
    json footprint = nullptr;
    if (!L.texelFootprint.empty()) {
      const AliasingMetrics fm =
          computeAliasing(L.visibility, L.visibility, run.covered, L.texelFootprint, run.width, run.height);
      if (fm.footprintPixels > 0)
        footprint = {{"pixels", fm.footprintPixels}, {"median", fm.footprintMedian}, {"p90", fm.footprintP90},
                     {"undersampled", fm.undersampled}, {"histogram", fm.histogram.counts}};
    }
    json aovs = json::array();
    for (const Aov& av : L.aovs) aovs.push_back({{"name", av.name}, {"unit", av.unit}, {"description", av.description}});
    lights.push_back({{"light", l},
                      {"light_name", L.name},
                      // This light's visibility buffer, bit for bit: what "identical results"
                      // means across thread counts, tile sizes and machines. XXH64 (xxHash's
                      // fixed specification, through OpenImageIO), not the FNV-1a of `render`'s
                      // stats.json: byte-serial FNV took 1.5 ms a 640 x 480 light, XXH64 0.07 ms.
                      {"visibility_hash",
                       "xxh64:" + hex64(OIIO::xxhash::XXH64(L.visibility.data(), L.visibility.size() * sizeof(float), 0))},
                      {"shadow_ms", timing(L.shadowMs)},
                      {"map_build_ms", timing(L.mapBuildMs)},
                      {"light_plan_ms", timing(L.lightPlanMs)},
                      {"light_raster_ms", timing(L.lightRasterMs)},
                      {"texel_footprint", footprint},
                      {"counters", counters},
                      {"passes", passes},
                      {"aovs", aovs}});
  }
  return {{"algorithm", a.info->name},
          {"params", a.params.values()},
          {"width", run.width},
          {"height", run.height},
          {"triangles", run.triangles},
          {"threads", run.threads},
          {"repeat", run.repeat},
          {"cpu_use", run.cpuUse},
          {"tile_size", o.tileSize},
          {"light_tile", {o.lightRaster().tileWidth(), o.lightRaster().tileRows()}},
          {"resolution_override", sizeJson(o.resolution)},
          {"map_size_override", sizeJson(o.mapSize)},
          {"scale", o.sizeScale},
          {"world_build_ms", timing(run.worldBuildMs)},
          {"view_raster_ms", timing(run.viewRasterMs)},
          {"shade_ms", timing(run.shadeMs)},
          {"total_ms", timing(run.totalMs)},
          {"shadow_stages_ms", timing(run.shadowStagesMs)},
          {"view_raster", rasterStatsJson(run.viewStats)},
          {"lights", lights},
          {"penumbra_version", penumbraVersion()},
          {"git_revision", gitRevision()}};
}

json cellJson(const StudyPlan& plan, const PlannedCell& c, const CellMetrics& m, const json& render) {
  const StudySpec& spec = *plan.spec;
  const PlannedScene& ps = plan.scenes[c.scene];
  json sweep = json::object();
  for (const auto& [k, v] : c.sweep) sweep[k] = v;
  json lights = json::array();
  for (std::size_t l = 0; l < m.lights.size(); ++l) {
    const LightMetrics& lm = m.lights[l];
    json metrics = json::object();
    for (const auto& [k, v] : metricColumns(lm.m)) metrics[k] = v;
    metrics["artifacts"] = lm.artifacts.regions;
    metrics["artifact_pixels"] = lm.artifacts.pixels;
    if (lm.overlap) {
      metrics["overlap_rmse"] = lm.overlap->rmse;
      metrics["overlap_mae"] = lm.overlap->mae;
      metrics["overlap_pixels"] = lm.overlap->pixels;
    }
    metrics["combined_rmse"] = m.combined.rmse;
    metrics["combined_mae"] = m.combined.mae;
    if (lm.sampleAgreement) metrics["sample_agreement"] = *lm.sampleAgreement;
    if (lm.receiver)
      for (const auto& [k, v] : metricColumns(*lm.receiver, "receiver_")) metrics[k] = v;
    metrics["mismatch"] = lm.aliasing.mismatch;
    metrics["mismatch_over_dark"] = lm.aliasing.overDarkening;
    metrics["mismatch_leak"] = lm.aliasing.leak;
    json L = render.at("lights").at(l);
    if (const json& fp = L.value("texel_footprint", json()); fp.is_object()) {
      metrics["texel_px_median"] = fp.at("median");
      metrics["texel_px_p90"] = fp.at("p90");
      metrics["texel_undersampled"] = fp.at("undersampled");
    }
    L["metrics"] = metrics;
    lights.push_back(L);
  }
  return {{"key", c.cellKey},
          {"render_key", c.renderKey},
          {"truth_key", plan.truths[c.truth].key},
          {"scene", ps.spec->label},
          {"scene_hash", hex64(ps.inputsHash)},
          {"frame", c.frame},
          {"algorithm", spec.algorithms[c.algorithm].label},
          {"algo", spec.algorithms[c.algorithm].name},
          {"params", render.at("params")},
          {"sweep", sweep},
          {"render", render},
          {"lights", lights}};
}

}  // namespace

namespace {

/// Forwards to another store and adds the time spent in it to `seconds` (the
/// summary's storeSeconds: how much of the runner's overhead is the cache).
class TimedStore final : public StudyStore {
 private:
  template <class Fn>
  auto timed(Fn&& fn) {
    struct Add {  // adds on every exit, exceptions included
      double& to;
      Stopwatch w{};
      ~Add() { to += w.seconds(); }
    } add{seconds_};
    return fn();
  }

 public:
  TimedStore(StudyStore& inner, double& seconds) : inner_(inner), seconds_(seconds) {}
  bool hasTruth(const std::string& key) override { return timed([&] { return inner_.hasTruth(key); }); }
  bool hasTruthMasks(const std::string& key) override { return timed([&] { return inner_.hasTruthMasks(key); }); }
  TruthData loadTruth(const std::string& key, bool withMasks) override {
    return timed([&] { return inner_.loadTruth(key, withMasks); });
  }
  TruthData loadTruthVisibility(const std::string& key) override {
    return timed([&] { return inner_.loadTruthVisibility(key); });
  }
  void saveTruth(const std::string& key, const TruthData& truth, const json& meta, bool withMasks) override {
    timed([&] { inner_.saveTruth(key, truth, meta, withMasks); });
  }
  bool hasRender(const std::string& key) override { return timed([&] { return inner_.hasRender(key); }); }
  bool hasRenderImages(const std::string& key) override {
    return timed([&] { return inner_.hasRenderImages(key); });
  }
  StoredRender loadRender(const std::string& key) override { return timed([&] { return inner_.loadRender(key); }); }
  void saveRender(const std::string& key, const RunResult& run, const FrameOutput& frame, const json& meta,
                  bool withImages) override {
    timed([&] { inner_.saveRender(key, run, frame, meta, withImages); });
  }
  std::optional<json> loadCell(const std::string& key) override { return timed([&] { return inner_.loadCell(key); }); }
  void saveCell(const std::string& key, const json& cell) override { timed([&] { inner_.saveCell(key, cell); }); }
  [[nodiscard]] std::filesystem::path directory() const override { return inner_.directory(); }

 private:
  StudyStore& inner_;
  double& seconds_;
};

/// A cell whose masks are compared with the truth's (sample agreement): renders do
/// not store masks, so such a cell is rendered again rather than read back.
bool comparesSamples(const PlannedCell& c) {
  return std::any_of(c.params.begin(), c.params.end(),
                     [](const auto& kv) { return kv.first == "dump_masks" && kv.second == "true"; });
}

}  // namespace

ResultsTable runPlan(const StudyPlan& plan, StudyStore& untimedStore, const StudyRunOptions& opt, StudySummary& summary,
                     const RenderSink& sink) {
  const StudySpec& spec = *plan.spec;
  TimedStore store(untimedStore, summary.storeSeconds);
  const MetricSettings ms{spec.settings.artifactThreshold, spec.settings.artifactMinPixels};
  int killAfter = opt.killAfterCells;
  if (const char* env = std::getenv("PENUMBRA_TEST_KILL_AFTER_CELLS"); env && *env) killAfter = std::atoi(env);
  summary.cells = plan.cells.size();
  summary.truths = plan.truths.size();

  // Estimates for the ETA: remaining estimate x (measured / estimated so far).
  double estimatedTotal = 0.0;
  std::vector<double> estimate(plan.cells.size());
  for (std::size_t i = 0; i < plan.cells.size(); ++i) estimatedTotal += estimate[i] = estimateCellSeconds(plan, plan.cells[i]);
  std::vector<double> truthEstimate(plan.truths.size());
  for (std::size_t i = 0; i < plan.truths.size(); ++i) estimatedTotal += truthEstimate[i] = estimateTruthSeconds(plan, plan.truths[i]);
  double estimatedRemaining = estimatedTotal, measured = 0.0, estimatedMeasured = 0.0;
  auto eta = [&] {
    const double k = estimatedMeasured > 0.0 ? measured / estimatedMeasured : 1.0;
    return formatSeconds(std::max(0.0, estimatedRemaining * k));
  };

  // This run's part of the work.
  std::vector<char> cellMine(plan.cells.size(), 1), truthMine(plan.truths.size(), 1);
  if (opt.stage == StudyStage::Truths) std::fill(cellMine.begin(), cellMine.end(), 0);
  if (opt.stage == StudyStage::Cells) std::fill(truthMine.begin(), truthMine.end(), 0);
  if (opt.shard.sharded()) {
    const int me = opt.shard.index;
    if (opt.stage == StudyStage::Truths) {
      const std::vector<int> a = shardAssignment(truthEstimate, opt.shard.count);
      for (std::size_t t = 0; t < a.size(); ++t) truthMine[t] = a[t] == me;
    } else if (opt.stage == StudyStage::Cells) {
      const std::vector<int> a = shardAssignment(estimate, opt.shard.count);
      for (std::size_t k = 0; k < a.size(); ++k) cellMine[k] = a[k] == me;
    } else {
      // Whole truth groups (a truth and its cells), so that no truth is computed twice.
      std::vector<double> groupCost(plan.truths.size(), 0.0);
      for (std::size_t t = 0; t < plan.truths.size(); ++t) groupCost[t] = truthEstimate[t];
      for (std::size_t k = 0; k < plan.cells.size(); ++k) groupCost[plan.cells[k].truth] += estimate[k];
      const std::vector<int> a = shardAssignment(groupCost, opt.shard.count);
      for (std::size_t t = 0; t < a.size(); ++t) truthMine[t] = a[t] == me;
      for (std::size_t k = 0; k < plan.cells.size(); ++k) cellMine[k] = truthMine[plan.cells[k].truth];
    }
  }
  // The report's rows: their renders keep images (image.png, aovs.exr); the other
  // cells' renders keep the visibility only.
  const std::vector<char> isRow = reportRows(plan);
  auto needsImages = [&](std::size_t k) { return isRow[k] && !store.hasRenderImages(plan.cells[k].renderKey); };
  if (opt.reuseOnly) {
    std::size_t missing = 0, noImages = 0;
    for (std::size_t k = 0; k < plan.cells.size(); ++k) {
      if (!store.loadCell(plan.cells[k].cellKey).has_value()) ++missing;
      else if (opt.report && needsImages(k)) ++noImages;
    }
    if (missing)
      inputError(missing, " of ", plan.cells.size(), " cells of study '", spec.name, "' are not in ",
                 store.directory().string(), ": run (or rerun) the shards that did not finish");
    if (noImages)
      inputError(noImages, " of the report's rows of study '", spec.name, "' have no stored images in ",
                 store.directory().string(), " (their renders were stored by another study): a normal run of the "
                 "study renders them again");
    const Stopwatch aw;
    const double metricsBefore = summary.metricSeconds;
    ResultsTable t = aggregateResults(plan, untimedStore, &summary.metricSeconds);
    summary.resultsSeconds += aw.seconds() - (summary.metricSeconds - metricsBefore);
    return t;
  }
  std::size_t mineTotal = 0;
  for (char m : cellMine) mineTotal += m != 0;

  RendererCache renderers;
  // The buffers of the previous and the current truth group (cells' visibility,
  // truths' visibility and coverage), for temporal instability without reading back.
  const std::vector<std::ptrdiff_t> pred = seriesPredecessors(plan);
  std::map<std::size_t, std::vector<std::vector<float>>> keptVis;  // by cell index
  std::map<std::size_t, TruthData> keptTruths;                       // by truth index
  std::size_t done = 0, computed = 0;
  // The current group's truth. Filled in place (truthFrom into existing capacity), not
  // allocated per group: fresh 10 MB mask buffers cost a page fault per 4 KiB (about
  // 5% of the runner's overhead on a 70-cell part of s0, by perf).
  TruthData truthBuffers;
  std::size_t ci = 0, lastTi = plan.truths.size();
  while (ci < plan.cells.size()) {
    const std::size_t ti = plan.cells[ci].truth;
    std::size_t cj = ci;
    while (cj < plan.cells.size() && plan.cells[cj].truth == ti) ++cj;
    const PlannedTruth& T = plan.truths[ti];
    const PlannedScene& ps = plan.scenes[T.scene];

    // Cells of this truth already stored (cells of other shards count as stored).
    std::vector<std::optional<json>> cached(cj - ci);
    bool allCached = true;
    for (std::size_t k = ci; k < cj; ++k) {
      if (!cellMine[k]) {
        cached[k - ci] = json::object();
        continue;
      }
      cached[k - ci] = store.loadCell(plan.cells[k].cellKey);
      if (cached[k - ci] && opt.report && needsImages(k)) cached[k - ci].reset();  // render again for the images
      allCached = allCached && cached[k - ci].has_value();
    }
    if (truthMine[ti]) allCached = false;  // this run owns the truth: make sure it exists
    // Renders produced by the truth's own run (sameRender), kept for evaluation.
    // (Indices into the truth's run, not copies: a copy of a 256-sample run's masks
    // per cell was a tenth of the runner's overhead.)
    std::optional<RunResult> truthRun;
    std::map<std::size_t, json> fromTruth;  // cell index -> its render's metadata
    TruthData& truth = truthBuffers;  // reused across groups: its buffers keep their capacity
    bool haveTruth = false;
    // The truth's per-sample masks: needed in memory by this group's pending cells that
    // compare samples, and on disk only by such cells that another run evaluates
    // (another shard or the cells stage).
    bool masksNow = false, masksLater = false;
    for (std::size_t k = ci; k < cj && T.masks; ++k)
      if (comparesSamples(plan.cells[k])) {
        if (!cellMine[k]) masksLater = true;
        else if (!cached[k - ci]) masksNow = true;
      }
    if (!allCached) {
      if (store.hasTruth(T.key) && (!(masksNow || masksLater) || store.hasTruthMasks(T.key))) {
        truth = store.loadTruth(T.key, T.masks);
        ++summary.truthsReused;
      } else {
        ConfiguredAlgorithm a = makeAlgorithm(T.algorithm, T.params);
        FrameRenderer& r = renderers.get(T.options);
        if (!opt.quiet)
          std::fprintf(stderr, "study %s: truth %s frame %d (%s)  ETA %s\n", spec.name.c_str(), ps.spec->label.c_str(),
                       T.frame, paramString(a.params).c_str(), eta().c_str());
        const Stopwatch w;
        const RunResult& run = truthRun.emplace(runRender(r, ps.scene, T.frame, *a.algorithm, 1, opt.quiet ? "" : "truth"));
        summary.renderSeconds += w.seconds();
        truthFrom(run, truth);
        if (T.overlap) {
          const Stopwatch ow;
          truth.overlap = overlapRegions(r.last(), spec.settings.overlapSamples, spec.settings.seed);
          summary.metricSeconds += ow.seconds();
        }
        const json meta = {{"scene", ps.spec->label}, {"frame", T.frame}, {"algorithm", T.algorithm},
                           {"params", a.params.values()}, {"render", renderMeta(run, a, T.options)}};
        store.saveTruth(T.key, truth, meta, masksLater);
        if (sink) sink(RenderEvent{nullptr, &T, nullptr, &run, &r.last(), nullptr});
        for (std::size_t k : T.sameRender) {
          if (store.loadCell(plan.cells[k].cellKey) && !needsImages(k)) continue;
          const json& cellMeta = fromTruth[k] = renderMeta(run, a, plan.cells[k].options);
          json stored = cellMeta;
          stored["visibility_in_truth"] = T.key;  // not written twice (store.h)
          store.saveRender(plan.cells[k].renderKey, run, r.last(), stored, isRow[k] != 0);
          if (sink) {
            const CellMetrics m = evaluate(run, truth, ms);
            sink(RenderEvent{&plan.cells[k], &T, &truth, &run, &r.last(), &m});
          }
        }
        const double s = w.seconds();
        measured += s;
        estimatedMeasured += truthEstimate[ti];
        ++summary.truthsComputed;
      }
      haveTruth = true;
    }
    estimatedRemaining -= truthEstimate[ti];
    if (!truthMine[ti] && std::none_of(cellMine.begin() + static_cast<std::ptrdiff_t>(ci),
                                       cellMine.begin() + static_cast<std::ptrdiff_t>(cj), [](char m) { return m; })) {
      ci = cj;
      continue;
    }

    // Keep only the previous group's buffers (ti is the new current group).
    std::erase_if(keptVis, [&](const auto& e) { return plan.cells[e.first].truth != ti && plan.cells[e.first].truth != lastTi; });
    std::erase_if(keptTruths, [&](const auto& e) { return e.first != ti && e.first != lastTi; });
    if (haveTruth) {
      TruthData& kt = keptTruths[ti];
      kt.width = truth.width;
      kt.height = truth.height;
      kt.covered = truth.covered;
      kt.visibility = truth.visibility;
    }
    lastTi = ti;
    for (std::size_t k = ci; k < cj; ++k) {
      const PlannedCell& c = plan.cells[k];
      if (!cellMine[k]) continue;
      ++done;
      estimatedRemaining -= estimate[k];
      if (cached[k - ci]) {
        ++summary.cellsReused;
        continue;
      }
      PENUMBRA_CHECK(haveTruth, "cell without truth");
      const StudyAlgorithm& alg = spec.algorithms[c.algorithm];
      ConfiguredAlgorithm a = makeAlgorithm(alg.name, c.params);
      const Stopwatch w;
      json meta;
      CellMetrics metrics;
      const bool isTruth = std::find(T.sameRender.begin(), T.sameRender.end(), k) != T.sameRender.end();
      std::vector<std::vector<float>> vis;  // this cell's visibility per light, kept for the next frame
      if (const auto ft = fromTruth.find(k); ft != fromTruth.end()) {
        meta = ft->second;
        for (const LightRun& L : truthRun->lights) vis.push_back(L.visibility);
        const Stopwatch mw;
        metrics = evaluate(*truthRun, truth, ms);
        summary.metricSeconds += mw.seconds();
      } else if (isTruth && store.hasRender(c.renderKey) && !needsImages(k)) {
        // The truth's own configuration, run by an earlier stage: the truth is its
        // render (masks included).
        meta = store.loadRender(c.renderKey).meta;
        RunResult asRun;
        asRun.width = truth.width;
        asRun.height = truth.height;
        asRun.covered = truth.covered;
        for (std::size_t l = 0; l < truth.visibility.size(); ++l) {
          LightRun L;
          L.visibility = truth.visibility[l];
          if (l < truth.masks.size()) L.masks = truth.masks[l];
          asRun.lights.push_back(std::move(L));
        }
        const Stopwatch mw;
        metrics = evaluate(asRun, truth, ms);
        summary.metricSeconds += mw.seconds();
        vis = truth.visibility;
      } else if (store.hasRender(c.renderKey) && !needsImages(k) && !comparesSamples(c)) {
        // Rendered before (another truth's cell): measure the stored buffers.
        StoredRender sr = store.loadRender(c.renderKey);
        meta = sr.meta;
        const Stopwatch mw;
        metrics = evaluate(sr.visibility, truth, ms);
        summary.metricSeconds += mw.seconds();
        vis = std::move(sr.visibility);
      } else {
        FrameRenderer& r = renderers.get(c.options);
        const Stopwatch rw;
        RunResult run =
            runRender(r, ps.scene, c.frame, *a.algorithm, c.repeat, opt.quiet ? "" : alg.label);
        summary.renderSeconds += rw.seconds();
        meta = renderMeta(run, a, c.options);
        store.saveRender(c.renderKey, run, r.last(), meta, isRow[k] != 0);
        const Stopwatch mw;
        metrics = evaluate(run, truth, ms);
        summary.metricSeconds += mw.seconds();
        if (sink) sink(RenderEvent{&c, &T, &truth, &run, &r.last(), &metrics});
        for (LightRun& L : run.lights) vis.push_back(std::move(L.visibility));  // run is done with
      }
      json cell = cellJson(plan, c, metrics, meta);
      // Temporal instability against the series' previous cell, when this run has its
      // buffers (computed in the previous truth group); aggregateResults computes the
      // others from the stored buffers, with the same function.
      if (const std::ptrdiff_t p = pred[k]; p >= 0) {
        const auto pv = keptVis.find(static_cast<std::size_t>(p));
        const auto pt = keptTruths.find(plan.cells[static_cast<std::size_t>(p)].truth);
        if (pv != keptVis.end() && pt != keptTruths.end()) {
          const Stopwatch mw;
          cell["temporal"] = {{"previous", plan.cells[static_cast<std::size_t>(p)].cellKey},
                              {"lights", temporalPerLight(vis, pv->second, truth, pt->second)}};
          summary.metricSeconds += mw.seconds();
        }
      }
      keptVis[k] = std::move(vis);
      store.saveCell(c.cellKey, cell);
      const double s = w.seconds();
      measured += s;
      estimatedMeasured += estimate[k];
      ++summary.cellsComputed;
      ++computed;
      if (!opt.quiet)
        std::fprintf(stderr, "study %s: [%zu/%zu] %s  %.2f s  ETA %s\n", spec.name.c_str(), done, mineTotal,
                     describeCell(plan, c).c_str(), s, eta().c_str());
      if (killAfter >= 0 && static_cast<int>(computed) >= killAfter) {
        std::fflush(stderr);
        ::kill(::getpid(), SIGKILL);  // test hook: simulate a crash between cells
      }
    }
    ci = cj;
  }
  if (opt.shard.sharded() || opt.stage != StudyStage::All) return {};  // the whole run aggregates
  const Stopwatch aw;
  const double metricsBefore = summary.metricSeconds;
  ResultsTable table = aggregateResults(plan, untimedStore, &summary.metricSeconds);
  summary.resultsSeconds += aw.seconds() - (summary.metricSeconds - metricsBefore);
  return table;
}

std::vector<int> shardAssignment(const std::vector<double>& costs, int count) {
  PENUMBRA_CHECK(count >= 1, "shard count ", count);
  std::vector<std::size_t> order(costs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return costs[a] > costs[b]; });
  std::vector<double> load(static_cast<std::size_t>(count), 0.0);
  std::vector<int> out(costs.size(), 0);
  for (std::size_t i : order) {
    const auto s = static_cast<std::size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    out[i] = static_cast<int>(s);
    load[s] += costs[i];
  }
  return out;
}

std::string resultsCsv(const ResultsTable& t) {
  std::ostringstream csv;
  for (std::size_t i = 0; i < t.columns.size(); ++i) csv << (i ? "," : "") << t.columns[i];
  csv << "\n";
  for (const auto& r : t.rows) {
    for (std::size_t i = 0; i < t.columns.size(); ++i) {
      csv << (i ? "," : "");
      if (!r.contains(t.columns[i])) continue;
      const auto& v = r.at(t.columns[i]);
      if (v.is_null()) continue;
      if (v.is_string()) {
        std::string s = v.get<std::string>();
        std::string q;
        for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
        csv << '"' << q << '"';
      } else if (v.is_number_float()) {
        csv << std::setprecision(9) << v.get<double>();
      } else {
        csv << v.dump();
      }
    }
    csv << "\n";
  }
  return csv.str();
}

/// Caches from CPUID when sysfs has none (some VMs expose no
/// /sys/devices/system/cpu/cpu0/cache): the deterministic cache parameters (leaf 4
/// on Intel, 0x8000001D on AMD), else AMD's legacy leaves 0x80000005/6.
json cpuidCaches() {
  json caches = json::array();
#if defined(__x86_64__) || defined(__i386__)
  unsigned a = 0, b = 0, c = 0, d = 0;
  auto sizeText = [](unsigned long long bytes) { return std::to_string(bytes >> 10) + "K"; };
  const unsigned maxExt = __get_cpuid_max(0x80000000u, nullptr);
  for (unsigned leaf : {4u, 0x8000001Du}) {
    const unsigned maxLeaf = leaf > 0x80000000u ? maxExt : static_cast<unsigned>(__get_cpuid_max(0, nullptr));
    if (leaf > maxLeaf) continue;
    for (unsigned i = 0; i < 16; ++i) {
      __cpuid_count(leaf, i, a, b, c, d);
      const unsigned type = a & 31u;
      if (type == 0) break;
      const unsigned long long bytes = (static_cast<unsigned long long>(b >> 22) + 1) * (((b >> 12) & 1023u) + 1) *
                                       ((b & 4095u) + 1) * (static_cast<unsigned long long>(c) + 1);
      caches.push_back({{"level", std::to_string((a >> 5) & 7u)},
                        {"type", type == 1 ? "Data" : type == 2 ? "Instruction" : "Unified"},
                        {"size", sizeText(bytes)}});
    }
    if (!caches.empty()) return caches;
  }
  if (maxExt >= 0x80000006u) {
    __cpuid(0x80000005u, a, b, c, d);
    if (c >> 24) caches.push_back({{"level", "1"}, {"type", "Data"}, {"size", std::to_string(c >> 24) + "K"}});
    __cpuid(0x80000006u, a, b, c, d);
    if (c >> 16) caches.push_back({{"level", "2"}, {"type", "Unified"}, {"size", std::to_string(c >> 16) + "K"}});
    if (d >> 18) caches.push_back({{"level", "3"}, {"type", "Unified"}, {"size", std::to_string((d >> 18) * 512) + "K"}});
  }
#endif
  return caches;
}

json machineDescription() {
  json m;
  std::ifstream cpu("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpu, line))
    if (line.rfind("model name", 0) == 0) {
      m["cpu"] = line.substr(line.find(':') + 2);
      break;
    }
  m["hardware_threads"] = ThreadPool::hardwareThreads();
  json caches = json::array();
  for (int i = 0; i < 8; ++i) {
    const std::string base = "/sys/devices/system/cpu/cpu0/cache/index" + std::to_string(i) + "/";
    std::ifstream level(base + "level"), type(base + "type"), size(base + "size");
    if (!level) break;
    std::string lv, ty, sz;
    level >> lv;
    type >> ty;
    size >> sz;
    caches.push_back({{"level", lv}, {"type", ty}, {"size", sz}});
  }
  m["caches_source"] = "sysfs";
  if (caches.empty()) {
    caches = cpuidCaches();
    m["caches_source"] = caches.empty() ? "none" : "cpuid";
  }
  m["caches"] = caches;
  std::ifstream mem("/proc/meminfo");
  while (std::getline(mem, line))
    if (line.rfind("MemTotal", 0) == 0) {
      m["memory"] = line.substr(line.find(':') + 1);
      break;
    }
  utsname u{};
  if (uname(&u) == 0) m["os"] = std::string(u.sysname) + " " + u.release + " " + u.machine;
  m["penumbra_version"] = penumbraVersion();
  m["git_revision"] = gitRevision();
  return m;
}

void claimStudyDirectory(const std::filesystem::path& dir, bool create) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const std::string shown = dir.string();
  const auto status = fs::symlink_status(dir, ec);
  if (fs::is_symlink(status) && !fs::exists(dir, ec)) inputError(shown, ": is a broken symbolic link");
  if (fs::exists(status)) {
    if (!fs::is_directory(dir, ec)) inputError(shown, ": exists and is not a directory");
    // Empty but for temporaries (".tmp-*": another shard's marker being written, or
    // what a killed run left).
    bool empty = true;
    std::error_code listing;
    for (fs::directory_iterator it(dir, listing), end; !listing && it != end && empty; it.increment(listing))
      empty = it->path().filename().string().rfind(".tmp-", 0) == 0;
    // (Not-found answers set ec too: these are read as plain false.)
    const bool marked = fs::exists(dir / kStudyMarker, ec);
    const bool older = fs::is_regular_file(dir / "study.json", ec) && fs::is_directory(dir / "cells", ec);
    if (listing || (!empty && !marked && !older))
      inputError(shown, ": exists and is not a Penumbra study directory (it holds other files); "
                 "choose a new or empty directory");
    if (!create || marked) return;
  } else if (!create) {
    return;
  }
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir, ec))
    inputError(shown, ": cannot create the study's output directory", ec ? ": " + ec.message() : std::string());
  // Created in place, not renamed into it: shards claiming one new directory at once
  // must each see the marker or an empty directory (its content does not matter).
  const fs::path marker = dir / kStudyMarker;
  const int fd = ::open(marker.c_str(), O_WRONLY | O_CREAT, 0666);
  if (fd < 0) inputError(marker.string(), ": cannot create the study directory's marker: ", std::strerror(errno));
  ::close(fd);
}

StudySummary runStudy(const StudySpec& spec, const std::filesystem::path& outDir, const StudyRunOptions& opt) {
  const Stopwatch total;
  StudySummary summary;
  const StudyPlan plan = planStudy(spec);  // every input problem before anything is written
  claimStudyDirectory(outDir, !opt.dryRun);
  if (opt.dryRun) {
    std::unique_ptr<StudyStore> store;
    std::error_code ec;
    const bool existing = std::filesystem::is_directory(outDir / "cells", ec);
    if (existing) store = openDiskStore(outDir);
    double seconds = 0.0, cachedSeconds = 0.0;
    std::size_t cached = 0;
    std::set<std::size_t> truthsNeeded;
    for (const PlannedCell& c : plan.cells) {
      const bool hit = existing && store->loadCell(c.cellKey).has_value();
      const double e = estimateCellSeconds(plan, c);
      std::printf("%s %-60s %s  ~%s\n", hit ? "cached " : "pending", describeCell(plan, c).c_str(), c.cellKey.c_str(),
                  formatSeconds(e).c_str());
      (hit ? cachedSeconds : seconds) += e;
      cached += hit;
      if (!hit) truthsNeeded.insert(c.truth);
    }
    for (std::size_t t : truthsNeeded)
      if (!(existing && store->hasTruth(plan.truths[t].key))) seconds += estimateTruthSeconds(plan, plan.truths[t]);
    std::printf("%zu cells (%zu cached, %zu to run), %zu truths; estimated %s to run (a rough model, "
                "study/plan.h)\n",
                plan.cells.size(), cached, plan.cells.size() - cached, plan.truths.size(), formatSeconds(seconds).c_str());
    summary.cells = plan.cells.size();
    summary.cellsReused = cached;
    return summary;
  }

  std::unique_ptr<StudyStore> store = openDiskStore(outDir);
  const ResultsTable table = runPlan(plan, *store, opt, summary);
  summary.runSeconds = total.seconds();
  if (opt.shard.sharded() || opt.stage != StudyStage::All) {
    summary.totalSeconds = total.seconds();
    return summary;  // a part of the study: the whole run (or --reuse-only) writes results, record and report
  }
  // The record of what ran, with its results (an interrupted run throws above).
  writeTextFile(outDir / "study.json", spec.source.dump(2) + "\n");
  writeTextFile(outDir / "machine.json", machineDescription().dump(2) + "\n");
  const Stopwatch resultsWatch;
  const json doc = resultsJson(plan, table);
  writeTextFile(outDir / "results.csv", resultsCsv(table));
  writeTextFile(outDir / "results.json", doc.dump(1) + "\n");
  summary.results = outDir / "results.csv";
  summary.resultsSeconds += resultsWatch.seconds();
  const Stopwatch reportWatch;
  if (opt.report) {
    const ReportTimes t = buildReport(plan, *store, doc, outDir / "report", opt.quiet);
    summary.plotSeconds = t.plotSeconds;
    summary.reportImageSeconds = t.imageSeconds;
    summary.report = outDir / "report" / "index.html";
  }
  summary.reportSeconds = reportWatch.seconds();
  summary.totalSeconds = total.seconds();
  return summary;
}

}  // namespace penumbra
