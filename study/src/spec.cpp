// Study-file parser (format: docs/studies.md). Strict, like the scene parser: every
// key is known, every value checked, and every problem is one line
//   <file>: <JSON pointer>: <problem>
// Algorithm parameters are validated by the registry itself; its parameter errors
// are re-anchored at the JSON pointer of the value that caused them.
#include "penumbra/study/spec.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "penumbra/core/json_reader.h"
#include "penumbra/core/sampling.h"
#include "penumbra/scenes/builtin.h"
#include "penumbra/shadows/registry.h"
#include "penumbra/study/columns.h"

namespace penumbra {

namespace {

using nlohmann::json;

constexpr int kMaxImage = 16384;

/// A JSON value as a parameter string: numbers in canonical form, booleans as
/// true/false, strings as they are.
std::string paramString(const json& v, const std::string& file, const std::string& ptr) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number()) {
    std::ostringstream os;
    os.precision(9);
    os << v.get<double>();
    return os.str();
  }
  fileError(file, ptr, "expected a number, a string or true/false, got ", jsonTypeName(v));
}

/// [w, h] or N.
glm::ivec2 readSize(const json& v, const std::string& file, const std::string& ptr) {
  auto one = [&](const json& e, const std::string& p) {
    if (!e.is_number_integer()) fileError(file, p, "expected an integer, got ", jsonTypeName(e));
    const long long x = e.get<long long>();
    if (x < 1 || x > kMaxImage) fileError(file, p, "must be in [1, ", kMaxImage, "], got ", x);
    return static_cast<int>(x);
  };
  if (v.is_array()) {
    if (v.size() != 2) fileError(file, ptr, "expected [width, height] or one integer");
    return {one(v[0], ptr + "/0"), one(v[1], ptr + "/1")};
  }
  const int n = one(v, ptr);
  return {n, n};
}

std::optional<glm::ivec2> optionalSize(JsonNode& n, const std::string& key) {
  if (!n.has(key)) return std::nullopt;
  return readSize(n.raw(key), n.file(), n.path(key));
}

/// Creates the algorithm to validate its parameters; a parameter error becomes a
/// file error at the parameter's place (`paramsPtr`/key), others at `where`.
void validateAlgorithm(const std::string& name, const std::vector<std::pair<std::string, std::string>>& params,
                       const std::string& file, const std::string& where, const std::string& paramsPtr) {
  try {
    (void)makeAlgorithm(name, params);
  } catch (const InputError& e) {
    if (e.kind() == InputError::Kind::Parameter) fileError(file, paramsPtr + "/" + e.key(), e.problem());
    fileError(file, where, e.problem());
  }
}

CellSelector readSelector(const json& v, const std::string& file, const std::string& ptr,
                          const std::set<std::string>& labels, const std::set<std::string>& axes) {
  CellSelector s;
  if (v.is_string()) {
    s.label = v.get<std::string>();
  } else {
    JsonNode n(v, ptr, file);
    s.label = n.string("algorithm");
    for (const std::string& axis : axes)
      if (n.has(axis)) s.fixed[axis] = n.raw(axis);
    n.finish();
  }
  if (!labels.count(s.label)) {
    std::string list;
    for (const auto& l : labels) list += (list.empty() ? "" : ", ") + l;
    fileError(file, v.is_string() ? ptr : ptr + "/algorithm", "no algorithm labelled '", s.label, "' (labels: ", list,
              ")");
  }
  return s;
}

void checkMetric(const std::string& metric, const std::string& file, const std::string& ptr) {
  if (isResultsMetric(metric)) return;
  fileError(file, ptr, "unknown metric '", metric, "' (", resultsMetricHelp(), ")");
}

std::vector<std::string> readSceneLabels(JsonNode& n, const std::string& key, const std::set<std::string>& scenes) {
  std::vector<std::string> out;
  if (!n.has(key)) return out;
  const json& v = n.raw(key);
  if (!v.is_array()) n.failAt(key, "expected an array of scene names");
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string ptr = n.path(key) + "/" + std::to_string(i);
    if (!v[i].is_string()) fileError(n.file(), ptr, "expected a scene name");
    const std::string s = v[i].get<std::string>();
    if (!scenes.count(s)) fileError(n.file(), ptr, "no scene '", s, "' in this study");
    out.push_back(s);
  }
  return out;
}

}  // namespace

StudySpec parseStudy(const std::string& text, const std::filesystem::path& path, double scale) {
  StudySpec spec;
  spec.file = path;
  const std::string file = path.string();
  spec.source = parseJsonText(text, file);
  JsonNode root(spec.source, "", file);
  spec.name = root.string("name", path.stem().string());
  spec.description = root.string("description", "");
  spec.notes = root.string("notes", "");

  // ---- scenes
  {
    const json& v = root.has("scenes") ? root.raw("scenes") : json();
    if (!v.is_array() || v.empty()) root.fail("'scenes' must be a non-empty array");
    std::set<std::string> labels;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string ptr = "/scenes/" + std::to_string(i);
      StudyScene s;
      s.where = ptr;
      if (v[i].is_string()) {
        s.ref = v[i].get<std::string>();
      } else {
        JsonNode n(v[i], ptr, file);
        s.ref = n.string("scene");
        s.resolution = optionalSize(n, "resolution");
        s.mapSize = optionalSize(n, "map_size");
        s.label = n.string("label", "");
        n.finish();
      }
      // Paths (a '/' or a .json extension) are relative to the study file, and other
      // names are built-in scenes: neither is looked up in the working directory, so
      // that a study means the same from anywhere.
      const std::string where = v[i].is_string() ? ptr : ptr + "/scene";
      std::filesystem::path candidate(s.ref);
      const bool isPath = s.ref.find('/') != std::string::npos || candidate.extension() == ".json";
      std::error_code ec;
      if (isPath) {
        const bool relative = candidate.is_relative();
        if (relative) candidate = (path.parent_path() / candidate).lexically_normal();
        if (!std::filesystem::exists(candidate, ec))
          fileError(file, where, "no such scene file ", candidate.string(),
                    relative ? " (paths are relative to the study file)" : "");
        if (!std::filesystem::is_regular_file(candidate, ec))
          fileError(file, where, candidate.string(), ": not a regular file");
        s.path = candidate;
      } else {
        s.path = builtinSceneDir() / (s.ref + ".json");
        if (!std::filesystem::is_regular_file(s.path, ec)) {
          std::string names;
          for (const auto& b : listBuiltinScenes()) names += (names.empty() ? "" : ", ") + b.name;
          fileError(file, where, "no built-in scene '", s.ref, "' (built-in: ", names,
                    "; a scene file needs a '/' or a .json extension)");
        }
      }
      if (s.label.empty()) s.label = s.path.stem().string();
      if (!labels.insert(s.label).second)
        fileError(file, ptr, "scene '", s.label, "' is listed twice (give one a \"label\")");
      spec.scenes.push_back(std::move(s));
    }
  }

  // ---- algorithms
  std::set<std::string> labels;
  {
    const json& v = root.has("algorithms") ? root.raw("algorithms") : json();
    if (!v.is_array() || v.empty()) root.fail("'algorithms' must be a non-empty array");
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string ptr = "/algorithms/" + std::to_string(i);
      StudyAlgorithm a;
      a.where = ptr;
      if (v[i].is_string()) {
        a.name = v[i].get<std::string>();
      } else {
        JsonNode n(v[i], ptr, file);
        a.name = n.string("algorithm");
        a.label = n.string("label", "");
        a.mapSize = optionalSize(n, "map_size");
        if (n.has("scenes")) {
          const json& sv = n.raw("scenes");
          if (!sv.is_array() || sv.empty()) n.failAt("scenes", "expected a non-empty array of scene labels");
          for (std::size_t k = 0; k < sv.size(); ++k) {
            const std::string sp = n.path("scenes") + "/" + std::to_string(k);
            if (!sv[k].is_string()) fileError(file, sp, "expected a scene label");
            const std::string label = sv[k].get<std::string>();
            if (std::none_of(spec.scenes.begin(), spec.scenes.end(), [&](const StudyScene& x) { return x.label == label; }))
              fileError(file, sp, "no scene '", label, "' in this study");
            a.scenes.push_back(label);
          }
        }
        if (n.has("params")) {
          JsonNode p = n.child("params");
          for (auto it = n.raw("params").begin(); it != n.raw("params").end(); ++it)
            a.params.emplace_back(it.key(), paramString(it.value(), file, p.path(it.key())));
          // (every key is validated below by the algorithm itself)
        }
        n.finish({});
      }
      try {
        a.name = findAlgorithm(a.name).name;  // aliases resolve to the canonical name
      } catch (const InputError& e) {
        fileError(file, v[i].is_string() ? ptr : ptr + "/algorithm", e.problem());
      }
      if (a.label.empty()) a.label = a.name;
      const bool safe = std::all_of(a.label.begin(), a.label.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
               c == '+' || c == '@';
      });
      if (!safe || a.label == "truth")
        fileError(file, ptr, "label '", a.label,
                  "' must be letters, digits, '_', '-', '+' or '@' (it names folders), and not 'truth'");
      if (!labels.insert(a.label).second)
        fileError(file, ptr, "label '", a.label, "' is used twice (give each configuration its own \"label\")");
      validateAlgorithm(a.name, a.params, file, ptr, ptr + "/params");
      spec.algorithms.push_back(std::move(a));
    }
  }

  // ---- truth
  if (root.has("truth")) {
    JsonNode n = root.child("truth");
    spec.truth.algorithm = n.choice("algorithm", {"reference", "afsm", "analytic"}, std::string("reference"));
    if (spec.truth.algorithm != "analytic") {
      spec.truth.samples = static_cast<int>(n.integer("samples", 1, 4096, 256));
      if (!isSupportedSampleCount(spec.truth.samples))
        n.failAt("samples", "must be 1, 16, 64, 128, 256, 1024 or 4096, got ", spec.truth.samples);
    }
    if (n.has("params")) {
      JsonNode p = n.child("params");
      for (auto it = n.raw("params").begin(); it != n.raw("params").end(); ++it) {
        if (it.key() == "samples") fileError(file, p.path("samples"), "give the truth's samples as /truth/samples");
        spec.truth.params.emplace_back(it.key(), paramString(it.value(), file, p.path(it.key())));
      }
    }
    n.finish();
    auto params = spec.truth.params;
    if (spec.truth.algorithm != "analytic") params.emplace_back("samples", std::to_string(spec.truth.samples));
    validateAlgorithm(spec.truth.algorithm, params, file, "/truth", "/truth/params");
  }

  // ---- settings
  if (root.has("settings")) {
    JsonNode n = root.child("settings");
    StudySettings& s = spec.settings;
    // tile_size is every pass's tile (as the tile_size axis and --tile-size are);
    // light_tile_size then sets the light passes' alone.
    if (n.has("tile_size")) s.tileSize = s.lightTileSize = static_cast<int>(n.integer("tile_size", 4, 256));
    if (const auto t = optionalSize(n, "light_tile_size")) {  // N or [width, height]
      if (std::min(t->x, t->y) < 4 || std::max(t->x, t->y) > 256)
        n.failAt("light_tile_size", "tile sizes must be in [4, 256], got ", t->x, "x", t->y);
      s.lightTileSize = t->x;
      s.lightTileHeight = t->y == t->x ? 0 : t->y;
    }
    s.threads = static_cast<int>(n.integer("threads", 0, 4096, 0));
    const std::string cull = n.choice("cull", {"none", "back", "front"}, std::string("none"));
    s.cull = cull == "back" ? CullMode::Back : cull == "front" ? CullMode::Front : CullMode::None;
    s.seed = static_cast<std::uint64_t>(n.integer("seed", 0, 4294967295LL, 0));
    s.resolution = optionalSize(n, "resolution");
    s.mapSize = optionalSize(n, "map_size");
    s.repeat = static_cast<int>(n.integer("repeat", 1, 1000, 1));
    s.aovs = n.boolean("aovs", true);
    s.texelFootprint = n.boolean("texel_footprint", false);
    s.overlap = n.boolean("overlap", false);
    s.rasterStats = n.boolean("raster_stats", false);
    s.overlapSamples = static_cast<int>(n.integer("overlap_samples", 1, 4096, 16));
    if (!isSupportedSampleCount(s.overlapSamples))
      n.failAt("overlap_samples", "must be 1, 16, 64, 128, 256, 1024 or 4096, got ", s.overlapSamples);
    s.artifactThreshold = static_cast<float>(n.number("artifact_threshold", 0.1));
    if (!(s.artifactThreshold > 0.0f && s.artifactThreshold < 1.0f))
      n.failAt("artifact_threshold", "must be in (0, 1), got ", s.artifactThreshold);
    s.artifactMinPixels = static_cast<int>(n.integer("artifact_min_pixels", 1, 1000000, 4));
    n.finish();
  }
  if (root.has("repeat")) root.fail("'repeat' belongs in /settings");

  // ---- frames
  if (root.has("frames")) {
    const json& v = root.raw("frames");
    const std::string ptr = "/frames";
    FrameSelection& f = spec.frames;
    auto frameAt = [&](const json& e, const std::string& p) {
      if (!e.is_number_integer() || e.get<long long>() < 0 || e.get<long long>() > 1000000)
        fileError(file, p, "expected a frame number >= 0");
      return static_cast<int>(e.get<long long>());
    };
    if (v.is_string()) {
      if (v.get<std::string>() != "all") fileError(file, ptr, "expected \"all\", a frame, a list or {first, last, step}");
      f.all = true;
      f.list.clear();
    } else if (v.is_number()) {
      f.list = {frameAt(v, ptr)};
    } else if (v.is_array()) {
      if (v.empty()) fileError(file, ptr, "expected at least one frame");
      f.list.clear();
      for (std::size_t i = 0; i < v.size(); ++i) f.list.push_back(frameAt(v[i], ptr + "/" + std::to_string(i)));
    } else {
      JsonNode n(v, ptr, file);
      const int first = static_cast<int>(n.integer("first", 0, 1000000));
      const int last = static_cast<int>(n.integer("last", 0, 1000000));
      const int step = static_cast<int>(n.integer("step", 1, 1000000, 1));
      if (last < first) n.failAt("last", "must be >= first");
      n.finish();
      f.list.clear();
      for (int k = first; k <= last; k += step) f.list.push_back(k);
    }
    std::sort(f.list.begin(), f.list.end());
    if (std::adjacent_find(f.list.begin(), f.list.end()) != f.list.end()) fileError(file, ptr, "a frame is listed twice");
  }

  // ---- sweep
  std::set<std::string> axisNames;
  if (root.has("sweep")) {
    const json& v = root.raw("sweep");
    if (!v.is_array()) root.failAt("sweep", "expected an array of {axis, values}");
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string ptr = "/sweep/" + std::to_string(i);
      JsonNode n(v[i], ptr, file);
      SweepAxis a;
      a.where = ptr;
      a.axis = n.string("axis");
      const json& values = n.has("values") ? n.raw("values") : json();
      if (!values.is_array() || values.empty()) n.failAt("values", "expected a non-empty array");
      n.finish();
      if (!axisNames.insert(a.axis).second) fileError(file, ptr + "/axis", "axis '", a.axis, "' is swept twice");
      for (std::size_t k = 0; k < values.size(); ++k) {
        const json& x = values[k];
        const std::string vp = ptr + "/values/" + std::to_string(k);
        if (a.axis == "tile_size") {
          auto inRange = [](const json& e) {
            return e.is_number_integer() && e.get<long long>() >= 4 && e.get<long long>() <= 256;
          };
          if (!(inRange(x) || (x.is_array() && x.size() == 2 && inRange(x[0]) && inRange(x[1]))))
            fileError(file, vp, "tile sizes must be integers in [4, 256] or [width, height] pairs of them");
        } else if (a.axis == "threads") {
          if (!x.is_number_integer() || x.get<long long>() < 0) fileError(file, vp, "threads must be integers >= 0");
        } else if (a.axis == "resolution" || a.axis == "map_size") {
          (void)readSize(x, file, vp);
        } else if (a.axis == "truth_samples" || a.axis == "light_samples") {
          if (spec.truth.algorithm == "analytic")
            fileError(file, ptr + "/axis", a.axis, " needs a sampled truth (reference or afsm)");
          if (!x.is_number_integer() || !isSupportedSampleCount(static_cast<int>(x.get<long long>())))
            fileError(file, vp, "must be 1, 16, 64, 128, 256, 1024 or 4096");
          if (a.axis == "light_samples")
            for (const StudyAlgorithm& alg : spec.algorithms) {
              if (!std::any_of(findAlgorithm(alg.name).params.begin(), findAlgorithm(alg.name).params.end(),
                               [](const ParamSpec& ps) { return ps.key == "samples"; }))
                continue;
              auto params = alg.params;
              std::erase_if(params, [](const auto& kv) { return kv.first == "samples"; });
              params.emplace_back("samples", paramString(x, file, vp));
              try {
                (void)makeAlgorithm(alg.name, params);
              } catch (const InputError& e) {
                fileError(file, vp, alg.label, ": ", e.problem());
              }
            }
        } else if (a.isParameter()) {
          const std::string label = a.axis.substr(0, a.axis.find('.')), key = a.axis.substr(a.axis.find('.') + 1);
          int applies = 0;
          for (const StudyAlgorithm& alg : spec.algorithms) {
            if (label != "*" && alg.label != label) continue;
            const AlgorithmInfo& info = findAlgorithm(alg.name);
            const bool has = std::any_of(info.params.begin(), info.params.end(),
                                         [&](const ParamSpec& p) { return p.key == key; });
            if (!has) {
              if (label != "*")
                fileError(file, ptr + "/axis", "'", alg.name, "' (label ", label, ") has no parameter '", key, "'");
              continue;
            }
            ++applies;
            auto params = alg.params;
            std::erase_if(params, [&](const auto& kv) { return kv.first == key; });
            params.emplace_back(key, paramString(x, file, vp));
            try {
              (void)makeAlgorithm(alg.name, params);
            } catch (const InputError& e) {
              fileError(file, vp, e.problem());
            }
          }
          if (applies == 0)
            fileError(file, ptr + "/axis",
                      label == "*" ? "no algorithm has parameter '" + key + "'" : "no algorithm labelled '" + label + "'");
        } else {
          fileError(file, ptr + "/axis", "unknown axis '", a.axis,
                    "' (tile_size, threads, resolution, map_size, truth_samples, light_samples, <label>.<parameter> or "
                    "*.<parameter>)");
        }
        if (std::find(a.values.begin(), a.values.end(), x) != a.values.end())
          fileError(file, vp, "repeats the value ", x.dump(), " (each value of an axis is one set of cells)");
        a.values.push_back(x);
      }
      spec.sweep.push_back(std::move(a));
    }
  }

  std::set<std::string> sceneLabels;
  for (const StudyScene& s : spec.scenes) sceneLabels.insert(s.label);

  // ---- claims
  if (root.has("claims")) {
    const json& v = root.raw("claims");
    if (!v.is_array()) root.failAt("claims", "expected an array");
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string ptr = "/claims/" + std::to_string(i);
      JsonNode n(v[i], ptr, file);
      Claim c;
      c.where = ptr;
      c.text = n.string("text");
      c.kind = n.choice("kind", {"compare", "threshold"}, std::string("compare"));
      c.metric = n.string("metric");
      checkMetric(c.metric, file, n.path("metric"));
      c.better = n.choice("better", {"lower", "higher"}, std::string("lower"));
      if (!n.has("subject")) n.fail("missing required key 'subject'");
      c.subject = readSelector(n.raw("subject"), file, n.path("subject"), labels, axisNames);
      if (c.kind == "compare") {
        const json& o = n.has("others") ? n.raw("others") : json();
        if (!o.is_array() || o.empty()) n.failAt("others", "a compare claim needs a non-empty array of others");
        for (std::size_t k = 0; k < o.size(); ++k)
          c.others.push_back(readSelector(o[k], file, n.path("others") + "/" + std::to_string(k), labels, axisNames));
        c.factor = n.positive("factor", 1.0);
      } else {
        c.value = n.number("value");
      }
      c.scenes = readSceneLabels(n, "scenes", sceneLabels);
      n.finish();
      spec.claims.push_back(std::move(c));
    }
  }

  // ---- tables
  if (root.has("tables")) {
    const json& v = root.raw("tables");
    if (!v.is_array()) root.failAt("tables", "expected an array");
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string ptr = "/tables/" + std::to_string(i);
      JsonNode n(v[i], ptr, file);
      StudyTable t;
      t.where = ptr;
      t.id = n.string("id", "table" + std::to_string(i + 1));
      t.title = n.string("title", t.id);
      const json& rows = n.has("rows") ? n.raw("rows") : json();
      if (!rows.is_array() || rows.empty()) n.failAt("rows", "expected a non-empty array of {label, cells}");
      std::set<std::string> rowLabels;
      for (std::size_t k = 0; k < rows.size(); ++k) {
        const std::string rp = n.path("rows") + "/" + std::to_string(k);
        JsonNode r(rows[k], rp, file);
        const std::string label = r.string("label");
        if (!rowLabels.insert(label).second) r.failAt("label", "row '", label, "' is listed twice");
        if (!r.has("cells")) r.fail("missing required key 'cells'");
        t.rows.emplace_back(label, readSelector(r.raw("cells"), file, r.path("cells"), labels, axisNames));
        r.finish();
      }
      t.scenes = readSceneLabels(n, "scenes", sceneLabels);
      const json& metrics = n.has("metrics") ? n.raw("metrics") : json::array({"penumbra_rmse", "shadow_ms"});
      if (!metrics.is_array() || metrics.empty()) n.failAt("metrics", "expected a non-empty array of metric names");
      for (std::size_t k = 0; k < metrics.size(); ++k) {
        const std::string mp = n.path("metrics") + "/" + std::to_string(k);
        if (!metrics[k].is_string()) fileError(file, mp, "expected a metric name");
        checkMetric(metrics[k].get<std::string>(), file, mp);
        t.metrics.push_back(metrics[k].get<std::string>());
      }
      if (n.has("paper")) {
        JsonNode p = n.child("paper");
        t.paperLabel = p.string("label", "paper");
        const std::size_t columns = t.scenes.empty() ? spec.scenes.size() : t.scenes.size();
        if (p.has("values")) {
          const json& vals = p.raw("values");
          if (!vals.is_object()) p.failAt("values", "expected {row label: [one number or null per scene]}");
          for (auto it = vals.begin(); it != vals.end(); ++it) {
            const std::string vp = p.path("values") + "/" + it.key();
            if (!rowLabels.count(it.key())) fileError(file, vp, "no row labelled '", it.key(), "'");
            if (!it.value().is_array() || it.value().size() != columns)
              fileError(file, vp, "expected ", columns, " values (one per scene column), or null");
            std::vector<std::optional<double>> row;
            for (const json& x : it.value()) {
              if (x.is_null()) row.emplace_back();
              else if (x.is_number()) row.emplace_back(x.get<double>());
              else fileError(file, vp, "expected numbers or null");
            }
            t.paper[it.key()] = std::move(row);
          }
          (void)p.raw("values");
        }
        p.finish();
      }
      n.finish();
      spec.tables.push_back(std::move(t));
    }
  }

  // ---- plots
  if (root.has("plots")) {
    const json& v = root.raw("plots");
    if (!v.is_array()) root.failAt("plots", "expected an array");
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string ptr = "/plots/" + std::to_string(i);
      JsonNode n(v[i], ptr, file);
      StudyPlot p;
      p.where = ptr;
      p.id = n.string("id", "plot" + std::to_string(i + 1));
      p.title = n.string("title", p.id);
      p.x = n.string("x");
      if (!(p.x == "frame" || p.x == "triangles" || axisNames.count(p.x)))
        n.failAt("x", "expected a sweep axis of this study, 'frame' or 'triangles', got '", p.x, "'");
      p.y = n.string("y");
      checkMetric(p.y, file, n.path("y"));
      p.logX = n.boolean("log_x", false);
      p.logY = n.boolean("log_y", false);
      p.scenes = readSceneLabels(n, "scenes", sceneLabels);
      n.finish();
      spec.plots.push_back(std::move(p));
    }
  }
  root.finish();

  if (!(scale > 0.0 && scale <= 16.0)) optionError("scale", scale, "must be in (0, 16]");
  spec.settings.scale = scale;
  return spec;
}

StudySpec loadStudy(const std::filesystem::path& path, double scale) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) fileError(path.string(), "", "study file not found");
  std::ifstream in(path, std::ios::binary);
  if (!in) fileError(path.string(), "", "study file cannot be opened for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parseStudy(ss.str(), path, scale);
}

std::vector<BuiltinStudy> listBuiltinStudies() {
  std::vector<BuiltinStudy> out;
  const std::filesystem::path dir = PENUMBRA_STUDY_DIR;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".json") continue;
    BuiltinStudy b;
    b.name = e.path().stem().string();
    b.path = e.path();
    try {
      std::ifstream in(e.path());
      const json j = json::parse(in, nullptr, true, true);
      b.description = j.value("description", "");
    } catch (const std::exception&) {
      b.description = "(unreadable)";
    }
    out.push_back(std::move(b));
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  return out;
}

std::filesystem::path resolveStudyPath(const std::string& arg) {
  std::error_code ec;
  if (std::filesystem::is_regular_file(arg, ec)) return arg;
  for (const BuiltinStudy& b : listBuiltinStudies())
    if (b.name == arg) return b.path;
  std::string names;
  for (const BuiltinStudy& b : listBuiltinStudies()) names += (names.empty() ? "" : ", ") + b.name;
  fileError(arg, "", "no such study file, and no built-in study of that name (built-in: ", names, ")");
}

}  // namespace penumbra
