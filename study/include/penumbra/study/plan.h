// A study's plan: its scenes loaded, its grid expanded into cells, and every cell's
// key. Nothing here runs a render.
//
// Three kinds of work, each identified by a content key (16 hex digits, FNV-1a 64
// of a canonical JSON description of everything that determines its output):
//  * a truth: the ground truth of one (scene, frame, camera settings): keyed by the
//    program, the scene's inputs (the scene file and the bytes of every mesh it
//    loads), the frame, the camera resolution, culling, seed and the truth's
//    algorithm and parameters. Tile size, threads and map sizes are not in it: they
//    do not change the truth (determinism), so every sweep value shares one truth;
//  * a render: one algorithm configuration on one (scene, frame, settings): keyed by
//    the program, the scene's inputs, the frame, the algorithm and its effective
//    parameters, every render option (tile size, threads, culling, seed, resolution,
//    map size, scale) and the repetition count;
//  * a cell: a render measured against a truth: keyed by both keys and the metric
//    settings.
// "The program" is a hash of the running executable's bytes, so a rebuilt binary
// never reuses a cached result.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "penumbra/render/frame_renderer.h"
#include "penumbra/scenes/scene.h"
#include "penumbra/study/spec.h"

namespace penumbra {

struct PlannedScene {
  const StudyScene* spec = nullptr;
  Scene scene;
  std::uint64_t inputsHash = 0;  // the scene file and every mesh file it loads
  std::size_t triangles = 0;
  std::vector<int> frames;       // the study's frames of this scene
};

struct PlannedTruth {
  std::size_t scene = 0;
  int frame = 0;
  std::string algorithm;                                    // reference or analytic
  std::vector<std::pair<std::string, std::string>> params;  // effective (samples, dump_masks, ...)
  RenderOptions options;                                    // camera settings of the truth run
  bool masks = false;                                       // keep per-sample masks (some cell compares them)
  bool overlap = false;                                     // compute the overlap regions
  std::string key;
  /// Cells whose render is this truth's own run (the truth's configuration listed
  /// as an algorithm): the truth's render is stored under their render keys too.
  std::vector<std::size_t> sameRender;
};

struct PlannedCell {
  std::size_t scene = 0;
  int frame = 0;
  std::size_t algorithm = 0;                                // index into StudySpec::algorithms
  std::vector<std::pair<std::string, std::string>> params;  // effective raw parameters
  std::vector<std::pair<std::string, std::string>> sweep;   // axis -> value (as text), the axes that apply
  std::map<std::string, nlohmann::json> sweepJson;          // the same values as JSON (selectors match these)
  RenderOptions options;
  int repeat = 1;
  std::size_t truth = 0;                                    // index into StudyPlan::truths
  std::string renderKey, cellKey;
  /// Identifies the cell's series across frames: (scene, label, sweep values).
  std::string seriesKey;
};

struct StudyPlan {
  const StudySpec* spec = nullptr;
  std::uint64_t programHash = 0;
  std::vector<PlannedScene> scenes;
  std::vector<PlannedTruth> truths;
  std::vector<PlannedCell> cells;  // grouped by truth, in a fixed order
};

/// Loads the scenes, checks the frames against each scene, expands the grid and
/// computes every key. Throws InputError (a file error at the study file's JSON
/// pointer where it can) before anything is written.
StudyPlan planStudy(const StudySpec& spec);

/// The cells the report shows as image rows: on each scene, the first cell (in plan
/// order) of each of the study's algorithm entries. Only their renders keep images.
std::vector<char> reportRows(const StudyPlan& plan);

/// For each cell, the index of the previous cell of its series (PlannedCell::seriesKey)
/// by frame order, or -1: the pair temporal instability compares.
std::vector<std::ptrdiff_t> seriesPredecessors(const StudyPlan& plan);

/// Hash of the running executable (/proc/self/exe), computed once.
std::uint64_t programHash();

/// A deterministic estimate of a cell's render time in seconds, from its pixel,
/// sample, texel and triangle counts (for the ETA of --dry-run and for balancing
/// shards); not a measurement.
double estimateCellSeconds(const StudyPlan& plan, const PlannedCell& cell);
double estimateTruthSeconds(const StudyPlan& plan, const PlannedTruth& truth);

}  // namespace penumbra
