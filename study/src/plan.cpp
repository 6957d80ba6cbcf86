#include "penumbra/study/plan.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include "penumbra/core/error.h"
#include "penumbra/core/hash.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

namespace {

using nlohmann::json;

std::string valueText(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_array() && v.size() == 2) return v[0].dump() + "x" + v[1].dump();
  return v.dump();
}

glm::ivec2 sizeOf(const json& v) {
  if (v.is_array()) return {v[0].get<int>(), v[1].get<int>()};
  return {v.get<int>(), v.get<int>()};
}

std::string paramText(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  std::ostringstream os;
  os.precision(9);
  os << v.get<double>();
  return os.str();
}

json sizeJson(const std::optional<glm::ivec2>& s) {
  return s ? json::array({s->x, s->y}) : json(nullptr);
}

std::string keyOf(const json& j) { return hex64(fnv1a64(j.dump())); }

bool hasParam(const std::string& algorithm, const std::string& key) {
  const AlgorithmInfo& info = findAlgorithm(algorithm);
  return std::any_of(info.params.begin(), info.params.end(), [&](const ParamSpec& p) { return p.key == key; });
}

bool given(const std::vector<std::pair<std::string, std::string>>& params, const std::string& key) {
  return std::any_of(params.begin(), params.end(), [&](const auto& kv) { return kv.first == key; });
}

void setParam(std::vector<std::pair<std::string, std::string>>& params, const std::string& key, const std::string& v) {
  std::erase_if(params, [&](const auto& kv) { return kv.first == key; });
  params.emplace_back(key, v);
}

/// Effective parameters (defaults filled in), canonical, for keys.
json effectiveParams(const std::string& algorithm, const std::vector<std::pair<std::string, std::string>>& params) {
  const ConfiguredAlgorithm c = makeAlgorithm(algorithm, params);
  json j = json::object();
  for (const auto& [k, v] : c.params.values()) j[k] = v;
  return j;
}

}  // namespace

std::uint64_t programHash() {
  static std::once_flag once;
  static std::uint64_t hash = 0;
  std::call_once(once, [] {
    std::ifstream in("/proc/self/exe", std::ios::binary);
    std::vector<char> block(1 << 20);
    std::uint64_t h = kFnvOffset;
    while (in) {
      in.read(block.data(), static_cast<std::streamsize>(block.size()));
      h = fnv1a64(block.data(), static_cast<std::size_t>(in.gcount()), h);
    }
    hash = h;
  });
  return hash;
}

StudyPlan planStudy(const StudySpec& spec) {
  StudyPlan plan;
  plan.spec = &spec;
  plan.programHash = programHash();
  const std::string file = spec.file.string();
  const StudySettings& set = spec.settings;

  // ---- scenes and their frames
  for (const StudyScene& s : spec.scenes) {
    PlannedScene p;
    p.spec = &s;
    p.scene = loadScene(s.path);
    p.inputsHash = p.scene.inputsHash;
    for (const Object& o : p.scene.objects) p.triangles += o.mesh->triangles.size();
    const int n = p.scene.frameCount();
    if (spec.frames.all) {
      for (int f = 0; f < n; ++f) p.frames.push_back(f);
    } else {
      for (int f : spec.frames.list)
        if (f < n) p.frames.push_back(f);
      if (p.frames.empty())
        fileError(file, "/frames", "none of the frames exists in scene '", s.label, "' (", n, " frame(s), 0..", n - 1,
                  ")");
    }
    plan.scenes.push_back(std::move(p));
  }

  // Per-sample masks are kept when some configuration can compare them.
  bool masks = false;
  for (const StudyAlgorithm& a : spec.algorithms) masks = masks || hasParam(a.name, "dump_masks");
  masks = masks && spec.truth.algorithm == "reference";

  std::map<std::string, std::size_t> truthIndex;
  std::vector<PlannedCell> cells;
  for (std::size_t si = 0; si < plan.scenes.size(); ++si) {
    const PlannedScene& ps = plan.scenes[si];
    const StudyScene& ss = *ps.spec;
    for (int frame : ps.frames)
      for (std::size_t ai = 0; ai < spec.algorithms.size(); ++ai) {
        const StudyAlgorithm& alg = spec.algorithms[ai];
        if (!alg.scenes.empty() && std::find(alg.scenes.begin(), alg.scenes.end(), ss.label) == alg.scenes.end())
          continue;
        // The axes that apply to this configuration, then their Cartesian product.
        std::vector<const SweepAxis*> axes;
        for (const SweepAxis& ax : spec.sweep) {
          if (!ax.isParameter()) {
            axes.push_back(&ax);
            continue;
          }
          const std::string label = ax.axis.substr(0, ax.axis.find('.'));
          const std::string key = ax.axis.substr(ax.axis.find('.') + 1);
          if ((label == "*" || label == alg.label) && hasParam(alg.name, key)) axes.push_back(&ax);
        }
        std::vector<std::size_t> idx(axes.size(), 0);
        for (bool done = false; !done;) {
          PlannedCell c;
          c.scene = si;
          c.frame = frame;
          c.algorithm = ai;
          c.params = alg.params;
          c.repeat = set.repeat;
          RenderOptions& o = c.options;
          o.tileSize = set.tileSize;
          o.tileHeight = set.tileHeight;
          o.lightTileSize = set.lightTileSize;
          o.lightTileHeight = set.lightTileHeight;
          o.threads = set.threads;
          o.cull = set.cull;
          o.seed = set.seed;
          o.resolution = ss.resolution ? ss.resolution : set.resolution;
          o.mapSize = alg.mapSize ? alg.mapSize : ss.mapSize ? ss.mapSize : set.mapSize;
          o.sizeScale = set.scale;
          o.aovs = set.aovs;
          o.texelFootprint = set.texelFootprint;
          int truthSamples = spec.truth.samples;
          for (std::size_t k = 0; k < axes.size(); ++k) {
            const SweepAxis& ax = *axes[k];
            const json& v = ax.values[idx[k]];
            c.sweep.emplace_back(ax.axis, valueText(v));
            c.sweepJson[ax.axis] = v;
            if (ax.axis == "tile_size") {
              const glm::ivec2 t = sizeOf(v);
              o.setAllTiles(t.x, t.y);  // every pass: the tiles study times both passes per tile
            }
            else if (ax.axis == "threads") o.threads = v.get<int>();
            else if (ax.axis == "resolution") o.resolution = sizeOf(v);
            else if (ax.axis == "map_size") o.mapSize = sizeOf(v);
            else if (ax.axis == "truth_samples") truthSamples = v.get<int>();
            else if (ax.axis == "light_samples") {
              truthSamples = v.get<int>();
              if (hasParam(alg.name, "samples")) setParam(c.params, "samples", std::to_string(v.get<int>()));
            }
            else setParam(c.params, ax.axis.substr(ax.axis.find('.') + 1), paramText(v));
          }
          if (masks && hasParam(alg.name, "dump_masks") && !given(c.params, "dump_masks"))
            c.params.emplace_back("dump_masks", "true");
          // Check the effective sizes now (an override times the scale may exceed the limit).
          try {
            validateRenderOptions(o);
            (void)sceneForRun(ps.scene, frame, o);
          } catch (const InputError& e) {
            fileError(file, ss.where, "scene '", ss.label, "': ", e.problem());
          }

          // The truth of this cell.
          PlannedTruth t;
          t.scene = si;
          t.frame = frame;
          t.algorithm = spec.truth.algorithm;
          t.params = spec.truth.params;
          if (t.algorithm != "analytic") setParam(t.params, "samples", std::to_string(truthSamples));
          if (t.algorithm == "reference") {
            if (masks) setParam(t.params, "dump_masks", "true");
          }
          t.options = RenderOptions{};
          t.options.tileSize = set.tileSize;
          t.options.tileHeight = set.tileHeight;
          t.options.lightTileSize = set.lightTileSize;
          t.options.lightTileHeight = set.lightTileHeight;
          t.options.threads = set.threads;
          t.options.cull = o.cull;
          t.options.seed = o.seed;
          t.options.resolution = o.resolution;
          t.options.sizeScale = o.sizeScale;
          t.options.aovs = o.aovs;
          t.masks = masks;
          t.overlap = set.overlap;
          const json truthKey = {{"kind", "truth"},
                                 {"v", 1},
                                 {"program", hex64(plan.programHash)},
                                 {"scene", hex64(ps.inputsHash)},
                                 {"frame", frame},
                                 {"algorithm", t.algorithm},
                                 {"params", effectiveParams(t.algorithm, t.params)},
                                 {"cull", static_cast<int>(t.options.cull)},
                                 {"seed", t.options.seed},
                                 {"resolution", sizeJson(t.options.resolution)},
                                 {"scale", t.options.sizeScale},
                                 {"masks", t.masks},
                                 {"overlap", t.overlap},
                                 {"overlap_samples", t.overlap ? set.overlapSamples : 0}};
          t.key = keyOf(truthKey);
          auto [it, inserted] = truthIndex.emplace(t.key, plan.truths.size());
          if (inserted) plan.truths.push_back(std::move(t));
          c.truth = it->second;

          const json renderKey = {{"kind", "render"},
                                  {"v", 1},
                                  {"program", hex64(plan.programHash)},
                                  {"scene", hex64(ps.inputsHash)},
                                  {"frame", frame},
                                  {"algorithm", alg.name},
                                  {"params", effectiveParams(alg.name, c.params)},
                                  {"tile_size", o.tileSize},
                                  {"tile_height", o.tileHeight},
                                  {"light_tile", {o.lightTileSize, o.lightTileHeight}},
                                  {"threads", o.threads},
                                  {"cull", static_cast<int>(o.cull)},
                                  {"seed", o.seed},
                                  {"resolution", sizeJson(o.resolution)},
                                  {"map_size", sizeJson(o.mapSize)},
                                  {"scale", o.sizeScale},
                                  {"aovs", o.aovs},
                                  {"texel_footprint", o.texelFootprint},
                                  {"repeat", c.repeat}};
          c.renderKey = keyOf(renderKey);
          // The label and sweep values are in the cell's key (they are in its row):
          // two labels of one configuration share the render, not the cell.
          json sweepKey = json::object();
          for (const auto& [k, v] : c.sweep) sweepKey[k] = v;
          c.cellKey = keyOf({{"kind", "cell"},
                             {"label", alg.label},
                             {"sweep", sweepKey},
                             {"render", c.renderKey},
                             {"truth", plan.truths[c.truth].key},
                             {"artifact_threshold", set.artifactThreshold},
                             {"artifact_min_pixels", set.artifactMinPixels}});
          std::string series = ss.label + "\x1f" + alg.label;
          for (const auto& [k, v] : c.sweep) series += "\x1f" + k + "=" + v;
          c.seriesKey = series;
          cells.push_back(std::move(c));

          // Next combination (odometer order: the last axis varies fastest).
          done = true;
          for (std::size_t k = axes.size(); k-- > 0;) {
            if (++idx[k] < axes[k]->values.size()) {
              done = false;
              break;
            }
            idx[k] = 0;
          }
        }
      }
  }
  // Group by truth (first-appearance order), keeping the grid order inside a group.
  std::stable_sort(cells.begin(), cells.end(), [](const PlannedCell& a, const PlannedCell& b) { return a.truth < b.truth; });
  // Cells are distinct: the label and the sweep values are part of every key, and the
  // study file's checks refuse repeated labels and sweep values. Values that differ as
  // JSON but mean the same (a size as [w, h] and as "WxH") still meet here: bad input.
  std::set<std::string> seen;
  for (PlannedCell& c : cells) {
    if (!seen.insert(c.cellKey).second)
      fileError(file, "/sweep", "two cells are the same configuration (", spec.algorithms[c.algorithm].label,
                ", frame ", c.frame, "): a sweep axis lists one value twice in different forms");
    plan.cells.push_back(std::move(c));
  }
  // Cells that are the truth's own configuration (same algorithm, effective
  // parameters and camera settings; truths plan no light passes, so map sizes and
  // tiles do not matter... but timings do: tile and threads must match too).
  for (std::size_t i = 0; i < plan.cells.size(); ++i) {
    const PlannedCell& c = plan.cells[i];
    PlannedTruth& t = plan.truths[c.truth];
    const RenderOptions &a = c.options, &b = t.options;
    if (spec.algorithms[c.algorithm].name == t.algorithm && c.repeat == 1 && a.tileSize == b.tileSize && a.tileHeight == b.tileHeight &&
        a.lightTileSize == b.lightTileSize && a.lightTileHeight == b.lightTileHeight &&
        a.threads == b.threads && a.cull == b.cull && a.seed == b.seed && a.resolution == b.resolution &&
        a.sizeScale == b.sizeScale &&
        effectiveParams(t.algorithm, c.params) == effectiveParams(t.algorithm, t.params))
      t.sameRender.push_back(i);
  }
  return plan;
}

namespace {

struct SizeCounts {
  double pixels = 0, texels = 0, lights = 0;
};

SizeCounts sizesOf(const StudyPlan& plan, std::size_t scene, int frame, const RenderOptions& o) {
  const Scene s = sceneForRun(plan.scenes[scene].scene, frame, o);
  SizeCounts c;
  c.pixels = static_cast<double>(s.camera.width) * s.camera.height;
  for (const Light& l : s.lights) c.texels += static_cast<double>(l.map.width) * l.map.height;
  c.lights = static_cast<double>(s.lights.size());
  return c;
}

double samplesOf(const std::vector<std::pair<std::string, std::string>>& params) {
  for (const auto& [k, v] : params)
    if (k == "samples") return std::stod(v);
  return 256.0;
}

}  // namespace

double estimateCellSeconds(const StudyPlan& plan, const PlannedCell& c) {
  // Coefficients from the bench/README.md measurements (2 threads, 1280 x 720,
  // N = 256), scaled by pixels, samples and triangles. Rough by design: they order
  // and balance work, they do not predict it.
  const SizeCounts z = sizesOf(plan, c.scene, c.frame, c.options);
  const double tris = static_cast<double>(plan.scenes[c.scene].triangles);
  const std::string& name = plan.spec->algorithms[c.algorithm].name;
  const double n = samplesOf(c.params) / 256.0;
  const double geometry = 1.5e-7 * tris * (1.0 + z.lights);
  double perPixel = 3e-8;  // hard
  if (name == "pcf") perPixel = 1.5e-7;
  else if (name == "pcss") perPixel = 4e-7;
  else if (name == "vsm" || name == "esm") perPixel = 1.2e-7;
  else if (name == "convolution") perPixel = 3e-7;
  else if (name == "reference") perPixel = 8e-7 * n * (1.0 + tris / 1e5);
  else if (name == "afsm") perPixel = 8e-7 * n * (1.0 + tris / 5e4);
  else if (name == "bitmask") perPixel = 4e-7 * n * (1.0 + tris / 1e5);  // merge=2: 0.25-0.7x the reference's
  else if (name == "analytic") perPixel = 5e-7;
  return c.repeat * (geometry + 4e-9 * z.texels + perPixel * z.pixels * z.lights);
}

double estimateTruthSeconds(const StudyPlan& plan, const PlannedTruth& t) {
  const SizeCounts z = sizesOf(plan, t.scene, t.frame, t.options);
  const double tris = static_cast<double>(plan.scenes[t.scene].triangles);
  const double n = t.algorithm == "reference" ? samplesOf(t.params) / 256.0 : 0.0;
  double s = 1.5e-7 * tris + (t.algorithm == "reference" ? 8e-7 * n * (1.0 + tris / 1e5) : 5e-7) * z.pixels * z.lights;
  if (t.overlap) s *= 2.0;
  return s;
}

std::vector<char> reportRows(const StudyPlan& plan) {
  std::vector<char> rows(plan.cells.size(), 0);
  std::set<std::pair<std::size_t, std::size_t>> seen;  // (scene, algorithm entry)
  for (std::size_t k = 0; k < plan.cells.size(); ++k)
    rows[k] = seen.insert({plan.cells[k].scene, plan.cells[k].algorithm}).second ? 1 : 0;
  return rows;
}

std::vector<std::ptrdiff_t> seriesPredecessors(const StudyPlan& plan) {
  std::vector<std::size_t> order(plan.cells.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const PlannedCell &ca = plan.cells[a], &cb = plan.cells[b];
    return ca.frame != cb.frame ? ca.frame < cb.frame : ca.seriesKey < cb.seriesKey;
  });
  std::vector<std::ptrdiff_t> pred(plan.cells.size(), -1);
  std::map<std::string, std::size_t> last;
  for (std::size_t k : order) {
    const auto it = last.find(plan.cells[k].seriesKey);
    if (it != last.end()) pred[k] = static_cast<std::ptrdiff_t>(it->second);
    last[plan.cells[k].seriesKey] = k;
  }
  return pred;
}

}  // namespace penumbra
