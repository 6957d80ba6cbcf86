// Running a study: `penumbra study STUDY --out DIR` (docs/studies.md).
//
//   1. plan: load the scenes, expand the grid, compute every key (study/plan.h);
//      every input problem is reported before anything is written;
//   2. for each ground truth (in plan order): load it from DIR or compute and store
//      it; then each of its cells: reuse it when DIR has its key, else render the
//      configuration (repeat times), measure it against the truth and store it;
//   3. aggregate every cell into DIR/results.csv and DIR/results.json (temporal
//      instability between consecutive frames is computed here, from the stored
//      visibility);
//   4. build the report, DIR/report/index.html (study/report.h).
//
// Cells run one at a time, each with the requested threads, so timings are not
// disturbed. Progress goes to stderr: cells done of total, the current cell and an
// ETA from the cells measured so far.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "penumbra/study/plan.h"
#include "penumbra/study/spec.h"
#include "penumbra/study/store.h"

namespace penumbra {

/// Which part of the work a (sharded) run does.
enum class StudyStage { All, Truths, Cells };

/// Shard `index` of `count` (0 <= index < count). Work is split deterministically,
/// balanced by each item's estimated cost (shardAssignment): the shards of one
/// count are disjoint and together cover the whole study.
struct StudyShard {
  int index = 0, count = 1;
  [[nodiscard]] bool sharded() const { return count > 1; }
};

struct StudyRunOptions {
  bool dryRun = false;    // list the cells, mark the cached ones, estimate the time; run nothing
  bool quiet = false;     // no progress
  bool report = true;     // build report/index.html (whole runs only)
  /// A sharded or staged run computes only its part of the store and writes no
  /// results or report; a whole run (the default) does everything.
  StudyShard shard;
  StudyStage stage = StudyStage::All;
  /// Compute nothing: every cell must be in the store already (the report job of a
  /// cluster run); a missing one is an error naming how many are missing.
  bool reuseOnly = false;
  /// Test hook: SIGKILL this process after this many computed cells (< 0: never).
  /// Also read from the environment variable PENUMBRA_TEST_KILL_AFTER_CELLS.
  int killAfterCells = -1;
};

/// The shard of each item (0..count-1), greedy longest-processing-time-first:
/// items by decreasing cost (ties: lower index first), each to the shard with the
/// least total so far (ties: the lower shard). Deterministic.
std::vector<int> shardAssignment(const std::vector<double>& costs, int count);

/// One row of the results: one cell x one light.
struct ResultsTable {
  std::vector<std::string> columns;        // in order
  std::vector<nlohmann::ordered_json> rows;
};

struct StudySummary {
  std::size_t cells = 0, cellsReused = 0, cellsComputed = 0;
  std::size_t truths = 0, truthsReused = 0, truthsComputed = 0;
  double renderSeconds = 0.0;   // wall time inside the run function (truth and cell renders, repetitions)
  double metricSeconds = 0.0;   // measuring cells against their truths: overlap regions and temporal instability included
  double runSeconds = 0.0;      // planning, every cell and the aggregation, without the results files and report
  double totalSeconds = 0.0;    // the whole run, report included
  /// The runner's own overhead: everything but renders, metrics and plots (planning
  /// and hashing, the cache's reads and writes, aggregation, results files, the
  /// report's images and HTML).
  [[nodiscard]] double overheadSeconds() const { return totalSeconds - renderSeconds - metricSeconds - plotSeconds; }
  double reportSeconds = 0.0;   // building the report (plots included)
  double plotSeconds = 0.0;     // of which, drawing the plots
  // Where the overhead goes (each a part of overheadSeconds()):
  double storeSeconds = 0.0;    // the cache's reads and writes (truths, renders, cells), image encoding included
  double resultsSeconds = 0.0;  // aggregating the cells into results.csv/json, and writing them
  double reportImageSeconds = 0.0;  // the report's images and data files (before the plots)
  std::filesystem::path results, report;
};

/// A computed render, with the renderer's output (compare writes its per-algorithm
/// folders from it).
struct RenderEvent {
  const PlannedCell* cell = nullptr;      // nullptr for a ground truth's own run
  const PlannedTruth* truth = nullptr;
  const TruthData* truthData = nullptr;   // the truth it is measured against (nullptr for the truth itself)
  const RunResult* run = nullptr;
  const FrameOutput* frame = nullptr;
  const CellMetrics* metrics = nullptr;   // nullptr for the truth itself
};
using RenderSink = std::function<void(const RenderEvent&)>;

/// Runs the plan against `store`; returns the results table. `sink` may be empty.
ResultsTable runPlan(const StudyPlan& plan, StudyStore& store, const StudyRunOptions& options, StudySummary& summary,
                     const RenderSink& sink = {});

/// The whole study into `outDir` (plan, run, results files, report). `outDir` is
/// claimed first (claimStudyDirectory). study.json and machine.json are written with
/// the results, after the cells (a shard or stage writes neither), so that an
/// interrupted run leaves the previous run's record beside the previous run's results
/// (and its finished cells in the cache).
StudySummary runStudy(const StudySpec& spec, const std::filesystem::path& outDir, const StudyRunOptions& options);

/// Marker file of a study's output directory, written when the directory is made. A
/// study directory is a cache that every run adds cells to, not a transaction like
/// core/files.h's OutputDirectory, so it has a marker of its own.
inline constexpr const char* kStudyMarker = ".penumbra-study";

/// Claims `dir` for a study's output: accepts a directory that does not exist yet, an
/// empty one (temporaries ".tmp-*" aside: another shard may be claiming it), one with
/// kStudyMarker, or a study directory of a Penumbra version without the marker
/// (study.json and cells/); with `create`, makes it and its marker. Throws InputError
/// (nothing written) for anything else: a file, a broken symbolic link, a directory
/// that holds other files. A run must never overwrite files it did not write. (The
/// working directory is allowed when it is a study's own: a study directory is
/// updated in place, not swapped as OutputDirectory's are.)
void claimStudyDirectory(const std::filesystem::path& dir, bool create);

/// results.csv text of a table.
std::string resultsCsv(const ResultsTable& table);

/// CPU model, cores, caches (sysfs) and memory of this machine, for machine.json.
nlohmann::json machineDescription();

}  // namespace penumbra
