// `penumbra compare`: render several algorithms and a ground truth over a frame
// range, and write per-algorithm outputs, error heat maps, metrics tables and a
// contact sheet (docs/cli.md lists the files).
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "penumbra/shadows/registry.h"
#include "penumbra/render/frame_renderer.h"

namespace penumbra {

/// "--param" strings addressed to `id` ("id.key=value"); with allowBare also plain
/// "key=value". Strings addressed to other ids are ignored here.
std::vector<std::pair<std::string, std::string>> splitParams(const std::string& id, const std::vector<std::string>& raw,
                                                             bool allowBare);

struct CompareRequest {
  std::filesystem::path scenePath;
  std::string algos;        // "hard,pcf@3,reference"
  std::string reference = "reference";  // ground truth: reference or analytic
  int referenceSamples = 256;
  std::vector<std::string> params;  // "id.key=value" or "truth.key=value"
  std::string frames;               // "A:B", "F" or "" (frame 0)
  std::filesystem::path out;
  RenderOptions options;
  bool quiet = false;
};

struct CompareEntry {
  std::string id;  // as listed in --algos (name or name@tag); also the output folder
  ConfiguredAlgorithm algo;
  bool reusesTruth = false;  // same algorithm and parameters as the ground truth
};

struct CompareSetup {
  CompareRequest request;
  Scene scene;
  ConfiguredAlgorithm truth;
  std::vector<CompareEntry> entries;
  int firstFrame = 0, lastFrame = 0;
};

/// Parses and validates the whole request, loads the scene and checks that every
/// algorithm accepts it, before anything is written. Throws InputError.
CompareSetup prepareCompare(const CompareRequest& request);
/// Renders and writes everything.
void runCompare(CompareSetup& setup);

}  // namespace penumbra
