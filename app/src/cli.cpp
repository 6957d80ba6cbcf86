#include "penumbra/app/cli.h"

#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <locale>
#include <sstream>

#include "penumbra/app/outputs.h"
#include "penumbra/scenes/builtin.h"
#include "penumbra/scenes/error.h"
#include "penumbra/shadows/algorithm.h"
#include "penumbra/shadows/frame_renderer.h"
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

/// "--param key=value" or "--param algo.key=value" -> (key, value) for `algo`.
std::vector<std::pair<std::string, std::string>> parseParams(const std::string& algo,
                                                            const std::vector<std::string>& raw) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& p : raw) {
    const auto eq = p.find('=');
    if (eq == std::string::npos || eq == 0) inputError("--param ", p, ": expected key=value");
    std::string key = p.substr(0, eq);
    const std::string value = p.substr(eq + 1);
    if (const auto dot = key.find('.'); dot != std::string::npos) {
      if (key.substr(0, dot) != algo)
        inputError("--param ", p, ": names algorithm '", key.substr(0, dot), "' but --algo is '", algo, "'");
      key = key.substr(dot + 1);
    }
    out.emplace_back(key, value);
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
    std::fprintf(stderr,
                 "  mesh %s: %s vertices declared, %s used, %s triangles, %s zero-area dropped%s\n",
                 m.path.c_str(), withCommas(m.declaredVertices).c_str(), withCommas(m.vertices).c_str(),
                 withCommas(m.triangles).c_str(), withCommas(m.droppedDegenerate).c_str(),
                 m.hasNormals ? ", vertex normals" : ", face normals");
}

struct RenderArgs {
  std::string scene = kDefaultScene;
  std::string algo = "hard";
  std::vector<std::string> params;
  std::string out = "out";
  int tileSize = 32;
  int threads = 0;
  int frame = 0;
  std::string cull = "none";
  std::uint64_t seed = 0;
  bool quiet = false;
};

int cmdRender(const RenderArgs& a) {
  const auto tStart = std::chrono::steady_clock::now();
  const auto scenePath = resolveScenePath(a.scene);
  ConfiguredAlgorithm algo = makeAlgorithm(a.algo, parseParams(a.algo, a.params));
  RenderOptions opt;
  opt.tileSize = a.tileSize;
  opt.threads = a.threads;
  opt.seed = a.seed;
  opt.cull = a.cull == "back" ? CullMode::Back : a.cull == "front" ? CullMode::Front : CullMode::None;
  FrameRenderer renderer(opt);  // validates tile size and threads
  const Scene scene = loadScene(scenePath);
  if (a.frame < 0 || a.frame >= scene.frameCount())
    inputError("--frame ", a.frame, ": out of range; ", scene.path.string(), " has ", scene.frameCount(),
               " frame(s), 0..", scene.frameCount() - 1);
  if (!a.quiet) printSceneSummary(scene);
  prepareOutputDir(a.out);

  const FrameOutput& f = renderer.render(scene, a.frame, *algo.algorithm);
  const std::filesystem::path dir(a.out);
  std::vector<std::string> files = writeFrameImages(dir, f);

  nlohmann::json stats = frameStatsJson(f, RasterConfig{opt.tileSize, opt.cull, false}, renderer.threads());
  std::ostringstream hash;
  hash << std::hex << scene.contentHash;
  nlohmann::json meshes = nlohmann::json::array();
  for (const auto& m : scene.meshes)
    meshes.push_back({{"path", m.path}, {"declared_vertices", m.declaredVertices}, {"vertices", m.vertices},
                      {"triangles", m.triangles}, {"dropped_degenerate", m.droppedDegenerate}});
  stats["command"] = "render";
  stats["penumbra_version"] = PENUMBRA_VERSION;
  stats["git_revision"] = PENUMBRA_GIT_REVISION;
  stats["scene"] = {{"path", std::filesystem::absolute(scene.path).lexically_normal().string()},
                    {"name", scene.name},
                    {"content_hash", "fnv1a64:" + hash.str()},
                    {"frames", scene.frameCount()},
                    {"meshes", meshes}};
  stats["algorithm"] = {{"name", algo.info->name}, {"params", algo.params.values()}};
  stats["cull"] = a.cull;
  stats["seed"] = a.seed;
  const double wallMs =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tStart).count();
  stats["timings_ms"]["wall_including_io"] = wallMs;
  files.push_back("stats.json");
  stats["outputs"] = files;
  writeTextFile(dir / "stats.json", stats.dump(2) + "\n");

  if (!a.quiet) {
    const auto& t = f.timings;
    std::fprintf(stderr,
                 "rendered %dx%d frame %d with %s, %d thread(s), tile %d: view %.1f ms, lights %.1f ms, maps %.1f ms, "
                 "shadow %.1f ms, shade %.1f ms, total %.1f ms\n",
                 f.view.width, f.view.height, f.frame, algo.info->name.c_str(), renderer.threads(), opt.tileSize,
                 t.viewRaster, t.lightRaster, t.mapBuild, t.shadow, t.shade, t.total);
    std::fprintf(stderr, "wrote %s/{image.png, visibility.exr, position.exr, normal.exr, stats.json}\n",
                 a.out.c_str());
  }
  return 0;
}

int cmdScenes() {
  std::printf("built-in scenes (%s):\n", builtinSceneDir().string().c_str());
  for (const auto& s : listBuiltinScenes()) std::printf("  %-18s %s\n", s.name.c_str(), s.description.c_str());
  std::printf("mesh directory for ${MESHES}: %s\n", meshDir().string().c_str());
  return 0;
}

int cmdAlgos() {
  for (const auto& a : algorithmRegistry()) {
    std::printf("%s: %s\n  reference: %s\n", a.name.c_str(), a.summary.c_str(), a.reference.c_str());
    for (const auto& p : a.params) {
      std::string type = p.type == ParamType::Float ? "float" : p.type == ParamType::Int ? "int" : p.type == ParamType::Bool ? "bool" : "";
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
  render->add_option("scene", ra.scene, "scene file, or the name of a built-in scene (see `penumbra scenes`)")
      ->capture_default_str();
  render->add_option("--algo", ra.algo, "shadow algorithm (see `penumbra algos`)")->capture_default_str();
  render->add_option("--param", ra.params, "algorithm parameter key=value (or algo.key=value); repeatable");
  render->add_option("--out", ra.out, "output directory")->capture_default_str();
  render->add_option("--tile-size", ra.tileSize, "rasterizer tile size in pixels, 4..256")->capture_default_str();
  render->add_option("--threads", ra.threads, "worker threads, 0 = all cores")->capture_default_str();
  render->add_option("--frame", ra.frame, "animation frame to render, 0-based")->capture_default_str();
  render->add_option("--cull", ra.cull, "face culling in every pass")
      ->check(CLI::IsMember({"none", "back", "front"}))
      ->capture_default_str();
  render->add_option("--seed", ra.seed, "base seed for algorithms that sample")->capture_default_str();
  render->add_flag("--quiet,-q", ra.quiet, "print nothing but errors");

  CLI::App* scenes = app.add_subcommand("scenes", "list the built-in scenes");
  CLI::App* algos = app.add_subcommand("algos", "list the shadow algorithms and their parameters");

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
    if (scenes->parsed()) return cmdScenes();
    if (algos->parsed()) return cmdAlgos();
  } catch (const InputError& e) {
    std::fprintf(stderr, "penumbra: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "penumbra: internal error: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace penumbra
