#include "penumbra/scenes/builtin.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>

#include <nlohmann/json.hpp>

#include "penumbra/core/error.h"

#ifndef PENUMBRA_SCENE_DIR
#error "PENUMBRA_SCENE_DIR must be defined by the build"
#endif
#ifndef PENUMBRA_MESH_DIR
#error "PENUMBRA_MESH_DIR must be defined by the build"
#endif

namespace penumbra {

std::filesystem::path builtinSceneDir() {
  if (const char* env = std::getenv("PENUMBRA_SCENES"); env && *env) return env;
  return PENUMBRA_SCENE_DIR;
}

std::filesystem::path meshDir() {
  if (const char* env = std::getenv("PENUMBRA_MESHES"); env && *env) return env;
  return PENUMBRA_MESH_DIR;
}

std::vector<BuiltinScene> listBuiltinScenes() {
  std::vector<BuiltinScene> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(builtinSceneDir(), ec)) {
    if (!e.is_regular_file() || e.path().extension() != ".json") continue;
    BuiltinScene s{e.path().stem().string(), e.path(), ""};
    std::ifstream in(e.path());
    const auto j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (j.is_object() && j.contains("description") && j["description"].is_string())
      s.description = j["description"].get<std::string>();
    out.push_back(std::move(s));
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  return out;
}

std::filesystem::path resolveScenePath(const std::string& arg) {
  std::error_code ec;
  const std::filesystem::path p(arg);
  if (std::filesystem::is_regular_file(p, ec)) return p;
  const auto builtin = builtinSceneDir() / (arg + ".json");
  if (arg.find('/') == std::string::npos && std::filesystem::is_regular_file(builtin, ec)) return builtin;
  std::string names;
  for (const auto& s : listBuiltinScenes()) names += (names.empty() ? "" : ", ") + s.name;
  if (std::filesystem::exists(p, ec)) fileError(arg, "", "not a regular file");
  fileError(arg, "", "no such scene file, and no built-in scene of that name (built-in: ", names, ")");
}

}  // namespace penumbra
