#include "penumbra/study/compare.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "penumbra/study/columns.h"
#include "penumbra/study/figures.h"
#include "penumbra/study/outputs.h"
#include "penumbra/study/runner.h"
#include "penumbra/study/store.h"
#include "penumbra/eval/aliasing.h"
#include "penumbra/eval/metrics.h"
#include "penumbra/core/error.h"

namespace penumbra {

namespace {

std::vector<std::string> splitList(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep))
    if (!cur.empty()) out.push_back(cur);
  return out;
}

std::string paramString(const ParamSet& p) {
  std::string s;
  for (const auto& [k, v] : p.values()) s += (s.empty() ? "" : ";") + k + "=" + v;
  return s;
}

std::pair<int, int> parseFrames(const std::string& spec, int frameCount, const std::string& scene) {
  if (spec.empty()) return {0, 0};
  auto toInt = [&](const std::string& t) {
    try {
      std::size_t used = 0;
      const int v = std::stoi(t, &used);
      if (used != t.size()) throw std::invalid_argument(t);
      return v;
    } catch (const std::exception&) {
      optionError("frames", spec, "expected A:B or F with integer frames");
    }
  };
  const auto colon = spec.find(':');
  const int a = toInt(spec.substr(0, colon));
  const int b = colon == std::string::npos ? a : toInt(spec.substr(colon + 1));
  if (a < 0 || b < a || b >= frameCount)
    optionError("frames", spec, "out of range; ", scene, " has ", frameCount, " frame(s), 0..", frameCount - 1,
                ", and A <= B");
  return {a, b};
}

std::string fmt(double v, int precision = 4) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(precision) << v;
  return os.str();
}

}  // namespace

std::vector<std::pair<std::string, std::string>> splitParams(const std::string& id, const std::vector<std::string>& raw,
                                                             bool allowBare) {
  std::vector<std::pair<std::string, std::string>> out;
  // A parameter given twice is refused rather than the last one silently winning:
  // the run's record would otherwise not show that the first was ignored.
  auto add = [&](const std::string& p, std::string key, const std::string& value) {
    for (const auto& [k, v] : out)
      if (k == key) optionError("param", p, "sets '", key, "' of '", id, "' again (already ", v, "): give each parameter once");
    out.emplace_back(std::move(key), value);
  };
  for (const auto& p : raw) {
    const auto eq = p.find('=');
    if (eq == std::string::npos || eq == 0) optionError("param", p, "expected key=value");
    std::string key = p.substr(0, eq);
    const std::string value = p.substr(eq + 1);
    const auto dot = key.find('.');
    if (dot == std::string::npos) {
      if (!allowBare) optionError("param", p, "expected algo.key=value (which algorithm does it belong to?)");
      add(p, key, value);
      continue;
    }
    const std::string target = key.substr(0, dot);
    if (allowBare && target != id)
      optionError("param", p, "names algorithm '", target, "' but the algorithm run is '", id, "'");
    if (target == id) add(p, key.substr(dot + 1), value);
  }
  return out;
}

CompareSetup prepareCompare(const CompareRequest& req) {
  CompareSetup s;
  s.request = req;
  // Algorithms and their parameters.
  const std::vector<std::string> ids = splitList(req.algos, ',');
  if (ids.empty()) optionError("algorithm", req.algos, "give at least one algorithm, e.g. hard,reference");
  std::set<std::string> seen;
  for (const std::string& id : ids) {
    // An id names an output folder: a name, optionally @tag, from a safe alphabet.
    const auto at = id.find('@');
    const bool safe = std::all_of(id.begin(), id.end(), [](char c) {
      return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
             c == '+' || c == '@';
    });
    if (!safe || at == 0 || (at != std::string::npos && (id.find('@', at + 1) != std::string::npos || at + 1 == id.size())))
      optionError("algorithm", id, "expected name or name@tag, with letters, digits, '_', '-' and '+' only");
    if (id == "truth") optionError("algorithm", id, "'truth' is reserved for the ground truth's output folder");
    if (!seen.insert(id).second) optionError("algorithm", id, "listed twice (use name@tag for variants)");
  }
  for (const std::string& p : req.params) {
    const auto dot = p.find('.');
    const auto eq = p.find('=');
    if (dot == std::string::npos || (eq != std::string::npos && dot > eq))
      optionError("param", p, "expected algo.key=value or truth.key=value");
    const std::string target = p.substr(0, dot);
    if (target != "truth" && !seen.count(target)) {
      std::string list;
      for (const auto& id : ids) list += (list.empty() ? "" : ", ") + id;
      optionError("param", p, "'", target, "' is not one of the compared algorithms (", list, ") nor 'truth'");
    }
  }
  if (req.reference != "reference" && req.reference != "analytic" && req.reference != "afsm")
    optionError("reference", req.reference, "expected reference, afsm or analytic");
  auto truthParams = splitParams("truth", req.params, false);
  // (The analytic truth is exact: a sample count given for it was silently ignored.)
  if (req.reference == "analytic" && req.referenceSamplesGiven)
    optionError("reference_samples", req.referenceSamples,
                "the analytic ground truth is exact visibility and takes no samples; give it only for the reference "
                "or afsm");
  if (req.reference != "analytic") {
    if (!isSupportedSampleCount(req.referenceSamples))
      optionError("reference_samples", req.referenceSamples, "must be 1, 16, 64, 128, 256, 1024 or 4096");
    bool has = false;
    for (const auto& kv : truthParams) {
      if (kv.first != "samples") continue;
      has = true;
      if (req.referenceSamplesGiven && kv.second != std::to_string(req.referenceSamples))
        optionError("reference_samples", req.referenceSamples, "conflicts with the truth's samples=", kv.second,
                    " given as a parameter; give one of them");
    }
    if (!has) truthParams.emplace_back("samples", std::to_string(req.referenceSamples));
  }
  // Every entry is validated by creating it; parameter errors name the entry as the
  // user wrote it (hard@b, truth).
  auto make = [](const std::string& name, const std::string& id, const std::vector<std::pair<std::string, std::string>>& p) {
    try {
      return makeAlgorithm(name, p);
    } catch (const InputError& e) {
      if (e.kind() != InputError::Kind::Parameter) throw;
      throw InputError::parameter(id, e.key(), e.value(), e.problem());
    }
  };
  validateRenderOptions(req.options);
  // The one-scene study.
  auto spec = std::make_unique<StudySpec>();
  spec->file = req.scenePath;
  spec->name = "compare";
  StudyScene scene;
  scene.ref = req.scenePath.string();
  scene.path = req.scenePath;
  scene.label = req.scenePath.stem().string();
  scene.where = "";
  spec->scenes.push_back(scene);
  for (const std::string& id : ids) {
    StudyAlgorithm a;
    a.label = id;
    a.name = findAlgorithm(id.substr(0, id.find('@'))).name;
    a.params = splitParams(id, req.params, false);
    (void)make(a.name, id, a.params);
    spec->algorithms.push_back(std::move(a));
  }
  spec->truth.algorithm = req.reference;
  spec->truth.samples = req.referenceSamples;
  for (const auto& [k, v] : truthParams)
    if (k == "samples") spec->truth.samples = std::stoi(v);
    else spec->truth.params.emplace_back(k, v);
  {
    auto tp = spec->truth.params;
    if (req.reference != "analytic") tp.emplace_back("samples", std::to_string(spec->truth.samples));
    (void)make(req.reference, "truth", tp);
  }
  StudySettings& set = spec->settings;
  set.tileSize = req.options.tileSize;
  set.tileHeight = req.options.tileHeight;
  set.lightTileSize = req.options.lightTileSize;
  set.lightTileHeight = req.options.lightTileHeight;
  set.threads = req.options.threads;
  set.cull = req.options.cull;
  set.seed = req.options.seed;
  set.resolution = req.options.resolution;
  set.mapSize = req.options.mapSize;
  set.aovs = req.options.aovs;
  set.texelFootprint = true;  // for the aliasing columns and footprint.png (cheap; none for mapless algorithms)
  set.scale = req.options.sizeScale;
  const Scene probe = loadScene(req.scenePath, SceneLoadOptions{memoryLimit(req.options), {}});
  std::tie(s.firstFrame, s.lastFrame) = parseFrames(req.frames, probe.frameCount(), req.scenePath.string());
  spec->frames.all = false;
  spec->frames.list.clear();
  for (int f = s.firstFrame; f <= s.lastFrame; ++f) spec->frames.list.push_back(f);
  s.spec = std::move(spec);
  s.plan = planStudy(*s.spec);
  // Let every algorithm look at the first frame now, so that an algorithm that
  // cannot handle the scene fails before anything is written.
  const Scene first = sceneForRun(s.scene(), s.firstFrame, req.options);
  WorldGeometry world;
  buildWorldGeometry(first, world);
  const FrameContext ctx{first, world, s.firstFrame};
  {
    auto tp = s.spec->truth.params;
    if (req.reference != "analytic") tp.emplace_back("samples", std::to_string(s.spec->truth.samples));
    make(req.reference, "truth", tp).algorithm->beginFrame(ctx);
  }
  for (const StudyAlgorithm& a : s.spec->algorithms) make(a.name, a.label, a.params).algorithm->beginFrame(ctx);
  return s;
}

namespace {

nlohmann::ordered_json metricsRows(const CellMetrics& m, const std::string& id, const ConfiguredAlgorithm& a,
                                   const Scene& scene, int frame) {
  nlohmann::ordered_json perLight = nlohmann::ordered_json::array();
  for (std::size_t l = 0; l < m.lights.size(); ++l) {
    nlohmann::ordered_json row = {{"algorithm", id}, {"algo", a.info->name}, {"params", paramString(a.params)},
                                  {"light", l},      {"light_name", scene.lights[l].name}, {"frame", frame}};
    for (const auto& [k, v] : metricColumns(m.lights[l].m)) row[k] = v;
    row["artifacts"] = m.lights[l].artifacts.regions;
    for (const auto& [k, v] : aliasingColumns(m.lights[l].aliasing))
      if (k.rfind("texel_", 0) != 0) row[k] = v;  // the footprint columns are in metrics.csv
    row["sample_agreement"] = m.lights[l].sampleAgreement ? nlohmann::ordered_json(*m.lights[l].sampleAgreement)
                                                          : nlohmann::ordered_json(nullptr);
    perLight.push_back(row);
  }
  return perLight;
}

}  // namespace

void runCompare(CompareSetup& s) {
  const CompareRequest& req = s.request;
  const StudySpec& spec = *s.spec;
  const bool multi = s.lastFrame > s.firstFrame;
  prepareOutputDir(req.out);
  std::error_code ec;
  std::filesystem::remove(req.out / "metrics.csv", ec);
  std::filesystem::remove(req.out / "metrics.json", ec);
  auto dirFor = [&](const std::string& id, int frame) {
    std::filesystem::path d = req.out / id;
    if (multi) {
      std::ostringstream f;
      f << "frame_" << std::setw(4) << std::setfill('0') << frame;
      d /= f.str();
    }
    prepareOutputDir(d);
    return d;
  };
  const Scene& scene = s.scene();
  auto truthParams = spec.truth.params;
  if (spec.truth.algorithm != "analytic") truthParams.emplace_back("samples", std::to_string(spec.truth.samples));
  // (dump_masks as the plan decided)
  const ConfiguredAlgorithm truthAlgo = makeAlgorithm(spec.truth.algorithm, s.plan.truths.at(0).params);
  const std::string truthLabel = spec.truth.algorithm == "analytic"
                                     ? std::string("analytic")
                                     : spec.truth.algorithm + " N=" + truthAlgo.params.values().at("samples");
  std::ostringstream histogramCsv;  // footprint_histogram.csv
  histogramCsv << "algorithm,light,frame,texel_px_low,texel_px_high,pixels\n";
  std::map<std::size_t, SheetRow> sheetRows;  // algorithm index -> first-frame row
  std::optional<SheetRow> truthRow;
  int width = 0, height = 0;

  const RenderSink sink = [&](const RenderEvent& e) {
    const FrameOutput& F = *e.frame;
    width = F.view.width;
    height = F.view.height;
    std::vector<std::uint8_t> covered(F.view.samples.size());
    for (std::size_t i = 0; i < covered.size(); ++i) covered[i] = F.view.samples[i].covered() ? 1 : 0;
    if (!e.cell) {
      writeRenderDirectory(dirFor("truth", F.frame), F, scene, truthAlgo, req.options, F.lights.empty() ? 0 : e.run->threads,
                           {{"command", "compare"}, {"role", "ground truth"}});
      if (F.frame == s.firstFrame)
        truthRow = SheetRow{"truth: " + truthLabel, {rgbImage(toneMap(F), width, height),
                                                     visibilityImage(F.lights[0].visibility, width, height),
                                                     errorHeatmap(F.lights[0].visibility, F.lights[0].visibility,
                                                                  covered, width, height)}};
      return;
    }
    const StudyAlgorithm& alg = spec.algorithms[e.cell->algorithm];
    const ConfiguredAlgorithm a = makeAlgorithm(alg.name, e.cell->params);
    const auto dir = dirFor(alg.label, F.frame);
    for (std::size_t l = 0; l < F.lights.size(); ++l) {
      const std::string name = l == 0 ? "error.png" : "error_L" + std::to_string(l) + ".png";
      writePngImage(dir / name, errorHeatmap(F.lights[l].visibility, e.truthData->visibility[l], e.truthData->covered,
                                             width, height));
    }
    for (std::size_t l = 0; l < F.lights.size(); ++l) {
      const std::vector<float>& fp = F.lights[l].texelFootprint;
      if (fp.empty()) continue;
      const AliasingMetrics am = computeAliasing(F.lights[l].visibility, F.lights[l].visibility, covered, fp, width, height);
      for (std::size_t b = 0; b < am.histogram.counts.size(); ++b)
        histogramCsv << alg.label << "," << l << "," << F.frame << "," << FootprintHistogram::binLow(static_cast<int>(b))
                     << "," << FootprintHistogram::binHigh(static_cast<int>(b)) << "," << am.histogram.counts[b] << "\n";
      if (am.footprintPixels > 0)
        writePngImage(dir / (l == 0 ? std::string("footprint.png") : "footprint_L" + std::to_string(l) + ".png"),
                      footprintHeatmap(fp, covered, width, height));
    }
    writeRenderDirectory(dir, F, scene, a, req.options, e.run->threads,
                         {{"command", "compare"},
                          {"truth", {{"algorithm", truthAlgo.info->name}, {"params", truthAlgo.params.values()}}},
                          {"metrics", metricsRows(*e.metrics, alg.label, a, scene, F.frame)}});
    if (F.frame == s.firstFrame) {
      const LightMetrics& m = e.metrics->lights[0];
      const std::string label = alg.label + "   RMSE " + fmt(m.m.all.rmse) + "   penumbra RMSE " +
                                fmt(m.m.penumbra.rmse) + "   leak " + fmt(m.m.lightLeak) + "   over-dark " +
                                fmt(m.m.overDarkening) + "   shadow " + fmt(e.run->lights[0].shadowMs.median, 1) + " ms";
      sheetRows[e.cell->algorithm] =
          SheetRow{label, {rgbImage(toneMap(F), width, height), visibilityImage(F.lights[0].visibility, width, height),
                           errorHeatmap(F.lights[0].visibility, e.truthData->visibility[0], e.truthData->covered, width,
                                        height)}};
    }
  };
  std::unique_ptr<StudyStore> store = makeMemoryStore();
  StudyRunOptions opt;
  opt.quiet = req.quiet;
  opt.report = false;
  StudySummary summary;
  const ResultsTable table = runPlan(s.plan, *store, opt, summary, sink);

  // Tables: one row per algorithm x light x frame, identification columns first.
  const std::vector<std::string> lead = {"algorithm", "algo", "params", "light", "light_name", "frame"};
  ResultsTable out;
  out.columns = lead;
  for (const ResultsColumn& c : resultsMetricColumns()) out.columns.push_back(c.name);
  for (const auto& r : table.rows) {
    nlohmann::ordered_json row;
    for (const std::string& c : out.columns) row[c] = r.contains(c) ? r.at(c) : nlohmann::ordered_json(nullptr);
    out.rows.push_back(row);
  }
  writeTextFile(req.out / "metrics.csv", resultsCsv(out));
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (const auto& r : out.rows) rows.push_back(r);
  nlohmann::ordered_json doc = {{"scene", std::filesystem::absolute(scene.path).lexically_normal().string()},
                                {"truth", {{"algorithm", truthAlgo.info->name}, {"params", truthAlgo.params.values()}}},
                                {"frames", {s.firstFrame, s.lastFrame}},
                                {"thresholds", {{"umbra", 0.02}, {"lit", 0.98}, {"leak", 0.1}, {"over_darkening", 0.1},
                                                {"artifact", spec.settings.artifactThreshold},
                                                {"artifact_min_pixels", spec.settings.artifactMinPixels}}},
                                {"rows", rows}};
  writeTextFile(req.out / "metrics.json", doc.dump(2) + "\n");
  writeTextFile(req.out / "footprint_histogram.csv", histogramCsv.str());

  std::vector<SheetRow> sheet;
  if (truthRow) sheet.push_back(*truthRow);
  for (auto& [k, row] : sheetRows) sheet.push_back(std::move(row));
  std::string warning;
  const std::string title = scene.name + "  frame " + std::to_string(s.firstFrame) + "  light 0  truth: " + truthLabel;
  writePngImage(req.out / "sheet.png",
                contactSheet(title, {"image", "visibility (light 0)", "V - V_ref (light 0)"}, sheet, warning));
  if (!warning.empty()) std::fprintf(stderr, "penumbra: warning: %s\n", warning.c_str());
  if (!req.quiet) {
    std::fprintf(stderr, "%-24s %6s %10s %10s %10s %10s %10s %12s %10s\n", "algorithm", "light", "RMSE", "pen. RMSE",
                 "leak", "over-dark", "mismatch", "shadow ms", "agreement");
    for (const auto& r : out.rows)
      if (r["frame"] == s.firstFrame)
        std::fprintf(stderr, "%-24s %6d %10.5f %10.5f %10.5f %10.5f %10.5f %12.2f %10s\n",
                     r["algorithm"].get<std::string>().c_str(), r["light"].get<int>(), r["rmse"].get<double>(),
                     r["penumbra_rmse"].get<double>(), r["light_leak"].get<double>(), r["over_darkening"].get<double>(),
                     r["mismatch"].get<double>(), r["shadow_ms"].get<double>(),
                     r["sample_agreement"].is_null() ? "-" : fmt(r["sample_agreement"].get<double>(), 6).c_str());
  }
}

}  // namespace penumbra
