#include "penumbra/app/cli.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "penumbra/app/compare.h"
#include "penumbra/app/outputs.h"
#include "penumbra/scenes/builtin.h"
#include "penumbra/core/error.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/registry.h"
#include "version.h"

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
}

/// "WxH" or "N" (N x N) as a size; throws an option error otherwise.
std::optional<glm::ivec2> parseSize(const std::string& name, const std::string& text) {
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
    const int n = number(text);
    return glm::ivec2(n, n);
  }
  return glm::ivec2(number(text.substr(0, x)), number(text.substr(x + 1)));
}

/// Options shared by render and compare.
struct CommonArgs {
  std::string scene = kDefaultScene;
  std::vector<std::string> params;
  std::string out = "out";
  int tileSize = 32;
  int threads = 0;
  std::string cull = "none";
  std::uint64_t seed = 0;
  std::string resolution, mapSize;
  bool quiet = false;

  [[nodiscard]] RenderOptions options() const {
    RenderOptions o;
    o.tileSize = tileSize;
    o.threads = threads;
    o.seed = seed;
    o.cull = cull == "back" ? CullMode::Back : cull == "front" ? CullMode::Front : CullMode::None;
    o.resolution = parseSize("resolution", resolution);
    o.mapSize = parseSize("map_size", mapSize);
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
      return flag + " " + e.value() + ": " + e.problem();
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
  cmd->add_option("--tile-size", a.tileSize, "rasterizer tile size in pixels, 4..256")->capture_default_str();
  cmd->add_option("--threads", a.threads, "worker threads, 0 = all cores")->capture_default_str();
  cmd->add_option("--cull", a.cull, "face culling in every pass")
      ->check(CLI::IsMember({"none", "back", "front"}))
      ->capture_default_str();
  cmd->add_option("--seed", a.seed, "base seed for algorithms that sample")->capture_default_str();
  cmd->add_option("--resolution", a.resolution, "camera image WIDTHxHEIGHT, overriding the scene file's");
  cmd->add_option("--map-size", a.mapSize, "every light's map resolution WIDTHxHEIGHT (or N), overriding the scene file's");
  cmd->add_flag("--quiet,-q", a.quiet, "print nothing but errors");
}

struct RenderArgs : CommonArgs {
  std::string algo = "hard";
  int frame = 0;
};

int cmdRender(const RenderArgs& a) {
  const auto tStart = std::chrono::steady_clock::now();
  const auto scenePath = resolveScenePath(a.scene);
  ConfiguredAlgorithm algo = makeAlgorithm(a.algo, splitParams(a.algo, a.params, /*allowBare=*/true));
  const RenderOptions opt = a.options();  // validates every option
  FrameRenderer renderer(opt);
  const Scene scene = loadScene(scenePath);
  if (a.frame < 0 || a.frame >= scene.frameCount())
    inputError("--frame ", a.frame, ": out of range; ", scene.path.string(), " has ", scene.frameCount(),
               " frame(s), 0..", scene.frameCount() - 1);
  if (!a.quiet) printSceneSummary(scene);
  prepareOutputDir(a.out);
  const FrameOutput& f = renderer.render(scene, a.frame, *algo.algorithm, a.quiet ? "" : algo.info->name);
  const double wallMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tStart).count();
  writeRenderDirectory(a.out, f, scene, algo, opt, renderer.threads(),
                       {{"command", "render"}, {"timings_ms", {{"wall_including_io", wallMs}}}});
  if (!a.quiet) {
    const auto& t = f.timings;
    std::fprintf(stderr,
                 "rendered %dx%d frame %d with %s, %d thread(s), tile %d: view %.1f ms, lights %.1f ms, maps %.1f ms, "
                 "shadow %.1f ms, shade %.1f ms, total %.1f ms\n",
                 f.view.width, f.view.height, f.frame, algo.info->name.c_str(), renderer.threads(), opt.tileSize,
                 t.viewRaster, t.lightRaster, t.mapBuild, t.shadow, t.shade, t.total);
    std::fprintf(stderr, "wrote %s/{image.png, visibility.exr, position.exr, normal.exr, stats.json}\n", a.out.c_str());
  }
  return 0;
}

struct CompareCliArgs : CommonArgs {
  std::string algos;
  std::string reference = "reference";
  int referenceSamples = 256;
  std::string frames;
};

int cmdCompare(const CompareCliArgs& a) {
  CompareRequest req;
  req.scenePath = resolveScenePath(a.scene);
  req.algos = a.algos;
  req.reference = a.reference;
  req.referenceSamples = a.referenceSamples;
  req.params = a.params;
  req.frames = a.frames;
  req.out = a.out;
  req.options = a.options();
  req.quiet = a.quiet;
  CompareSetup setup = prepareCompare(req);  // validates everything before any output
  if (!a.quiet) printSceneSummary(setup.scene);
  runCompare(setup);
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
  app.set_version_flag("--version", std::string("penumbra ") + PENUMBRA_VERSION + " (" + PENUMBRA_GIT_REVISION + ")");
  app.require_subcommand(1);
  app.footer("Exit codes: 0 success, 2 bad input, 1 internal error. Docs: docs/cli.md");

  RenderArgs ra;
  CLI::App* render = app.add_subcommand("render", "render one frame of a scene with one shadow algorithm");
  addCommon(render, ra);
  render->add_option("--algo", ra.algo, "shadow algorithm (see `penumbra algos`)")->capture_default_str();
  render->add_option("--param", ra.params, "algorithm parameter key=value (or algo.key=value); repeatable");
  render->add_option("--frame", ra.frame, "animation frame to render, 0-based")->capture_default_str();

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
                      "light samples of the Embree ground truth: 1, 16, 64, 128, 256, 1024 or 4096")
      ->capture_default_str();
  compare->add_option("--param", ca.params,
                      "algo.key=value for an entry of --algos, or truth.key=value for the ground truth; repeatable");
  compare->add_option("--frames", ca.frames, "frame range A:B (inclusive) or one frame F; default 0");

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

  try {
    if (render->parsed()) return cmdRender(ra);
    if (compare->parsed()) return cmdCompare(ca);
    if (scenes->parsed()) return cmdScenes();
    if (algos->parsed()) return cmdAlgos(markdown);
  } catch (const InputError& e) {
    std::fprintf(stderr, "penumbra: %s\n", cliMessage(e, compare->parsed() ? "--algos" : "--algo").c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "penumbra: internal error: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace penumbra
