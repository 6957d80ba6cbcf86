// `penumbra compare`: render several algorithms and a ground truth over a frame
// range, and write per-algorithm outputs, error heat maps, metrics tables and a
// contact sheet (docs/cli.md lists the files).
//
// A compare is a one-scene study: the request becomes a StudySpec (one scene, one
// configuration per algorithm entry, the frames, the truth), runs through the same
// plan, run function and metrics as `penumbra study`, with an in-memory store
// (nothing is cached), and writes its own layout from the renders as they finish.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <memory>

#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/registry.h"
#include "penumbra/study/plan.h"
#include "penumbra/study/spec.h"

namespace penumbra {

/// Parameter strings addressed to `id` ("id.key=value"); with allowBare also plain
/// "key=value". Strings addressed to other ids are ignored here. A key given twice
/// for `id` (in either form) is an input error.
std::vector<std::pair<std::string, std::string>> splitParams(const std::string& id, const std::vector<std::string>& raw,
                                                             bool allowBare);

struct CompareRequest {
  std::filesystem::path scenePath;
  std::string algos;        // "hard,pcf@3,reference"
  std::string reference = "reference";  // ground truth: reference, afsm or analytic
  int referenceSamples = 256;
  bool referenceSamplesGiven = false;  // asked for explicitly: a truth.samples param must then agree
  std::vector<std::string> params;  // "id.key=value" or "truth.key=value"
  std::string frames;               // "A:B", "F" or "" (frame 0)
  std::filesystem::path out;
  RenderOptions options;
  bool quiet = false;
};

struct CompareSetup {
  CompareRequest request;
  std::unique_ptr<StudySpec> spec;  // the one-scene study (the plan points into it)
  StudyPlan plan;
  int firstFrame = 0, lastFrame = 0;
  [[nodiscard]] const Scene& scene() const { return plan.scenes.at(0).scene; }
};

/// Parses and validates the whole request, loads the scene and checks that every
/// algorithm accepts it, before anything is written. Throws InputError.
CompareSetup prepareCompare(const CompareRequest& request);
/// Renders and writes everything.
void runCompare(CompareSetup& setup);

}  // namespace penumbra
