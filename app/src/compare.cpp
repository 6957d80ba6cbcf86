#include "penumbra/app/compare.h"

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

#include "penumbra/app/figures.h"
#include "penumbra/app/outputs.h"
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
      inputError("--frames ", spec, ": expected A:B or F with integer frames");
    }
  };
  const auto colon = spec.find(':');
  const int a = toInt(spec.substr(0, colon));
  const int b = colon == std::string::npos ? a : toInt(spec.substr(colon + 1));
  if (a < 0 || b < a || b >= frameCount)
    inputError("--frames ", spec, ": out of range; ", scene, " has ", frameCount, " frame(s), 0..", frameCount - 1,
               ", and A <= B");
  return {a, b};
}

std::vector<std::uint8_t> coveredMask(const FrameOutput& f) {
  std::vector<std::uint8_t> m(f.view.samples.size());
  for (std::size_t i = 0; i < m.size(); ++i) m[i] = f.view.samples[i].covered() ? 1 : 0;
  return m;
}

/// Named regions of a frame for region metrics (docs/metrics.md): "receiver", the
/// pixels on the scene's receiver planes, when it has any.
std::vector<RegionMask> frameRegions(const FrameOutput& f) {
  const std::vector<ReceiverPlane> receivers = receiverPlanes(f.scene);
  if (receivers.empty()) return {};
  const std::vector<std::int32_t> tri = receiverTriangles(f.scene, f.world, receivers);
  RegionMask r{"receiver", std::vector<std::uint8_t>(f.view.samples.size(), 0)};
  for (std::size_t i = 0; i < r.mask.size(); ++i) {
    const ViewSample& v = f.view.samples[i];
    r.mask[i] = v.covered() && tri[v.triId] != kNoReceiver ? 1 : 0;
  }
  return {r};
}

std::string fmt(double v, int precision = 4) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(precision) << v;
  return os.str();
}

/// Fraction of (covered pixel, light sample) pairs on which two mask sets agree.
double sampleAgreement(const SampleMasks& a, const SampleMasks& b, const std::vector<std::uint8_t>& covered) {
  std::uint64_t differ = 0, pairs = 0;
  const std::uint64_t lastBits = a.samples % 64 == 0 ? ~0ull : (1ull << (a.samples % 64)) - 1ull;
  for (std::size_t p = 0; p < covered.size(); ++p) {
    if (!covered[p]) continue;
    const auto wa = a.pixel(p), wb = b.pixel(p);
    for (int k = 0; k < a.wordsPerPixel; ++k) {
      std::uint64_t x = wa[k] ^ wb[k];
      if (k == a.wordsPerPixel - 1) x &= lastBits;
      differ += static_cast<std::uint64_t>(__builtin_popcountll(x));
    }
    pairs += static_cast<std::uint64_t>(a.samples);
  }
  return pairs ? 1.0 - static_cast<double>(differ) / static_cast<double>(pairs) : 1.0;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> splitParams(const std::string& id, const std::vector<std::string>& raw,
                                                             bool allowBare) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& p : raw) {
    const auto eq = p.find('=');
    if (eq == std::string::npos || eq == 0) inputError("--param ", p, ": expected key=value");
    std::string key = p.substr(0, eq);
    const std::string value = p.substr(eq + 1);
    const auto dot = key.find('.');
    if (dot == std::string::npos) {
      if (!allowBare) inputError("--param ", p, ": expected algo.key=value (which algorithm does it belong to?)");
      out.emplace_back(key, value);
      continue;
    }
    const std::string target = key.substr(0, dot);
    if (allowBare && target != id)
      inputError("--param ", p, ": names algorithm '", target, "' but --algo is '", id, "'");
    if (target == id) out.emplace_back(key.substr(dot + 1), value);
  }
  return out;
}

CompareSetup prepareCompare(const CompareRequest& req) {
  CompareSetup s;
  s.request = req;
  // Algorithms and their parameters.
  const std::vector<std::string> ids = splitList(req.algos, ',');
  if (ids.empty()) inputError("--algos: give at least one algorithm, e.g. --algos hard,reference");
  std::set<std::string> seen;
  for (const std::string& id : ids) {
    // An id names an output folder: a name, optionally @tag, from a safe alphabet.
    const auto at = id.find('@');
    const bool safe = std::all_of(id.begin(), id.end(), [](char c) {
      return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
             c == '+' || c == '@';
    });
    if (!safe || at == 0 || (at != std::string::npos && (id.find('@', at + 1) != std::string::npos || at + 1 == id.size())))
      inputError("--algos ", id, ": expected name or name@tag, with letters, digits, '_', '-' and '+' only");
    if (id == "truth") inputError("--algos truth: 'truth' is reserved for the ground truth's output folder");
    if (!seen.insert(id).second) inputError("--algos: '", id, "' is listed twice (use name@tag for variants)");
  }
  for (const std::string& p : req.params) {
    const auto dot = p.find('.');
    const auto eq = p.find('=');
    if (dot == std::string::npos || (eq != std::string::npos && dot > eq))
      inputError("--param ", p, ": expected algo.key=value or truth.key=value");
    const std::string target = p.substr(0, dot);
    if (target != "truth" && !seen.count(target)) {
      std::string list;
      for (const auto& id : ids) list += (list.empty() ? "" : ", ") + id;
      inputError("--param ", p, ": '", target, "' is not in --algos (", list, ") and is not 'truth'");
    }
  }
  if (req.reference != "reference" && req.reference != "analytic")
    inputError("--reference ", req.reference, ": expected reference or analytic");
  auto truthParams = splitParams("truth", req.params, false);
  if (req.reference == "reference") {
    if (!isSupportedSampleCount(req.referenceSamples))
      inputError("--reference-samples ", req.referenceSamples, ": must be 1, 16, 64, 128, 256, 1024 or 4096");
    bool has = false;
    for (const auto& kv : truthParams) has |= kv.first == "samples";
    if (!has) truthParams.emplace_back("samples", std::to_string(req.referenceSamples));
  }
  // Keep per-sample masks wherever an algorithm can produce them, so that
  // sample_agreement can be measured (unless the user decided otherwise).
  auto withMasks = [](const std::string& name, std::vector<std::pair<std::string, std::string>> p) {
    const AlgorithmInfo& info = findAlgorithm(name);
    const bool can = std::any_of(info.params.begin(), info.params.end(), [](const ParamSpec& ps) { return ps.key == "dump_masks"; });
    const bool given = std::any_of(p.begin(), p.end(), [](const auto& kv) { return kv.first == "dump_masks"; });
    if (can && !given) p.emplace_back("dump_masks", "true");
    return p;
  };
  // Parameter errors name the entry as the user wrote it (hard@b, truth).
  auto make = [](const std::string& name, const std::string& id, const std::vector<std::pair<std::string, std::string>>& p) {
    try {
      return makeAlgorithm(name, p);
    } catch (const InputError& e) {
      if (e.kind() != InputError::Kind::Parameter) throw;
      throw InputError::parameter(id, e.key(), e.value(), e.problem());
    }
  };
  s.truth = make(req.reference, "truth", withMasks(req.reference, truthParams));
  for (const std::string& id : ids) {
    const std::string name = id.substr(0, id.find('@'));
    CompareEntry e;
    e.id = id;
    e.algo = make(name, id, withMasks(name, splitParams(id, req.params, false)));
    e.reusesTruth = name == req.reference && e.algo.params.values() == s.truth.params.values();
    s.entries.push_back(std::move(e));
  }
  validateRenderOptions(req.options);
  s.scene = loadScene(req.scenePath);
  std::tie(s.firstFrame, s.lastFrame) = parseFrames(req.frames, s.scene.frameCount(), req.scenePath.string());
  // Let every algorithm look at the first frame now, so that an algorithm that
  // cannot handle the scene fails before anything is written.
  const Scene first = sceneForRun(s.scene, s.firstFrame, req.options);
  WorldGeometry world;
  buildWorldGeometry(first, world);
  const FrameContext ctx{first, world, s.firstFrame};
  s.truth.algorithm->beginFrame(ctx);
  for (auto& e : s.entries) e.algo.algorithm->beginFrame(ctx);
  return s;
}

void runCompare(CompareSetup& s) {
  const CompareRequest& req = s.request;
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

  FrameRenderer renderer(req.options);
  const std::string truthLabel = req.reference == "reference"
                                     ? "reference N=" + s.truth.params.values().at("samples")
                                     : std::string("analytic");
  const std::size_t nl = s.scene.lights.size();
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  // Previous frame, for temporal instability.
  std::vector<std::vector<float>> prevTruth;
  std::vector<std::uint8_t> prevCovered;
  std::vector<RegionMask> prevRegions;
  std::map<std::string, std::vector<std::vector<float>>> prevVis;
  std::vector<SheetRow> sheet;
  int width = 0, height = 0;

  for (int frame = s.firstFrame; frame <= s.lastFrame; ++frame) {
    const FrameOutput& T = renderer.render(s.scene, frame, *s.truth.algorithm, req.quiet ? "" : "truth (" + truthLabel + ")");
    width = T.view.width;
    height = T.view.height;
    std::vector<std::vector<float>> truthVis;
    std::vector<SampleMasks> truthMasks;
    for (const LightOutput& L : T.lights) {
      truthVis.push_back(L.visibility);
      truthMasks.push_back(L.masks);
    }
    const std::vector<std::uint8_t> covered = coveredMask(T);
    std::vector<RegionMask> regions = frameRegions(T);
    for (RegionMask& r : regions) r.mask = regionMask(covered, r.mask);
    writeRenderDirectory(dirFor("truth", frame), T, s.scene, s.truth, req.options, renderer.threads(),
                         {{"command", "compare"}, {"role", "ground truth"}});
    if (frame == s.firstFrame)
      sheet.push_back({"truth: " + truthLabel, {rgbImage(toneMap(T), width, height),
                                                visibilityImage(truthVis[0], width, height),
                                                errorHeatmap(truthVis[0], truthVis[0], covered, width, height)}});

    auto evaluate = [&](CompareEntry& e, const FrameOutput& F) {
      const auto dir = dirFor(e.id, frame);
      nlohmann::ordered_json perLight = nlohmann::ordered_json::array();
      std::string rowLabel = e.id;
      for (std::size_t l = 0; l < nl; ++l) {
        const LightOutput& L = F.lights[l];
        const VisibilityMetrics m = computeMetrics(L.visibility, truthVis[l], covered, width, height);
        nlohmann::ordered_json row = {{"algorithm", e.id},
                              {"algo", e.algo.info->name},
                              {"params", paramString(e.algo.params)},
                              {"light", l},
                              {"light_name", s.scene.lights[l].name},
                              {"frame", frame}};
        for (const auto& [k, v] : metricColumns(m)) row[k] = v;
        if (frame > s.firstFrame && prevVis.count(e.id))
          row["temporal_instability"] = temporalInstability(L.visibility, prevVis[e.id][l], truthVis[l],
                                                            prevTruth[l], covered, prevCovered, width, height);
        else
          row["temporal_instability"] = nullptr;
        // The same metrics over each region (e.g. receiver_rmse), in the same order.
        for (std::size_t g = 0; g < regions.size(); ++g) {
          const RegionMask& reg = regions[g];
          const VisibilityMetrics rm = computeMetrics(L.visibility, truthVis[l], reg.mask, width, height);
          for (const auto& [k, v] : metricColumns(rm, reg.name + "_")) row[k] = v;
          const bool prev = frame > s.firstFrame && prevVis.count(e.id) && g < prevRegions.size() &&
                            prevRegions[g].name == reg.name;
          row[reg.name + "_temporal_instability"] =
              prev ? nlohmann::ordered_json(temporalInstability(L.visibility, prevVis[e.id][l], truthVis[l],
                                                                prevTruth[l], reg.mask, prevRegions[g].mask, width,
                                                                height))
                   : nlohmann::ordered_json(nullptr);
        }
        if (!L.masks.empty() && !truthMasks[l].empty() && L.masks.sampleSet == truthMasks[l].sampleSet)
          row["sample_agreement"] = sampleAgreement(L.masks, truthMasks[l], covered);
        else
          row["sample_agreement"] = nullptr;
        row["shadow_ms"] = L.shadowMs;
        row["map_build_ms"] = L.mapBuildMs;
        row["light_raster_ms"] = L.lightRasterMs;
        row["total_ms"] = F.timings.total;
        rows.push_back(row);
        perLight.push_back(row);
        const std::string name = l == 0 ? "error.png" : "error_L" + std::to_string(l) + ".png";
        writePngImage(dir / name, errorHeatmap(L.visibility, truthVis[l], covered, width, height));
        if (l == 0)
          rowLabel += "   RMSE " + fmt(m.all.rmse) + "   penumbra RMSE " + fmt(m.penumbra.rmse) + "   leak " +
                      fmt(m.lightLeak) + "   over-dark " + fmt(m.overDarkening) + "   shadow " +
                      fmt(L.shadowMs, 1) + " ms";
      }
      writeRenderDirectory(dir, F, s.scene, e.algo, req.options, renderer.threads(),
                           {{"command", "compare"}, {"truth", {{"algorithm", s.truth.info->name},
                                                               {"params", s.truth.params.values()}}},
                            {"metrics", perLight}});
      if (frame == s.firstFrame)
        sheet.push_back({rowLabel, {rgbImage(toneMap(F), width, height),
                                    visibilityImage(F.lights[0].visibility, width, height),
                                    errorHeatmap(F.lights[0].visibility, truthVis[0], covered, width, height)}});
      std::vector<std::vector<float>>& prev = prevVis[e.id];
      prev.resize(nl);
      for (std::size_t l = 0; l < nl; ++l) prev[l] = F.lights[l].visibility;
    };

    // Entries identical to the truth reuse its frame; keep a copy only if needed,
    // since the renderer's output is overwritten by the next render.
    std::optional<FrameOutput> truthFrame;
    for (const CompareEntry& e : s.entries)
      if (e.reusesTruth && !truthFrame) truthFrame = T;
    for (CompareEntry& e : s.entries) {
      if (e.reusesTruth) {
        evaluate(e, *truthFrame);
        continue;
      }
      const FrameOutput& F = renderer.render(s.scene, frame, *e.algo.algorithm, req.quiet ? "" : e.id);
      evaluate(e, F);
    }
    prevTruth = truthVis;
    prevCovered = covered;
    prevRegions = regions;
    if (!req.quiet) std::fprintf(stderr, "compare: frame %d done\n", frame);
  }

  // Tables: one row per algorithm x light x frame.
  std::ostringstream csv;
  const nlohmann::ordered_json& first = rows.at(0);
  std::vector<std::string> cols;
  for (auto it = first.begin(); it != first.end(); ++it) cols.push_back(it.key());
  // Keep identification columns first, in a fixed order.
  const std::vector<std::string> lead = {"algorithm", "algo", "params", "light", "light_name", "frame"};
  std::vector<std::string> ordered = lead;
  for (const auto& c : cols)
    if (std::find(lead.begin(), lead.end(), c) == lead.end()) ordered.push_back(c);
  for (std::size_t i = 0; i < ordered.size(); ++i) csv << (i ? "," : "") << ordered[i];
  csv << "\n";
  for (const auto& r : rows) {
    for (std::size_t i = 0; i < ordered.size(); ++i) {
      const auto& v = r.at(ordered[i]);
      csv << (i ? "," : "");
      if (v.is_null()) continue;
      if (v.is_string()) csv << '"' << v.get<std::string>() << '"';
      else if (v.is_number_float()) csv << std::setprecision(9) << v.get<double>();
      else csv << v.dump();
    }
    csv << "\n";
  }
  writeTextFile(req.out / "metrics.csv", csv.str());
  nlohmann::ordered_json doc = {{"scene", std::filesystem::absolute(s.scene.path).lexically_normal().string()},
                        {"truth", {{"algorithm", s.truth.info->name}, {"params", s.truth.params.values()}}},
                        {"frames", {s.firstFrame, s.lastFrame}},
                        {"thresholds", {{"umbra", 0.02}, {"lit", 0.98}, {"leak", 0.1}, {"over_darkening", 0.1}}},
                        {"rows", rows}};
  writeTextFile(req.out / "metrics.json", doc.dump(2) + "\n");

  std::string warning;
  const std::string title = s.scene.name + "  frame " + std::to_string(s.firstFrame) + "  light 0  truth: " + truthLabel;
  writePngImage(req.out / "sheet.png",
                contactSheet(title, {"image", "visibility (light 0)", "V - V_ref (light 0)"}, sheet, warning));
  if (!warning.empty()) std::fprintf(stderr, "penumbra: warning: %s\n", warning.c_str());
  if (!req.quiet) {
    std::fprintf(stderr, "%-24s %6s %10s %10s %10s %10s %12s %10s\n", "algorithm", "light", "RMSE", "pen. RMSE", "leak",
                 "over-dark", "shadow ms", "agreement");
    for (const auto& r : rows)
      if (r["frame"] == s.firstFrame)
        std::fprintf(stderr, "%-24s %6d %10.5f %10.5f %10.5f %10.5f %12.2f %10s\n", r["algorithm"].get<std::string>().c_str(),
                     r["light"].get<int>(), r["rmse"].get<double>(), r["penumbra_rmse"].get<double>(),
                     r["light_leak"].get<double>(), r["over_darkening"].get<double>(), r["shadow_ms"].get<double>(),
                     r["sample_agreement"].is_null() ? "-" : fmt(r["sample_agreement"].get<double>(), 6).c_str());
    std::fprintf(stderr, "wrote %s/{metrics.csv, metrics.json, sheet.png, truth/, <algorithm>/}\n",
                 req.out.string().c_str());
  }
}

}  // namespace penumbra
