#include "penumbra/app/cli.h"

#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "penumbra/study/bands.h"
#include "penumbra/study/cluster.h"
#include "penumbra/study/compare.h"
#include "penumbra/study/run.h"
#include "penumbra/study/runner.h"
#include "penumbra/study/spec.h"
#include "penumbra/study/outputs.h"
#include "penumbra/scenes/builtin.h"
#include "penumbra/core/error.h"
#include "penumbra/core/files.h"
#include "penumbra/core/interrupt.h"
#include "penumbra/core/memory.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/registry.h"
#include "penumbra/core/version.h"

namespace penumbra {

namespace {

std::string withCommas(std::uint64_t v) {
  const std::string digits = std::to_string(v);
  std::string out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out.push_back(',');
    out.push_back(digits[i]);
  }
  return out;
}

void printSceneSummary(const Scene& scene) {
  std::size_t tris = 0;
  for (const auto& o : scene.objects) tris += o.mesh->triangles.size();
  std::fprintf(stderr, "scene %s (%s): %zu object(s), %s triangles, %zu light(s), %d frame(s)\n", scene.name.c_str(),
               scene.path.string().c_str(), scene.objects.size(), withCommas(tris).c_str(), scene.lights.size(),
               scene.frameCount());
  for (const auto& m : scene.meshes)
    std::fprintf(stderr, "  mesh %s: %s vertices declared, %s used, %s triangles, %s zero-area dropped%s\n",
                 m.path.c_str(), withCommas(m.declaredVertices).c_str(), withCommas(m.vertices).c_str(),
                 withCommas(m.triangles).c_str(), withCommas(m.droppedDegenerate).c_str(),
                 m.hasNormals ? ", vertex normals" : ", face normals");
  // Not an error (the scene means something), but easy to miss in a study: for such
  // a light the map-based algorithms' error against the reference includes the
  // difference between a directional and a local light, not only their technique's.
  for (std::size_t i = 0; i < scene.lights.size(); ++i) {
    const Light& l = scene.lights[i];
    if (l.directional() || l.map.projection != ProjectionKind::Orthographic) continue;
    std::fprintf(stderr,
                 "  note: light %zu%s%s (%s) has an orthographic map: the map-based algorithms treat it as directional, "
                 "along its normal, while reference, afsm and bitmask sample the %s itself (docs/algorithms.md)\n",
                 i, l.name.empty() ? "" : " ", l.name.c_str(), l.typeName(), l.typeName());
  }
}

/// "WxH" or, with allowSquare, "N" (N x N) as a size; throws an option error otherwise.
/// (A camera image takes WxH only: "--resolution 640" read as 640 x 640 surprised users.)
std::optional<glm::ivec2> parseSize(const std::string& name, const std::string& text, bool allowSquare = true) {
  if (text.empty()) return std::nullopt;
  auto number = [&](const std::string& t) {
    int v = 0;
    std::size_t used = 0;
    try {
      v = std::stoi(t, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != t.size()) optionError(name, text, "expected WIDTHxHEIGHT or N, e.g. 1280x720 or 2048");
    return v;
  };
  const auto x = text.find('x');
  if (x == std::string::npos) {
    if (!allowSquare) optionError(name, text, "expected WIDTHxHEIGHT, e.g. 1280x720 (640x640 for a square image)");
    const int n = number(text);
    return glm::ivec2(n, n);
  }
  return glm::ivec2(number(text.substr(0, x)), number(text.substr(x + 1)));
}

/// A non-negative 64-bit integer, all digits (no sign, no spaces).
std::uint64_t parseSeed(const std::string& text) {
  std::uint64_t v = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || text[0] == '-' || text[0] == '+' || ec != std::errc() || ptr != end)
    optionError("seed", text, "must be an integer in [0, 18446744073709551615]");
  return v;
}

/// Runs fn, naming files by their final paths in its errors rather than by the
/// staging directory they were being written to.
template <typename Fn>
void writingInto(const OutputDirectory& out, Fn&& fn) {
  try {
    fn();
  } catch (const InputError& e) {
    if (e.kind() != InputError::Kind::File) throw;
    throw InputError::inFile(out.shownPath(e.file()).string(), e.where(), e.problem());
  }
}

/// stats.json's "memory": the limit, the estimate by part, and the peak measured
/// when the file is written (after the images were encoded: the run's peak).
nlohmann::json memoryJson(const MemoryEstimate& e, std::uint64_t limit) {
  nlohmann::json parts = nlohmann::json::object();
  for (const auto& [name, bytes] : e.parts) parts[name] = bytes;
  return {{"limit_bytes", limit}, {"estimate_bytes", e.total()}, {"estimate_parts_bytes", parts}};
}

/// Options shared by render and compare.
struct CommonArgs {
  std::string scene = kDefaultScene;
  std::vector<std::string> params;
  std::string out = "out";
  std::string tileSize, lightTileSize;  // empty: RenderOptions' per-pass defaults
  int threads = 0;
  std::string cull = "none";
  std::string seed = "0";
  std::string resolution, mapSize, maxMemory;
  bool quiet = false;

  [[nodiscard]] RenderOptions options() const {
    RenderOptions o;
    if (const auto tile = parseSize("tile_size", tileSize)) o.setAllTiles(tile->x, tile->y);
    if (const auto tile = parseSize("light_tile_size", lightTileSize)) o.setLightTile(tile->x, tile->y);
    o.threads = threads;
    o.seed = parseSeed(seed);
    o.cull = cull == "back" ? CullMode::Back : cull == "front" ? CullMode::Front : CullMode::None;
    o.resolution = parseSize("resolution", resolution, /*allowSquare=*/false);
    o.mapSize = parseSize("map_size", mapSize);
    if (!maxMemory.empty()) {
      const auto bytes = parseByteSize(maxMemory);
      if (!bytes) optionError("max_memory", maxMemory, "expected a size such as 8G, 512M, 1.5GiB or 60% (of memory)");
      o.maxMemory = *bytes;
    }
    validateRenderOptions(o);
    return o;
  }
};

/// The CLI's wording of a library error: option and parameter errors name the flag
/// the user typed. `algoFlag` is --algo (render) or --algos (compare).
std::string cliMessage(const InputError& e, const std::string& algoFlag) {
  switch (e.kind()) {
    case InputError::Kind::Option: {
      std::string flag = e.name() == "algorithm" ? algoFlag : "--" + e.name();
      std::replace(flag.begin(), flag.end(), '_', '-');
      return flag + (e.value().empty() ? "" : " " + e.value()) + ": " + e.problem();
    }
    case InputError::Kind::Parameter:
      return "--param " + e.name() + (e.value().empty() ? "" : "=" + e.value()) + ": " + e.problem();
    case InputError::Kind::File:
    case InputError::Kind::General: break;
  }
  return e.what();
}

void addCommon(CLI::App* cmd, CommonArgs& a) {
  cmd->add_option("scene", a.scene, "scene file, or the name of a built-in scene (see `penumbra scenes`)")
      ->capture_default_str();
  cmd->add_option("--out", a.out, "output directory")->capture_default_str();
  const std::string tileDefault = kDefaultViewTile == kDefaultLightTile
                                      ? std::to_string(kDefaultViewTile) + " for every pass"
                                      : std::to_string(kDefaultViewTile) + " for the camera pass, " +
                                            std::to_string(kDefaultLightTile) + " for light passes";
  cmd->add_option("--tile-size", a.tileSize,
                  "rasterizer tile of every pass, N (N x N) or WIDTHxHEIGHT in pixels, 4..256 each [default: " +
                      tileDefault + "]");
  cmd->add_option("--light-tile-size", a.lightTileSize,
                  "rasterizer tile of the light passes only, N or WIDTHxHEIGHT (overrides --tile-size for them) "
                  "[default: " + std::to_string(kDefaultLightTile) + "]");
  cmd->add_option("--threads", a.threads, "worker threads, 0 = all cores")->capture_default_str();
  cmd->add_option("--cull", a.cull, "face culling in every pass")
      ->check(CLI::IsMember({"none", "back", "front"}))
      ->capture_default_str();
  cmd->add_option("--seed", a.seed, "base seed for algorithms that sample, 0..2^64-1")->capture_default_str();
  cmd->add_option("--resolution", a.resolution, "camera image WIDTHxHEIGHT, overriding the scene file's");
  cmd->add_option("--map-size", a.mapSize, "every light's map resolution WIDTHxHEIGHT (or N), overriding the scene file's");
  cmd->add_option("--max-memory", a.maxMemory,
                  "refuse runs whose estimated peak memory exceeds this (8G, 512M, 60%); default " +
                      std::to_string(static_cast<int>(kDefaultMemoryFraction * 100)) + "% of memory (" +
                      formatBytes(defaultMemoryLimit()) + ")");
  cmd->add_flag("--quiet,-q", a.quiet, "print nothing but errors");
}

struct RenderArgs : CommonArgs {
  std::string algo = "hard";
  int frame = 0;
  bool aov = false;
  std::string shard;
  bool reproducible = false;
};

StudyShard parseShard(const std::string& text);

int cmdRender(const RenderArgs& a) {
  const auto tStart = std::chrono::steady_clock::now();
  const auto scenePath = resolveScenePath(a.scene);
  ConfiguredAlgorithm algo = makeAlgorithm(a.algo, splitParams(a.algo, a.params, /*allowBare=*/true));
  RenderOptions opt = a.options();  // validates every option
  opt.aovs = a.aov;
  const StudyShard shard = parseShard(a.shard);
  const Scene scene = loadScene(scenePath, SceneLoadOptions{memoryLimit(opt), {}});
  const double loadMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tStart).count();
  if (a.frame < 0 || a.frame >= scene.frameCount())
    inputError("--frame ", a.frame, ": out of range; ", scene.path.string(), " has ", scene.frameCount(),
               " frame(s), 0..", scene.frameCount() - 1);
  const Scene probe = sceneForRun(scene, a.frame, opt);  // the overrides fit this scene
  nlohmann::json extra = {{"command", "render"}};
  if (!a.shard.empty()) {
    const glm::ivec2 rows = shardRows(probe.camera.height, shard.index, shard.count);
    opt.rows = rows;
    extra["shard"] = {{"index", shard.index}, {"count", shard.count}, {"rows", {rows.x, rows.y}}};
  }
  FrameRenderer renderer(opt);
  if (!a.quiet) printSceneSummary(scene);
  // Refuse before allocating what the machine cannot hold.
  const MemoryEstimate memory = estimateRunMemory(scene, opt, {algo.algorithm.get()});
  checkMemoryLimit(memory, memoryLimit(opt));
  // Everything is validated: stage the run beside --out and swap it in at the end.
  OutputDirectory out(a.out);
  (void)runRender(renderer, scene, a.frame, *algo.algorithm, 1, a.quiet ? "" : algo.info->name);
  const FrameOutput& f = renderer.last();
  const double wallMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tStart).count();
  extra["timings_ms"] = {{"wall_including_io", wallMs}, {"scene_load", loadMs}};
  extra["memory"] = memoryJson(memory, memoryLimit(opt));
  std::vector<std::string> written;
  writingInto(out, [&] {
    written = writeRenderDirectory(out.staging(), f, scene, algo, opt, renderer.threads(), extra, a.reproducible);
    out.commit();
  });
  if (!a.quiet) {
    const auto& t = f.timings;
    std::fprintf(stderr,
                 "rendered %dx%d frame %d with %s, %d thread(s), tile %dx%d (lights %dx%d): view %.1f ms, lights %.1f ms, "
                 "maps and set-up %.1f ms, shadow %.1f ms, shade %.1f ms, total %.1f ms (scene loaded in %.0f ms)\n",
                 f.view.width, f.view.height, f.frame, algo.info->name.c_str(), renderer.threads(),
                 opt.cameraRaster().tileWidth(), opt.cameraRaster().tileRows(), opt.lightRaster().tileWidth(),
                 opt.lightRaster().tileRows(), t.viewRaster, t.lightRaster, t.mapBuild, t.shadow, t.shade, t.total,
                 loadMs);
    // (the files written: --aov writes aovs.exr only for an algorithm that has AOVs)
    std::string names;
    for (const std::string& n : written) names += (names.empty() ? "" : ", ") + n;
    std::fprintf(stderr, "wrote %s/{%s}\n", a.out.c_str(), names.c_str());
  }
  return 0;
}

struct CompareCliArgs : CommonArgs {
  std::string algos;
  std::string reference = "reference";
  int referenceSamples = 256;
  bool referenceSamplesGiven = false;
  std::string frames;
};

/// compare's estimate: one FrameRenderer rendering the truth and every entry (each
/// algorithm instance keeping its buffers), plus what runCompare keeps besides:
/// the truth's visibility and masks, every entry's previous frame, and the contact
/// sheet's cells and canvas.
MemoryEstimate estimateCompareMemory(const CompareSetup& s) {
  const StudySpec& spec = *s.spec;
  std::vector<ConfiguredAlgorithm> owned;
  owned.push_back(makeAlgorithm(spec.truth.algorithm, s.plan.truths.at(0).params));
  for (const StudyAlgorithm& a : spec.algorithms) owned.push_back(makeAlgorithm(a.name, a.params));
  std::vector<const ShadowAlgorithm*> algos;
  for (const ConfiguredAlgorithm& c : owned) algos.push_back(c.algorithm.get());
  const Scene& scene = s.scene();
  MemoryEstimate m = estimateRunMemory(scene, s.request.options, algos);
  const auto& o = s.request.options;
  const std::uint64_t px = static_cast<std::uint64_t>(o.resolution ? o.resolution->x : scene.camera.width) *
                           static_cast<std::uint64_t>(o.resolution ? o.resolution->y : scene.camera.height);
  const std::uint64_t lights = scene.lights.size(), entries = spec.algorithms.size();
  std::uint64_t maskWords = 0;
  for (const ShadowAlgorithm* a : algos) {
    MemoryEstimateContext ctx;
    ctx.viewWidth = 1;
    ctx.viewHeight = 1;
    maskWords = std::max(maskWords, a->estimateMemory(ctx).maskWords);
  }
  // Truth visibility and masks, previous frames (4 B per light and entry), coverage;
  // sheet cells (an 8-bit image and two float RGB images per row) and the canvas.
  m.add("comparison", px * (4 * lights + 8 * maskWords * lights + 4 * lights * (entries + 1) + 1 +
                            (entries + 1) * (3 + 24 + 36)));
  return m;
}

int cmdCompare(const CompareCliArgs& a) {
  CompareRequest req;
  req.scenePath = resolveScenePath(a.scene);
  req.algos = a.algos;
  req.reference = a.reference;
  req.referenceSamples = a.referenceSamples;
  req.referenceSamplesGiven = a.referenceSamplesGiven;
  req.params = a.params;
  req.frames = a.frames;
  req.out = a.out;
  req.options = a.options();
  req.quiet = a.quiet;
  CompareSetup setup = prepareCompare(req);  // validates everything before any output
  if (!a.quiet) printSceneSummary(setup.scene());
  checkMemoryLimit(estimateCompareMemory(setup), memoryLimit(req.options));
  // Stage the whole comparison beside --out and swap it in when the last file landed.
  OutputDirectory out(req.out);
  setup.request.out = out.staging();
  writingInto(out, [&] {
    runCompare(setup);
    out.commit();
  });
  if (!a.quiet)
    std::fprintf(stderr, "wrote %s/{metrics.csv, metrics.json, footprint_histogram.csv, sheet.png, truth/, <algorithm>/}\n",
                 a.out.c_str());
  return 0;
}

struct StudyCliArgs {
  std::string study;
  std::string out;
  double scale = 1.0;
  bool dryRun = false, noReport = false, list = false, quiet = false, reuseOnly = false;
  std::string shard, stage = "all", executor = "local", slurmArgs;
  int shards = 4;
  bool noSubmit = false;
};

/// "I/N" with 0 <= I < N.
StudyShard parseShard(const std::string& text) {
  StudyShard s;
  if (text.empty()) return s;
  const auto slash = text.find('/');
  try {
    std::size_t a = 0, b = 0;
    if (slash == std::string::npos) throw std::invalid_argument(text);
    s.index = std::stoi(text.substr(0, slash), &a);
    s.count = std::stoi(text.substr(slash + 1), &b);
    if (a != slash || b != text.size() - slash - 1) throw std::invalid_argument(text);
  } catch (const std::exception&) {
    optionError("shard", text, "expected I/N, e.g. 0/4 (0 <= I < N)");
  }
  if (s.count < 1 || s.index < 0 || s.index >= s.count) optionError("shard", text, "expected 0 <= I < N and N >= 1");
  return s;
}

int cmdStudy(const StudyCliArgs& a) {
  if (a.list) {
    std::printf("built-in studies:\n");
    for (const BuiltinStudy& b : listBuiltinStudies()) std::printf("  %-10s %s\n", b.name.c_str(), b.description.c_str());
    return 0;
  }
  if (a.study.empty()) inputError("study: give a study file or a built-in study's name (penumbra study --list)");
  const std::filesystem::path studyPath = resolveStudyPath(a.study);
  const StudySpec spec = loadStudy(studyPath, a.scale);
  const std::filesystem::path out = a.out.empty() ? std::filesystem::path("out") / ("study_" + spec.name) : std::filesystem::path(a.out);
  StudyRunOptions opt;
  opt.dryRun = a.dryRun;
  opt.quiet = a.quiet;
  opt.report = !a.noReport;
  opt.reuseOnly = a.reuseOnly;
  opt.shard = parseShard(a.shard);
  opt.stage = a.stage == "truths" ? StudyStage::Truths : a.stage == "cells" ? StudyStage::Cells : StudyStage::All;
  if (a.executor == "slurm") {
    if (opt.shard.sharded() || opt.stage != StudyStage::All || a.reuseOnly || a.dryRun)
      inputError("--executor slurm plans the shards itself: drop --shard, --stage, --reuse-only and --dry-run");
    const StudyPlan plan = planStudy(spec);  // every input problem before anything is written or submitted
    claimStudyDirectory(out, true);
    SlurmRequest req;
    req.study = studyPath;
    req.out = out;
    req.scale = a.scale;
    req.shards = a.shards;
    req.sbatchArgs = a.slurmArgs;
    req.submit = !a.noSubmit;
    const SlurmJobs jobs = submitSlurm(plan, req);
    std::fprintf(stderr, "study %s: %zu cells, %zu truths; wrote %s/{truths,cells,report}.sbatch\n", spec.name.c_str(),
                 plan.cells.size(), plan.truths.size(), jobs.dir.string().c_str());
    if (!jobs.jobIds.empty())
      std::printf("submitted jobs: truths %s, cells %s (after truths), report %s (after cells)\n",
                  jobs.jobIds[0].c_str(), jobs.jobIds[1].c_str(), jobs.jobIds[2].c_str());
    else
      std::printf("not submitted; run: sbatch %s/truths.sbatch, then cells.sbatch and report.sbatch with "
                  "--dependency=afterok:<previous job>\n", jobs.dir.string().c_str());
    return 0;
  }
  const StudySummary s = runStudy(spec, out, opt);
  if (!a.quiet && !a.dryRun && (opt.shard.sharded() || opt.stage != StudyStage::All)) {
    std::fprintf(stderr, "study %s shard %d/%d (%s): %zu cells (%zu reused, %zu computed), %zu truths computed; wall %.1f s\n",
                 spec.name.c_str(), opt.shard.index, opt.shard.count, a.stage.c_str(), s.cellsReused + s.cellsComputed,
                 s.cellsReused, s.cellsComputed, s.truthsComputed, s.totalSeconds);
    return 0;
  }
  if (!a.quiet && !a.dryRun) {
    std::fprintf(stderr,
                 "study %s: %zu cells (%zu reused, %zu computed), %zu truths (%zu reused, %zu computed); wall %.1f s: "
                 "renders %.1f s, metrics %.1f s, plots %.1f s, the runner's own overhead %.1f s (%.1f%% of renders)\n",
                 spec.name.c_str(), s.cells, s.cellsReused, s.cellsComputed, s.truths, s.truthsReused, s.truthsComputed,
                 s.totalSeconds, s.renderSeconds, s.metricSeconds, s.plotSeconds, s.overheadSeconds(),
                 s.renderSeconds > 0 ? 100.0 * s.overheadSeconds() / s.renderSeconds : 0.0);
    std::fprintf(stderr,
                 "  overhead: the cache's reads and writes %.1f s, results files %.1f s, report images %.1f s, "
                 "other %.1f s\n",
                 s.storeSeconds, s.resultsSeconds, s.reportImageSeconds,
                 s.overheadSeconds() - s.storeSeconds - s.resultsSeconds - s.reportImageSeconds);
    std::fprintf(stderr, "wrote %s and %s\n", s.results.string().c_str(),
                 s.report.empty() ? "(no report)" : s.report.string().c_str());
  }
  if (!a.dryRun && !s.report.empty()) std::printf("%s\n", std::filesystem::absolute(s.report).string().c_str());
  return 0;
}

int cmdScenes() {
  std::printf("built-in scenes (%s):\n", builtinSceneDir().string().c_str());
  for (const auto& s : listBuiltinScenes()) std::printf("  %-18s %s\n", s.name.c_str(), s.description.c_str());
  std::printf("mesh directory for ${MESHES}: %s\n", meshDir().string().c_str());
  return 0;
}

int cmdAlgos(bool markdown) {
  if (markdown) {
    std::fputs(algorithmParameterMarkdown().c_str(), stdout);
    return 0;
  }
  for (const auto& a : algorithmRegistry()) {
    std::printf("%s: %s\n", a.name.c_str(), a.summary.c_str());
    for (const auto& alias : a.aliases) std::printf("  alias: %s (the same algorithm)\n", alias.c_str());
    std::printf("  reference: %s\n", a.reference.c_str());
    std::printf("  lights: %s\n", lightTypesText(a.lights).c_str());
    for (const auto& p : a.params) {
      std::string type = p.type == ParamType::Float ? "float" : p.type == ParamType::Int ? "int"
                         : p.type == ParamType::Bool ? "bool" : "";
      if (p.type == ParamType::Choice)
        for (const auto& c : p.choices) type += (type.empty() ? "" : "|") + c;
      std::printf("  --param %s.%s=<%s>  default %s%s%s\n      %s\n", a.name.c_str(), p.key.c_str(), type.c_str(),
                  p.defaultValue.c_str(), p.unit.empty() ? "" : " ", p.unit.c_str(), p.help.c_str());
    }
  }
  return 0;
}

}  // namespace

int runCli(int argc, char** argv) {
  CLI::App app{"penumbra: a CPU workbench for soft-shadow research.\n"
               "Renders scenes with a tile-based software rasterizer and measures shadow algorithms."};
  app.set_version_flag("--version", std::string("penumbra ") + penumbraVersion() + " (" + gitRevision() + ")");
  app.require_subcommand(1);
  app.footer("Exit codes: 0 success, 2 bad input (or a failed write), 1 internal error, 130/143 interrupted by "
             "SIGINT/SIGTERM. Docs: docs/cli.md");

  RenderArgs ra;
  CLI::App* render = app.add_subcommand("render", "render one frame of a scene with one shadow algorithm");
  addCommon(render, ra);
  render->add_option("--algo", ra.algo, "shadow algorithm (see `penumbra algos`)")->capture_default_str();
  render->add_option("--param", ra.params, "algorithm parameter key=value (or algo.key=value); repeatable, once per parameter");
  render->add_option("--frame", ra.frame, "animation frame to render, 0-based")->capture_default_str();
  render->add_flag("--aov", ra.aov, "also write the algorithm's intermediate buffers (aovs.exr, one layer per buffer)");
  render->add_option("--shard", ra.shard, "compute the shadows of band I of N (rows; 0 <= I < N) only; "
                                          "`penumbra merge` assembles the bands (docs/cluster.md)");
  render->add_flag("--reproducible", ra.reproducible,
                   "leave timings and measured memory out of stats.json, so that every output file is "
                   "byte-identical across identical runs (images always are)");

  std::string mergeOut = "out";
  std::vector<std::string> mergeDirs;
  CLI::App* merge = app.add_subcommand("merge", "assemble the band folders of a sharded render into one render folder");
  merge->add_option("bands", mergeDirs, "the band folders (render --shard I/N), in any order")->required();
  merge->add_option("--out", mergeOut, "output directory")->capture_default_str();

  CompareCliArgs ca;
  ca.algos = "hard";
  CLI::App* compare = app.add_subcommand(
      "compare", "render algorithms and a ground truth, and measure their errors (metrics.csv, sheet.png)");
  addCommon(compare, ca);
  compare->add_option("--algos", ca.algos,
                      "comma-separated algorithms; name@tag makes a variant with its own --param name@tag.key=value")
      ->capture_default_str();
  compare->add_option("--reference", ca.reference,
                      "ground truth: reference (Embree rays), afsm (alias-free shadow maps; with "
                      "--reference-samples 1 the exact hard shadow) or analytic (exact)")
      ->check(CLI::IsMember({"reference", "afsm", "analytic"}))
      ->capture_default_str();
  compare->add_option("--reference-samples", ca.referenceSamples,
                      "light samples of the ground truth (reference or afsm): 1, 16, 64, 128, 256, 1024 or 4096")
      ->capture_default_str();
  compare->add_option("--param", ca.params,
                      "algo.key=value for an entry of --algos, or truth.key=value for the ground truth; repeatable, once per "
                      "parameter");
  compare->add_option("--frames", ca.frames, "frame range A:B (inclusive) or one frame F; default 0");

  StudyCliArgs sa;
  CLI::App* study = app.add_subcommand(
      "study", "run a study (scenes x algorithms x sweeps x frames), cached and resumable, into results and a report");
  study->add_option("study", sa.study, "study file, or the name of a built-in study (--list)");
  study->add_option("--out", sa.out, "output directory (default out/study_<name>); rerunning reuses its cells");
  study->add_option("--scale", sa.scale, "multiply every camera resolution and map size (quick runs), (0, 16]")
      ->capture_default_str();
  study->add_flag("--dry-run", sa.dryRun, "list the cells, mark those already in --out, estimate the time; run nothing");
  study->add_flag("--no-report", sa.noReport, "write results.csv/json but not report/");
  study->add_flag("--list", sa.list, "list the built-in studies");
  study->add_flag("--quiet,-q", sa.quiet, "print nothing but errors (and the report's path)");
  study->add_option("--shard", sa.shard, "run only shard I of N (0 <= I < N), balanced by estimated cost; "
                                         "writes the cells, not the results (docs/cluster.md)");
  study->add_option("--stage", sa.stage, "with --shard: all (truths with their cells), truths, or cells")
      ->check(CLI::IsMember({"all", "truths", "cells"}))
      ->capture_default_str();
  study->add_flag("--reuse-only", sa.reuseOnly, "compute nothing: aggregate the stored cells into results and the "
                                                "report, or fail naming how many are missing");
  study->add_option("--executor", sa.executor, "local, or slurm: write sbatch job arrays for the stages and submit them")
      ->check(CLI::IsMember({"local", "slurm"}))
      ->capture_default_str();
  study->add_option("--shards", sa.shards, "slurm: tasks per job array")->capture_default_str();
  study->add_option("--slurm-args", sa.slurmArgs, "slurm: extra sbatch arguments for every job, e.g. \"--partition=gpu --time=2:00:00\"");
  study->add_flag("--no-submit", sa.noSubmit, "slurm: write the scripts only");

  CLI::App* scenes = app.add_subcommand("scenes", "list the built-in scenes");
  CLI::App* algos = app.add_subcommand("algos", "list the shadow algorithms and their parameters");
  bool markdown = false;
  algos->add_flag("--markdown", markdown, "print the parameter tables as Markdown (docs/algorithms.md)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "penumbra: %s (see penumbra --help)\n", e.what());
    return 2;
  }

  // SIGINT/SIGTERM stop the run at the next safe point (core/interrupt.h). A file
  // size limit (ulimit -f) makes writes fail with EFBIG, reported like a full disk,
  // instead of killing the process with SIGXFSZ.
  installInterruptHandlers();
  std::signal(SIGXFSZ, SIG_IGN);
  try {
    if (render->parsed()) return cmdRender(ra);
    if (compare->parsed()) {
      ca.referenceSamplesGiven = compare->get_option("--reference-samples")->count() > 0;
      return cmdCompare(ca);
    }
    if (study->parsed()) return cmdStudy(sa);
    if (merge->parsed()) {
      std::vector<std::filesystem::path> dirs(mergeDirs.begin(), mergeDirs.end());
      // Staged and swapped in whole, as a render's folder is (a refused merge leaves
      // nothing, and a finished one has the output marker).
      OutputDirectory out(mergeOut);
      writingInto(out, [&] {
        mergeRenderBands(dirs, out.staging());
        out.commit();
      });
      std::fprintf(stderr, "merged %zu bands into %s\n", dirs.size(), mergeOut.c_str());
      return 0;
    }
    if (scenes->parsed()) return cmdScenes();
    if (algos->parsed()) return cmdAlgos(markdown);
  } catch (const InputError& e) {
    std::fprintf(stderr, "penumbra: %s\n", cliMessage(e, compare->parsed() ? "--algos" : "--algo").c_str());
    return 2;
  } catch (const Interrupted& e) {
    // (A progress line on a terminal may be open: start a new line.)
    std::fprintf(stderr, "%spenumbra: %s; temporary files removed, no output replaced\n", ::isatty(2) ? "\n" : "",
                 e.what());
    return interruptExitCode(e.signal());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "penumbra: internal error: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace penumbra
