// Built-in scenes (scenes/data/*.json) and the shared mesh directory.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace penumbra {

struct BuiltinScene {
  std::string name;  // file stem, e.g. "bunny"
  std::filesystem::path path;
  std::string description;
};

/// Directory of the built-in scene files (compiled in; PENUMBRA_SCENES overrides).
std::filesystem::path builtinSceneDir();
/// All built-in scenes, sorted by name.
std::vector<BuiltinScene> listBuiltinScenes();
/// `arg` is a path to a scene file, or the name of a built-in scene.
/// Throws InputError naming the candidates when it is neither.
std::filesystem::path resolveScenePath(const std::string& arg);

/// Directory that `${MESHES}` in a scene's mesh path expands to: the PENUMBRA_MESHES
/// environment variable if set, else the directory configured at build time
/// (../shared/data/meshes relative to the source tree).
std::filesystem::path meshDir();

/// The name of the scene that `penumbra render` uses when none is given.
inline constexpr const char* kDefaultScene = "bunny";

}  // namespace penumbra
