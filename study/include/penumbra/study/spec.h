// Study files: what a study runs (docs/studies.md is the user's reference).
//
// A study is a grid: scenes x algorithm configurations x sweep values x frames,
// each cell measured against a ground truth. parseStudy validates a study file as
// strictly as scene files are validated: every key known, every value checked, one
// InputError line "<file>: <JSON pointer>: <problem>" for the first problem, before
// anything runs.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "penumbra/raster/rasterizer.h"

namespace penumbra {

/// A scene of the study, with the study's overrides of its camera and map sizes.
struct StudyScene {
  std::string ref;                   // as written: a built-in name or a path
  std::filesystem::path path;        // resolved scene file
  std::string label;                 // the scene's name (results' `scene` column)
  std::optional<glm::ivec2> resolution;  // camera override, pixels
  std::optional<glm::ivec2> mapSize;     // every light's map override, texels
  std::string where;                 // JSON pointer, for messages
};

/// One algorithm configuration: a label (the results' `algorithm` column and the
/// report's row name) for an algorithm name and its parameters.
struct StudyAlgorithm {
  std::string label;
  std::string name;                                         // registry name (aliases resolved)
  std::vector<std::pair<std::string, std::string>> params;  // key=value as given
  std::optional<glm::ivec2> mapSize;   // this configuration's map size (wins over the scene's and the study's)
  std::vector<std::string> scenes;     // scene labels it runs on; empty = every scene
  std::string where;
};

/// A sweep axis; the grid is the Cartesian product of all axes. `axis` is one of
///   tile_size, threads, resolution, map_size, truth_samples   (run settings),
///   light_samples   the truth's samples and the `samples` parameter of every
///                   configuration that has one, together (so masks compare), or
///   <label>.<key>   an algorithm parameter of one configuration, or
///   *.<key>         that parameter of every configuration that has it.
/// Parameter axes multiply only the configurations they apply to. Precedence of
/// sizes: a sweep axis, then the configuration's, the scene's, the study's.
struct SweepAxis {
  std::string axis;
  std::vector<nlohmann::json> values;  // validated for the axis
  std::string where;
  [[nodiscard]] bool isParameter() const { return axis.find('.') != std::string::npos; }
};

/// Which frames of each scene: all of them, or an explicit list (clamped to
/// nothing: a frame beyond a scene's range is an error naming the scene).
struct FrameSelection {
  bool all = false;
  std::vector<int> list{0};
};

/// The ground truth every cell is measured against.
struct TruthSpec {
  std::string algorithm = "reference";                      // reference or analytic
  int samples = 256;                                        // reference: light samples N
  std::vector<std::pair<std::string, std::string>> params;  // further truth parameters
};

/// Settings shared by every cell unless a sweep axis overrides them.
struct StudySettings {
  int tileSize = kDefaultViewTile;  // camera pass tile width, pixels (and height unless tileHeight is set)
  int tileHeight = 0;   // pixels; 0 = tileSize. Not a study-file key (a tile_size sweep value [w, h] sets
                        // both per cell); compare's --tile-size WxH
  int lightTileSize = kDefaultLightTile;  // light passes' tile width, pixels (RenderOptions::lightTileSize)
  int lightTileHeight = 0;                // 0 = lightTileSize
  int threads = 0;  // 0 = all hardware threads
  CullMode cull = CullMode::None;
  std::uint64_t seed = 0;
  std::optional<glm::ivec2> resolution;  // study-wide camera override (a scene's own wins)
  std::optional<glm::ivec2> mapSize;     // study-wide map override (a scene's own wins)
  int repeat = 1;                        // timed renders per cell; medians and minima reported
  bool aovs = true;                      // keep algorithms' AOVs for the report
  bool texelFootprint = false;           // measure texel footprints (texel_px_* columns; docs/metrics.md)
  bool overlap = false;                  // compute the overlap-region metrics (per-occluder truth)
  int overlapSamples = 16;               // light samples of the per-occluder visibility
  float artifactThreshold = 0.1f;        // |V - V_ref| above this is an artifact pixel
  int artifactMinPixels = 4;             // regions smaller than this are not counted
  double scale = 1.0;                    // multiplies every camera resolution and map size (quick runs)
  bool rasterStats = false;              // add the view pass's and light passes' raster counters and stage
                                         // times as view.* and light.* columns (docs/studies.md)
};

/// Selects cells for a claim or a table row: an algorithm label plus optional fixed
/// sweep values (axis -> value as a JSON value); unspecified axes are averaged over.
struct CellSelector {
  std::string label;
  std::map<std::string, nlohmann::json> fixed;
};

/// A statement the report checks against the data. For each scene named by `on`,
/// the metric of `subject` (mean over that scene's frames, lights and unfixed sweep
/// values) is compared:
///   compare:   with each of `others`: lower (or higher) by at least `factor`;
///   threshold: with `value`: below (or above).
/// It is *supported* when every comparison holds on every scene, *contradicted*
/// otherwise (with the numbers), and *not evaluated* when a cell is missing.
struct Claim {
  std::string text;
  std::string kind = "compare";          // compare | threshold
  std::string metric;                    // a results column, e.g. penumbra_rmse, shadow_ms
  std::string better = "lower";          // lower | higher
  CellSelector subject;
  std::vector<CellSelector> others;
  double factor = 1.0;                   // compare: subject <= others / factor (lower) or >= others * factor
  double value = 0.0;                    // threshold
  std::vector<std::string> scenes;       // scene labels; empty = every scene
  std::string where;
};

/// A table of the report: rows of cell selectors, one column per scene, one block
/// of columns per metric, with the paper's numbers beside ours where given.
struct StudyTable {
  std::string id, title;
  std::vector<std::pair<std::string, CellSelector>> rows;  // row label -> cells
  std::vector<std::string> scenes;                         // scene labels (columns); empty = all
  std::vector<std::string> metrics;                        // results columns
  std::string paperLabel;                                  // e.g. "paper FPS (Galaxy Note 9)"
  std::map<std::string, std::vector<std::optional<double>>> paper;  // row label -> per scene
  std::string where;
};

/// A plot of the report beyond the standard ones (Pareto per scene, metric per
/// sweep axis, metric per frame): metric `y` against `x` (a sweep axis, "frame",
/// or a scene statistic "triangles"), one line per algorithm label.
struct StudyPlot {
  std::string id, title;
  std::string x, y;
  bool logX = false, logY = false;
  std::vector<std::string> scenes;  // scene labels to plot; empty = all
  std::string where;
};

struct StudySpec {
  std::filesystem::path file;
  std::string name, description;
  std::vector<StudyScene> scenes;
  std::vector<StudyAlgorithm> algorithms;
  std::vector<SweepAxis> sweep;
  FrameSelection frames;
  TruthSpec truth;
  StudySettings settings;
  std::vector<Claim> claims;
  std::vector<StudyTable> tables;
  std::vector<StudyPlot> plots;
  std::string notes;  // free text shown at the top of the report (Markdown-ish)
  nlohmann::json source;  // the file's JSON, for the output directory's study.json
};

/// Parses and validates a study file. `scale` multiplies every camera resolution
/// and map size of the study (quick runs; 1 = as written). Throws InputError.
StudySpec parseStudy(const std::string& text, const std::filesystem::path& file, double scale = 1.0);
StudySpec loadStudy(const std::filesystem::path& file, double scale = 1.0);

/// Built-in studies (study/data/<name>.json): name and description.
struct BuiltinStudy {
  std::string name, description;
  std::filesystem::path path;
};
std::vector<BuiltinStudy> listBuiltinStudies();
/// A path to an existing file, or a built-in study's name; throws InputError.
std::filesystem::path resolveStudyPath(const std::string& arg);

}  // namespace penumbra
