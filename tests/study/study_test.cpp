// Studies: the file format's validation, grid expansion and keys, caching and
// resume (kill with SIGKILL, rerun), recomputing exactly what changed, and the
// study metrics against hand-derived values.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <tuple>

#include <nlohmann/json.hpp>

#include "penumbra/core/files.h"
#include "penumbra/core/sampling.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/study/plan.h"
#include "penumbra/study/report.h"
#include "penumbra/study/results.h"
#include "penumbra/study/run.h"
#include "penumbra/study/runner.h"
#include "penumbra/study/outputs.h"
#include "penumbra/study/spec.h"
#include "test_support.h"

namespace penumbra {
namespace {

std::string readFile(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// A small study: two built-in scenes at 96 x 72, three configurations, one sweep.
std::string smallStudy(const std::string& pcfTaps = "[3, 5]", const std::string& hardBias = "0.5") {
  return R"({
  "name": "small",
  "scenes": ["analytic", {"scene": "cube", "resolution": [80, 60]}],
  "algorithms": [
    {"label": "hard", "algorithm": "hard", "params": {"bias": )" + hardBias + R"(}},
    "pcf",
    {"label": "afsm", "algorithm": "afsm", "params": {"samples": 16}}
  ],
  "sweep": [{"axis": "pcf.taps", "values": )" + pcfTaps + R"(}],
  "truth": {"algorithm": "reference", "samples": 16},
  "settings": {"resolution": [96, 72], "map_size": 128, "threads": 2},
  "claims": [{"text": "afsm agrees", "kind": "threshold", "metric": "sample_agreement", "better": "higher",
              "subject": "afsm", "value": 0.999},
             {"text": "pcf beats hard", "metric": "penumbra_rmse", "subject": "pcf", "others": ["hard"]}],
  "tables": [{"title": "t", "rows": [{"label": "hard", "cells": "hard"}, {"label": "pcf 5", "cells": {"algorithm": "pcf", "pcf.taps": 5}}],
              "metrics": ["rmse"], "paper": {"label": "paper", "values": {"hard": [1, null]}}}]
})";
}

StudySpec studyFrom(const std::string& text, const std::string& name = "study.json") {
  const auto dir = test::freshTempDir("spec");
  test::writeFile(dir / name, text);
  return loadStudy(dir / name);
}

std::string errorOf(const std::string& text) {
  try {
    (void)studyFrom(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(StudyFile, MalformedStudiesGiveOneLineWithThePlace) {
  const std::string base = smallStudy();
  struct Case {
    std::string text, needle;
  };
  const std::vector<Case> cases = {
      {"{", "study.json:1:"},  // syntax: line and column
      {R"({"scenes": [], "algorithms": ["hard"]})", "/: 'scenes' must be a non-empty array"},
      {R"({"scenes": ["no_such_scene"], "algorithms": ["hard"]})", "/scenes/0: no built-in scene 'no_such_scene'"},
      {R"({"scenes": ["cube"], "algorithms": ["nope"]})", "/algorithms/0: unknown algorithm"},
      {R"({"scenes": ["cube"], "algorithms": [{"algorithm": "hard", "params": {"bias": -1}}]})",
       "/algorithms/0/params/bias: out of range"},
      {R"({"scenes": ["cube"], "algorithms": [{"algorithm": "hard", "params": {"bais": 1}}]})",
       "/algorithms/0/params/bais: unknown parameter"},
      {R"({"scenes": ["cube"], "algorithms": ["hard", "hard"]})", "/algorithms/1: label 'hard' is used twice"},
      {R"({"scenes": ["cube"], "algorithms": ["pcf"], "sweep": [{"axis": "pcf.taps", "values": [3, 5, 3.0]}]})",
       "/sweep/0/values/2: repeats the value 3"},  // planned twice, it aborted (fuzz/regressions/study)
      {R"({"scenes": ["cube"], "algorithms": [{"label": "../x", "algorithm": "hard"}]})", "/algorithms/0: label"},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "sweep": [{"axis": "hard.taps", "values": [1]}]})",
       "/sweep/0/axis: 'hard' (label hard) has no parameter 'taps'"},
      {R"({"scenes": ["cube"], "algorithms": ["pcf"], "sweep": [{"axis": "pcf.taps", "values": [0]}]})",
       "/sweep/0/values/0: out of range"},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "sweep": [{"axis": "tile_size", "values": [3]}]})",
       "/sweep/0/values/0: tile sizes must be integers in [4, 256]"},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "sweep": [{"axis": "colour", "values": [1]}]})",
       "/sweep/0/axis: unknown axis 'colour'"},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "truth": {"samples": 100}})", "/truth/samples: must be 1, 16"},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "settings": {"tile_size": 1000}})", "/settings/tile_size"},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "settings": {"light_tile_size": 2}})", "/settings/light_tile_size"},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "settings": {"light_tile_size": [64, 300]}})",
       "/settings/light_tile_size: tile sizes must be in [4, 256], got 64x300"},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "settings": {"resolution": [0, 5]}})", "/settings/resolution/0"},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "frames": "some"})", "/frames: expected \"all\""},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "claims": [{"text": "x", "metric": "speed", "subject": "hard", "others": ["hard"]}]})",
       "/claims/0/metric: unknown metric 'speed'"},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "claims": [{"text": "x", "metric": "rmse", "subject": "pcf", "others": ["hard"]}]})",
       "/claims/0/subject: no algorithm labelled 'pcf'"},
      {R"({"scenes": ["cube"], "algorithms": ["hard"], "colour": 1})", "/colour: unknown key"},
  };
  for (const Case& c : cases) {
    const std::string e = errorOf(c.text);
    EXPECT_NE(e.find(c.needle), std::string::npos) << "'" << c.needle << "' not in: '" << e << "'\n" << c.text;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    EXPECT_EQ(e.find("--"), std::string::npos) << "library message names a flag: " << e;
  }
  EXPECT_EQ(errorOf(base), "");  // the small study itself is valid
}

TEST(StudyPlan, TileSettingsSetEveryPassAndLightTileSizeOnlyTheLightPasses) {
  // {settings, camera tile, light tile}; 128 is RenderOptions' default for both.
  for (const auto& [settings, view, light] :
       {std::tuple{std::string(R"("threads": 2)"), 128, 128},
        {std::string(R"("tile_size": 16)"), 16, 16},
        {std::string(R"("tile_size": 16, "light_tile_size": 64)"), 16, 64},
        {std::string(R"("light_tile_size": 8)"), 128, 8},
        {std::string(R"("light_tile_size": [64, 16])"), 128, 64}}) {
    std::string text = smallStudy();
    text.replace(text.find(R"("threads": 2)"), 12, settings);
    const StudyPlan plan = planStudy(studyFrom(text));
    for (const PlannedCell& c : plan.cells) {
      EXPECT_EQ(c.options.tileSize, view) << settings;
      EXPECT_EQ(c.options.lightTileSize, light) << settings;
    }
    for (const PlannedTruth& t : plan.truths) EXPECT_EQ(t.options.lightTileSize, light) << settings;
    if (settings.find("[64, 16]") != std::string::npos) {
      for (const PlannedCell& c : plan.cells) EXPECT_EQ(c.options.lightTileHeight, 16);
    }
  }
  // The light tile is part of a cell's render key (its timings depend on it), not of
  // the truths' keys (their bits do not).
  std::string lit = smallStudy();
  lit.replace(lit.find(R"("threads": 2)"), 12, R"("threads": 2, "light_tile_size": 64)");
  const StudyPlan a = planStudy(studyFrom(smallStudy())), b = planStudy(studyFrom(lit));
  ASSERT_EQ(a.cells.size(), b.cells.size());
  for (std::size_t i = 0; i < a.cells.size(); ++i) EXPECT_NE(a.cells[i].renderKey, b.cells[i].renderKey) << i;
  ASSERT_EQ(a.truths.size(), b.truths.size());
  for (std::size_t i = 0; i < a.truths.size(); ++i) EXPECT_EQ(a.truths[i].key, b.truths[i].key) << i;
  // A tile_size axis value is every pass's tile, whatever light_tile_size says (the
  // tiles study times both passes per tile).
  std::string swept = smallStudy();
  swept.replace(swept.find(R"("sweep": [)"), 10, R"("sweep": [{"axis": "tile_size", "values": [8, [32, 8]]}, )");
  swept.replace(swept.find(R"("threads": 2)"), 12, R"("light_tile_size": 64)");
  for (const PlannedCell& c : planStudy(studyFrom(swept)).cells) {
    EXPECT_EQ(c.options.lightTileSize, c.options.tileSize);
    EXPECT_EQ(c.options.lightTileHeight, c.options.tileHeight);
  }
}

TEST(StudyPlan, GridExpandsOnlyTheAxesThatApplyAndSharesTruthsAcrossTiles) {
  const StudySpec spec = studyFrom(smallStudy());
  const StudyPlan plan = planStudy(spec);
  // Per scene: hard 1 + pcf 2 (taps 3, 5) + afsm 1 = 4 cells; 2 scenes, 1 frame.
  EXPECT_EQ(plan.cells.size(), 8u);
  EXPECT_EQ(plan.truths.size(), 2u);
  std::set<std::string> keys;
  for (const PlannedCell& c : plan.cells) keys.insert(c.cellKey);
  EXPECT_EQ(keys.size(), 8u);
  // A tile-size axis multiplies every cell but not the truths (the truth does not
  // depend on the tile size).
  std::string tiled = smallStudy();
  tiled.replace(tiled.find(R"("sweep": [)"), 10, R"("sweep": [{"axis": "tile_size", "values": [8, 16, 32]}, )");
  const StudySpec spec2 = studyFrom(tiled);
  const StudyPlan plan2 = planStudy(spec2);
  EXPECT_EQ(plan2.cells.size(), 24u);
  EXPECT_EQ(plan2.truths.size(), 2u);
  // The per-scene resolution override wins over the study-wide one.
  for (const PlannedCell& c : plan.cells) {
    const glm::ivec2 want = plan.scenes[c.scene].spec->label == "cube" ? glm::ivec2(80, 60) : glm::ivec2(96, 72);
    EXPECT_EQ(*c.options.resolution, want);
  }
  // Masks are kept for afsm (it can compare them) and for the truth.
  bool afsmMasks = false;
  for (const PlannedCell& c : plan.cells)
    for (const auto& [k, v] : c.params) afsmMasks = afsmMasks || (k == "dump_masks" && v == "true");
  EXPECT_TRUE(afsmMasks);
  EXPECT_TRUE(plan.truths[0].masks);
}

TEST(StudyPlan, KeysChangeWithWhatDeterminesTheOutputAndNothingElse) {
  const StudyPlan a = planStudy(studyFrom(smallStudy()));
  const StudyPlan b = planStudy(studyFrom(smallStudy("[3, 5]", "0.7")));  // hard's bias changed
  std::set<std::string> ka, kb;
  for (const PlannedCell& c : a.cells) ka.insert(c.cellKey);
  for (const PlannedCell& c : b.cells) kb.insert(c.cellKey);
  std::vector<std::string> common;
  std::set_intersection(ka.begin(), ka.end(), kb.begin(), kb.end(), std::back_inserter(common));
  EXPECT_EQ(common.size(), 6u);  // only the two hard cells (one per scene) differ
  // Writing a parameter's default explicitly changes nothing.
  std::string explicitDefault = smallStudy();
  explicitDefault.replace(explicitDefault.find(R"("pcf",)"), 6, R"({"label": "pcf", "algorithm": "pcf", "params": {"bilinear": true}},)");
  const StudyPlan c = planStudy(studyFrom(explicitDefault));
  std::set<std::string> kc;
  for (const PlannedCell& x : c.cells) kc.insert(x.cellKey);
  EXPECT_EQ(kc, ka);
}

/// Runs the CLI; returns the exit status (or 128 + signal).
int runCliStatus(const std::string& args, const std::string& env = "") {
  const std::string cmd = env + " '" + std::string(PENUMBRA_CLI_PATH) + "' " + args + " >/dev/null 2>&1";
  const int st = std::system(cmd.c_str());
  if (WIFSIGNALED(st)) return 128 + WTERMSIG(st);
  const int code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return code;  // the shell reports a killed child as 128 + signal too
}

/// results.csv without the columns that are timings (they differ between runs).
std::string withoutTimings(const std::filesystem::path& csv) {
  std::istringstream in(readFile(csv));
  std::string header, line, out;
  std::getline(in, header);
  std::vector<std::string> cols;
  {
    std::istringstream h(header);
    std::string c;
    while (std::getline(h, c, ',')) cols.push_back(c);
  }
  auto timing = [](const std::string& c) {
    return c.find("_ms") != std::string::npos || c == "fps" || c == "cpu_use" || c.rfind("counter.ms_", 0) == 0 ||
           c == "counter.rays_per_second";
  };
  while (std::getline(in, line)) {
    std::istringstream l(line);
    std::string f;
    std::size_t i = 0;
    while (std::getline(l, f, ',')) {
      if (i < cols.size() && !timing(cols[i])) out += f + ",";
      ++i;
    }
    out += "\n";
  }
  return out;
}

TEST(StudyRun, AKilledStudyResumesReusingFinishedCellsWithIdenticalResults) {
  const auto dir = test::freshTempDir("resume");
  test::writeFile(dir / "small.json", smallStudy());
  const std::string study = "study '" + (dir / "small.json").string() + "' --no-report -q --out ";
  // Uninterrupted.
  ASSERT_EQ(runCliStatus(study + "'" + (dir / "whole").string() + "'"), 0);
  // Killed with SIGKILL after 3 computed cells, then rerun.
  const int killed = runCliStatus(study + "'" + (dir / "killed").string() + "'", "PENUMBRA_TEST_KILL_AFTER_CELLS=3");
  EXPECT_EQ(killed, 128 + 9);
  EXPECT_FALSE(std::filesystem::exists(dir / "killed" / "results.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir / "killed" / "study.json")) << "a record of a run that did not finish";
  std::size_t finished = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir / "killed" / "cells"))
    finished += e.path().extension() == ".json";
  EXPECT_EQ(finished, 3u);
  const auto r = test::runCli(study + "'" + (dir / "killed").string() + "'");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  // -q prints only the report path; the summary line is checked in the next test.
  EXPECT_EQ(withoutTimings(dir / "killed" / "results.csv"), withoutTimings(dir / "whole" / "results.csv"));
  // No temporaries are left behind.
  for (const char* sub : {"cells", "renders", "truths"})
    for (const auto& e : std::filesystem::directory_iterator(dir / "killed" / sub))
      EXPECT_NE(e.path().filename().string().rfind(".tmp-", 0), 0u) << e.path();
}

TEST(StudyRun, AKilledRerunKeepsThePreviousRunsRecordBesideItsResults) {
  // study.json and machine.json are written with the results, so a changed study
  // killed part-way leaves the directory's record and results those of the last
  // finished run (its new cells wait in the cache).
  const auto dir = test::freshTempDir("record");
  test::writeFile(dir / "a.json", smallStudy());
  test::writeFile(dir / "b.json", smallStudy("[3, 5]", "0.7"));
  const std::string out = " --no-report -q --out '" + (dir / "out").string() + "'";
  ASSERT_EQ(runCliStatus("study '" + (dir / "a.json").string() + "'" + out), 0);
  const std::string record = readFile(dir / "out" / "study.json"), results = readFile(dir / "out" / "results.csv");
  EXPECT_NE(record.find("0.5"), std::string::npos);
  EXPECT_EQ(runCliStatus("study '" + (dir / "b.json").string() + "'" + out, "PENUMBRA_TEST_KILL_AFTER_CELLS=1"),
            128 + 9);
  EXPECT_EQ(readFile(dir / "out" / "study.json"), record);
  EXPECT_EQ(readFile(dir / "out" / "results.csv"), results);
  ASSERT_EQ(runCliStatus("study '" + (dir / "b.json").string() + "'" + out), 0);
  EXPECT_NE(readFile(dir / "out" / "study.json"), record);
}

TEST(StudyRun, OnlyAStudysOwnOrAnEmptyDirectoryIsUsedForItsOutput) {
  // A study directory is a cache every run adds to: a run must not write into a
  // directory that holds anything else (it would overwrite results.csv, replace
  // report/), whether it is named by path or as the working directory.
  const auto dir = test::freshTempDir("claim");
  test::writeFile(dir / "s.json", smallStudy());
  const std::string cli = "'" + std::string(PENUMBRA_CLI_PATH) + "' ";
  const std::string run = "study '" + (dir / "s.json").string() + "' --no-report -q --out ";
  const std::string dry = "study '" + (dir / "s.json").string() + "' --no-report -q --dry-run --out ";
  auto q = [](const std::filesystem::path& p) {
    std::string s = "'";  // built up, not "'" + ...: GCC 12 -Wrestrict false positive (PR 105329)
    s += p.string();
    s += "'";
    return s;
  };
  auto statusIn = [&](const std::filesystem::path& cwd, const std::string& args) {
    return std::system(("cd " + q(cwd) + " && " + cli + args + " >/dev/null 2>&1").c_str()) >> 8;
  };
  std::filesystem::create_directories(dir / "mine" / "report");
  test::writeFile(dir / "mine" / "results.csv", "my data\n");
  test::writeFile(dir / "mine" / "report" / "notes.txt", "x\n");
  const auto r = test::runCli(run + q(dir / "mine"));
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("mine: exists and is not a Penumbra study directory"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(readFile(dir / "mine" / "results.csv"), "my data\n");
  EXPECT_EQ(readFile(dir / "mine" / "report" / "notes.txt"), "x\n");
  EXPECT_EQ(runCliStatus(dry + q(dir / "mine")), 2) << "a dry run checks too";
  EXPECT_EQ(statusIn(dir / "mine" / "report", dry + "."), 2);
  EXPECT_EQ(statusIn(dir / "mine" / "report", dry + ".."), 2);
  std::filesystem::create_symlink(dir / "gone", dir / "dangling");
  const auto broken = test::runCli(dry + q(dir / "dangling"));
  EXPECT_NE(broken.err.find("dangling: is a broken symbolic link"), std::string::npos) << broken.err;
  // An empty directory is taken and marked; so is one holding only temporaries
  // (another shard's marker being written); a study directory without the marker
  // (study.json and cells/, as earlier versions made them) is taken as it is, also as
  // the working directory.
  std::filesystem::create_directories(dir / "empty");
  ASSERT_EQ(runCliStatus(run + q(dir / "empty")), 0);
  EXPECT_TRUE(std::filesystem::is_regular_file(dir / "empty" / kStudyMarker));
  std::filesystem::remove(dir / "empty" / kStudyMarker);
  EXPECT_EQ(runCliStatus(run + q(dir / "empty")), 0);
  EXPECT_EQ(statusIn(dir / "empty", dry + "."), 0);
  EXPECT_EQ(statusIn(dir / "empty" / "cells", dry + ".."), 0);
  std::filesystem::create_directories(dir / "claiming");
  test::writeFile(dir / "claiming" / ".tmp-123-0-.penumbra-study", "");
  EXPECT_EQ(runCliStatus(dry + q(dir / "claiming")), 0);
}

TEST(StudyFile, SceneFilesAreFoundBesideTheStudyFileFromAnyWorkingDirectory) {
  // "two.json" and "./two.json" name a file beside the study file, wherever the study
  // is run from (a name without '/' or .json is a built-in scene: the other tests'
  // "analytic" and "cube").
  const auto dir = test::freshTempDir("scenepaths");
  std::filesystem::copy_file(test::builtinScene("two_objects"), dir / "two.json");
  std::string text = smallStudy();
  text.replace(text.find(R"("analytic")"), 10, R"("two.json")");
  const std::string cube = R"({"scene": "cube", "resolution": [80, 60]})";
  text.replace(text.find(cube), cube.size(), R"({"scene": "./two.json", "label": "again"})");
  test::writeFile(dir / "s.json", text);
  const StudySpec spec = loadStudy(dir / "s.json");  // the tests run in the build directory
  ASSERT_EQ(spec.scenes.size(), 2u);
  EXPECT_EQ(std::filesystem::canonical(spec.scenes[0].path), std::filesystem::canonical(dir / "two.json"));
  EXPECT_EQ(std::filesystem::canonical(spec.scenes[1].path), std::filesystem::canonical(dir / "two.json"));
  text.replace(text.find(R"("two.json",)"), 11, R"("three.json",)");
  test::writeFile(dir / "bad.json", text);
  try {
    (void)loadStudy(dir / "bad.json");
    ADD_FAILURE() << "no error for a missing scene file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find((dir / "three.json").string()), std::string::npos) << e.what();
  }
}

TEST(StudyRun, ChangingOneParameterRecomputesExactlyTheAffectedCells) {
  const auto dir = test::freshTempDir("recompute");
  StudyRunOptions opt;
  opt.quiet = true;
  opt.report = false;
  const StudySpec a = studyFrom(smallStudy());
  const StudySummary first = runStudy(a, dir / "out", opt);
  EXPECT_EQ(first.cellsComputed, 8u);
  EXPECT_EQ(first.truthsComputed, 2u);
  const StudySummary again = runStudy(a, dir / "out", opt);
  EXPECT_EQ(again.cellsReused, 8u);
  EXPECT_EQ(again.cellsComputed, 0u);
  EXPECT_EQ(again.truthsComputed, 0u);
  // hard's bias changes: its two cells (one per scene) are recomputed, nothing else.
  const StudySpec b = studyFrom(smallStudy("[3, 5]", "0.7"));
  const StudySummary changed = runStudy(b, dir / "out", opt);
  EXPECT_EQ(changed.cellsComputed, 2u);
  EXPECT_EQ(changed.cellsReused, 6u);
  EXPECT_EQ(changed.truthsComputed, 0u);
  // A new sweep value adds exactly its cells.
  const StudySpec c = studyFrom(smallStudy("[3, 5, 7]", "0.7"));
  const StudySummary grown = runStudy(c, dir / "out", opt);
  EXPECT_EQ(grown.cellsComputed, 2u);
  EXPECT_EQ(grown.cellsReused, 8u);
}

TEST(StudyRun, OnlyTheReportsRowsKeepImagesAndASingleRunKeepsTruthMasksInMemory) {
  const auto dir = test::freshTempDir("entries");
  StudyRunOptions opt;
  opt.quiet = true;
  opt.report = false;
  const StudySpec spec = studyFrom(smallStudy());
  (void)runStudy(spec, dir, opt);
  // Rows: on each of the 2 scenes, the first cell of each of the 3 algorithm entries;
  // pcf's second sweep value on each scene is not a row: 8 renders, 6 with images.
  const StudyPlan plan = planStudy(spec);
  const std::vector<char> rows = reportRows(plan);
  EXPECT_EQ(std::count(rows.begin(), rows.end(), 1), 6);
  std::size_t renders = 0, withImage = 0;
  for (std::size_t k = 0; k < plan.cells.size(); ++k) {
    const auto d = dir / "renders" / plan.cells[k].renderKey;
    ASSERT_TRUE(std::filesystem::exists(d / "render.json")) << d;
    ++renders;
    const bool image = std::filesystem::exists(d / "image.png");
    withImage += image;
    EXPECT_EQ(image, rows[k] != 0) << d;
  }
  EXPECT_EQ(renders, 8u);
  EXPECT_EQ(withImage, 6u);
  // afsm compares samples with the truth, but in the same run: no masks on disk.
  for (const PlannedTruth& t : plan.truths) {
    EXPECT_TRUE(t.masks);
    const auto j = nlohmann::json::parse(readFile(dir / "truths" / t.key / "truth.json"));
    EXPECT_EQ(j.at("masks_stored"), false);
    EXPECT_FALSE(std::filesystem::exists(dir / "truths" / t.key / "masks_L0.bin"));
  }
  // The report reuses every cell: the rows already have their images.
  opt.report = true;
  const StudySummary again = runStudy(spec, dir, opt);
  EXPECT_EQ(again.cellsComputed, 0u);
  EXPECT_EQ(again.truthsComputed, 0u);
  EXPECT_TRUE(std::filesystem::exists(dir / "report" / "index.html"));
}

TEST(StudyRun, TemporalInstabilityFromTheRunEqualsTheOneFromStoredBuffers) {
  // Three frames of an animated scene. The runner computes temporal instability
  // while the previous frame is in memory and stores it in the cell; aggregation
  // computes it from the stored buffers for cells without it (a resumed run).
  const auto dir = test::freshTempDir("temporal");
  StudyRunOptions opt;
  opt.quiet = true;
  opt.report = false;
  const StudySpec spec = studyFrom(R"({"name": "anim", "scenes": ["orbit_light"], "algorithms": ["hard", "pcss"],
    "frames": [0, 1, 2], "truth": {"algorithm": "reference", "samples": 16},
    "settings": {"resolution": [96, 72], "map_size": 128, "threads": 2}})");
  (void)runStudy(spec, dir, opt);
  const auto fromRun = nlohmann::json::parse(readFile(dir / "results.json"));
  std::size_t stored = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir / "cells")) {
    auto cell = nlohmann::json::parse(readFile(e.path()));
    if (cell.erase("temporal") == 0) continue;
    ++stored;
    test::writeFile(e.path(), cell.dump(2));
  }
  EXPECT_EQ(stored, 4u);  // frames 1 and 2 of both series
  opt.reuseOnly = true;
  (void)runStudy(spec, dir, opt);
  const auto fromDisk = nlohmann::json::parse(readFile(dir / "results.json"));
  ASSERT_EQ(fromRun["rows"].size(), 6u);
  ASSERT_EQ(fromDisk["rows"].size(), 6u);
  std::size_t compared = 0;
  for (std::size_t i = 0; i < 6; ++i) {
    const auto& a = fromRun["rows"][i]["temporal_instability"];
    const auto& b = fromDisk["rows"][i]["temporal_instability"];
    EXPECT_EQ(a, b) << i;
    if (fromRun["rows"][i]["frame"] == 0) {
      EXPECT_TRUE(a.is_null()) << i;
    } else {
      EXPECT_TRUE(a.is_number()) << i;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 4u);
}

TEST(StudyRun, ResultsHoldEveryCellAndLightAndTheClaimsAreEvaluated) {
  const auto dir = test::freshTempDir("results");
  StudyRunOptions opt;
  opt.quiet = true;
  opt.report = false;
  (void)runStudy(studyFrom(smallStudy()), dir, opt);
  const auto doc = nlohmann::json::parse(readFile(dir / "results.json"));
  EXPECT_EQ(doc["rows"].size(), 8u);  // 8 cells x 1 light
  for (const auto& row : doc["rows"]) {
    EXPECT_TRUE(row["rmse"].is_number());
    EXPECT_TRUE(row["shadow_ms"].is_number());
    EXPECT_FALSE(row["key"].get<std::string>().empty());
    if (row["algorithm"] == "afsm") EXPECT_GE(row["sample_agreement"].get<double>(), 0.999);
    else EXPECT_TRUE(row["sample_agreement"].is_null());
  }
  ASSERT_EQ(doc["claims"].size(), 2u);
  EXPECT_EQ(doc["claims"][0]["status"], "supported");
  EXPECT_EQ(doc["claims"][0]["details"].size(), 2u);  // one per scene
  const auto& table = doc["tables"][0];
  EXPECT_EQ(table["rows"][0]["paper"][0], 1.0);
  EXPECT_TRUE(table["rows"][0]["paper"][1].is_null());
  // The table's pcf row selects taps = 5 only: it equals that cell's RMSE.
  double pcf5 = -1;
  for (const auto& row : doc["rows"])
    if (row["algorithm"] == "pcf" && row["pcf.taps"] == "5" && row["scene"] == "analytic") pcf5 = row["rmse"];
  EXPECT_DOUBLE_EQ(table["rows"][1]["ours"]["rmse"][0].get<double>(), pcf5);
  // machine.json and the CSV are there.
  EXPECT_TRUE(nlohmann::json::parse(readFile(dir / "machine.json")).contains("hardware_threads"));
  EXPECT_NE(readFile(dir / "results.csv").find("penumbra_rmse"), std::string::npos);
}

TEST(StudyRun, RasterStatsColumnsWithNonSquareTiles) {
  const auto dir = test::freshTempDir("rasterstats");
  StudyRunOptions opt;
  opt.quiet = true;
  opt.report = false;
  (void)runStudy(studyFrom(R"({"name": "tiles_small", "scenes": ["analytic"], "algorithms": ["hard"],
    "sweep": [{"axis": "threads", "values": [1, 2]}, {"axis": "tile_size", "values": [8, [32, 8]]}],
    "truth": {"algorithm": "analytic"},
    "settings": {"resolution": [96, 72], "map_size": 128, "raster_stats": true}})"),
                 dir, opt);
  const auto doc = nlohmann::json::parse(readFile(dir / "results.json"));
  ASSERT_EQ(doc["rows"].size(), 4u);
  const auto& first = doc["rows"][0];
  for (const auto& row : doc["rows"]) {
    const bool wide = row["tile_size"] == "32x8";
    EXPECT_EQ(row["light.tile_w"], wide ? 32 : 8);
    EXPECT_EQ(row["light.tile_h"], 8);
    EXPECT_EQ(row["view.tile_w"], wide ? 32 : 8);
    EXPECT_EQ(row["light.tile_buffer_bytes"], (wide ? 32 : 8) * 8 * 4);  // a shadow map keeps depth alone: 4 B a pixel
    EXPECT_EQ(row["light.passes"], 1);
    // Tile shape and threads change neither the shadow nor the fragments.
    EXPECT_EQ(row["visibility_hash"], first["visibility_hash"]);
    EXPECT_EQ(row["view.fragments_tested"], first["view.fragments_tested"]);
    EXPECT_EQ(row["light.fragments_written"], first["light.fragments_written"]);
    EXPECT_GT(row["light.fragments_tested"].get<double>(), 0.0);
    EXPECT_TRUE(row["light.ms_raster"].is_number());
    // The memory model's depth map: binning writes plus one 4-byte store per texel.
    EXPECT_DOUBLE_EQ(row["gpu.depth.tiled_write"].get<double>(),
                     row["light.bin_entries"].get<double>() * 4 + row["light.triangles_binned"].get<double>() * 48 +
                         128.0 * 128.0 * 4);
  }
  EXPECT_NE(readFile(dir / "results.csv").find("light.overlap_factor"), std::string::npos);
  EXPECT_NE(errorOf(R"({"scenes": ["analytic"], "algorithms": ["hard"], "sweep": [{"axis": "tile_size", "values": [[32, 2]]}]})")
                .find("/sweep/0/values/0: tile sizes must be integers in [4, 256] or [width, height] pairs"),
            std::string::npos);
}

TEST(StudyMetrics, ArtifactsAreCountedAsConnectedRegionsOfAtLeastTheMinimumSize) {
  // 12 x 8 image, truth 0.5 everywhere; the algorithm is off by 0.3 in three
  // blobs: a 2 x 2 square, an L of 5 pixels touching only diagonally at one
  // corner pixel (8-connected: one region), and a single pixel; plus 0.05 noise.
  const int w = 12, h = 8;
  std::vector<float> ref(w * h, 0.5f), v(w * h, 0.55f);
  std::vector<std::uint8_t> cov(w * h, 1);
  auto set = [&](int x, int y) { v[y * w + x] = 0.8f; };
  set(1, 1), set(2, 1), set(1, 2), set(2, 2);          // 4 pixels
  set(6, 3), set(7, 3), set(8, 3), set(8, 4), set(9, 5);  // 5 pixels, (9,5) diagonal to (8,4)
  set(11, 7);                                           // 1 pixel
  const ArtifactCount a = countArtifacts(v, ref, cov, w, h, 0.1f, 4);
  EXPECT_EQ(a.regions, 2u);
  EXPECT_EQ(a.pixels, 9u);
  EXPECT_EQ(a.largest, 5u);
  EXPECT_EQ(countArtifacts(v, ref, cov, w, h, 0.1f, 1).regions, 3u);
  cov[9 * 0 + 11 + 7 * w] = 0;  // an uncovered pixel is never an artifact
  EXPECT_EQ(countArtifacts(v, ref, cov, w, h, 0.1f, 1).regions, 2u);
}

TEST(StudyMetrics, SampleAgreementAndCombinedVisibilityByHand) {
  // Two pixels, 70 samples (two words each); pixel 1 uncovered.
  std::vector<std::uint64_t> a = {0b1011, 0, 0xff, 0xff}, b = {0b0011, 1ull << 5, 0, 0};
  const std::vector<std::uint8_t> cov = {1, 0};
  // Pixel 0 differs in bit 3 and in sample 69 (word 1 bit 5): 2 of 70.
  EXPECT_DOUBLE_EQ(sampleAgreement(a, b, cov, 70, 2), 1.0 - 2.0 / 70.0);
  b[1] = 1ull << 6;  // sample 70 does not exist: ignored
  EXPECT_DOUBLE_EQ(sampleAgreement(a, b, cov, 70, 2), 1.0 - 1.0 / 70.0);
  // Two lights with weights 3 and 1 at pixel 0, none at pixel 1.
  const std::vector<float> v0 = {1.0f, 0.3f}, v1 = {0.0f, 0.7f}, w0 = {3.0f, 0.0f}, w1 = {1.0f, 0.0f};
  const std::vector<std::span<const float>> vis = {v0, v1}, wts = {w0, w1};
  const std::vector<float> c = combinedVisibility(vis, wts);
  EXPECT_FLOAT_EQ(c[0], 0.75f);
  EXPECT_FLOAT_EQ(c[1], 1.0f);  // no light reaches it: lit by convention
}

/// analytic_overlap's overlap region worked out from its geometry (0.8 x 0.8 squares
/// "upper" at (-0.3, 2.5, 0) and "lower" at (0.3, 0.6, 0.1) over the ground): ground
/// point p is in it when, for both squares, the ray from p to some sample (or along
/// it, for directions) crosses the square. Returns the pixels in it and the pixels
/// where `region` differs.
std::pair<std::size_t, std::size_t> overlapAgainstGeometry(const FrameOutput& f, const std::vector<std::uint8_t>& region,
                                                           const std::vector<glm::vec3>& samples,
                                                           bool directions = false) {
  struct Square {
    double cx, cz, y;
  };
  const Square squares[2] = {{-0.3, 0.0, 2.5}, {0.3, 0.1, 0.6}};
  std::size_t inRegion = 0, mismatch = 0;
  for (std::size_t p = 0; p < f.view.samples.size(); ++p) {
    const ViewSample& s = f.view.samples[p];
    bool expected = false;
    if (s.covered() && f.scene.objects[s.objectId].name == "ground") {
      int shadowers = 0;
      for (const Square& q : squares) {
        bool any = false;
        for (const glm::vec3& l : samples) {
          const glm::dvec3 d = directions ? glm::dvec3(l) : glm::dvec3(l) - glm::dvec3(s.wsPos);
          const double t = (q.y - s.wsPos.y) / d.y;
          const double x = s.wsPos.x + t * d.x, z = s.wsPos.z + t * d.z;
          any = any || (std::abs(x - q.cx) <= 0.4 && std::abs(z - q.cz) <= 0.4);
        }
        shadowers += any;
      }
      expected = shadowers == 2;
    }
    inRegion += expected;
    mismatch += expected != (region[p] != 0);
  }
  return {inRegion, mismatch};
}

TEST(StudyMetrics, TheOverlapRegionMatchesTheGeometryOfTwoOccluders) {
  // analytic_overlap: a 1 x 1 light at y = 4 facing down, 0.8 x 0.8 occluders
  // "upper" at (-0.3, 2.5, 0) and "lower" at (0.3, 0.6, 0.1), ground at y = 0. Object
  // k shadows ground point p when a segment from p to a light sample crosses k's
  // square; the overlap is where both do. Computed here from the geometry.
  Scene scene = loadScene(test::builtinScene("analytic_overlap"));
  scene.camera.width = 160;
  scene.camera.height = 120;
  auto algo = makeAlgorithm("reference", {{"samples", "16"}});
  FrameRenderer renderer(test::tiledOptions(32, 2));
  const FrameOutput& f = renderer.render(scene, 0, *algo.algorithm);
  const auto overlap = overlapRegions(f, 16, 0);
  ASSERT_EQ(overlap.size(), 1u);
  const Light& light = f.scene.lights[0];
  const std::vector<glm::vec3> samples =
      LightSampleSet({16, SamplePattern::Jittered, 0, false}, 0).worldPositions(light.emitter());
  const auto [inRegion, mismatch] = overlapAgainstGeometry(f, overlap[0], samples);
  EXPECT_GT(inRegion, 150u);  // 259 at 160 x 120
  EXPECT_LE(mismatch, inRegion / 50) << "of " << inRegion;  // edge ties only (ray offset, float)
  RecordProperty("overlap_pixels", static_cast<int>(inRegion));
  RecordProperty("mismatches", static_cast<int>(mismatch));
}

TEST(StudyMetrics, TheOverlapRegionUnderASunMatchesTheGeometryOfTwoOccluders) {
  // The same occluders under a sun (4 degrees across, low towards -x, so that both
  // squares' shadows fall around x = 0.49 and overlap): a sample is
  // a direction w towards the sun, and the ray from ground point p is p + t w with no
  // end. (The overlap's rays once took a direction for a point, q - origin.)
  Scene scene = loadScene(test::builtinScene("analytic_overlap"));
  scene.camera.width = 160;
  scene.camera.height = 120;
  Light& sun = scene.lights[0];
  sun.shape = LightShape::Directional;
  sun.wsLookAt.reset();
  sun.wsNormal = glm::normalize(glm::vec3(0.316f, -1.0f, 0.0f));  // travel: down, towards +x
  sun.angularDiameterDeg = 4.0f;
  auto algo = makeAlgorithm("reference", {{"samples", "16"}});
  FrameRenderer renderer(test::tiledOptions(32, 2));
  const FrameOutput& f = renderer.render(scene, 0, *algo.algorithm);
  const auto overlap = overlapRegions(f, 16, 0);
  ASSERT_EQ(overlap.size(), 1u);
  const std::vector<glm::vec3> dirs =
      LightSampleSet({16, SamplePattern::Jittered, 0, false}, 0).worldPositions(f.scene.lights[0].emitter());
  for (const glm::vec3& w : dirs) ASSERT_GT(w.y, 0.0f) << "a direction towards a sun above";
  const auto [inRegion, mismatch] = overlapAgainstGeometry(f, overlap[0], dirs, /*directions=*/true);
  EXPECT_GT(inRegion, 100u);
  EXPECT_LE(mismatch, inRegion / 50) << "of " << inRegion;  // edge ties only (ray offset, float)
  RecordProperty("overlap_pixels", static_cast<int>(inRegion));
}

TEST(StudyReport, TheCropIsTheWindowOfLargestPenumbraError) {
  const int w = 40, h = 30;
  std::vector<float> err(w * h, 0.01f);
  std::vector<std::uint8_t> pen(w * h, 1);
  for (int y = 20; y < 26; ++y)
    for (int x = 28; x < 34; ++x) err[y * w + x] = 1.0f;
  // A larger error outside the penumbra does not count.
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 6; ++x) {
      err[y * w + x] = 5.0f;
      pen[y * w + x] = 0;
    }
  const CropWindow c = largestErrorWindow(err, pen, w, h, 8);
  EXPECT_EQ(c.size, 8);
  EXPECT_LE(c.x, 28);
  EXPECT_GE(c.x + 8, 34);
  EXPECT_LE(c.y, 20);
  EXPECT_GE(c.y + 8, 26);
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

TEST(StudyShards, AssignmentIsDisjointCompleteDeterministicAndBalanced) {
  std::vector<double> costs;
  for (int i = 0; i < 37; ++i) costs.push_back(1.0 + (i * 7919 % 13));
  for (int n : {1, 2, 3, 5, 37, 50}) {
    const std::vector<int> a = shardAssignment(costs, n), b = shardAssignment(costs, n);
    EXPECT_EQ(a, b);
    std::vector<double> load(n, 0.0);
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_GE(a[i], 0);
      ASSERT_LT(a[i], n);  // every item in exactly one shard
      load[a[i]] += costs[i];
    }
    // Greedy LPT: no shard exceeds the mean by more than the largest item.
    double total = 0.0, largest = 0.0;
    for (double c : costs) {
      total += c;
      largest = std::max(largest, c);
    }
    EXPECT_LE(*std::max_element(load.begin(), load.end()), total / n + largest) << n << " shards";
  }
}

TEST(StudyShards, AnyShardCountGivesTheResultsOfAWholeRun) {
  const auto dir = test::freshTempDir("shards");
  const StudySpec spec = studyFrom(smallStudy());
  StudyRunOptions whole;
  whole.quiet = true;
  whole.report = false;
  (void)runStudy(spec, dir / "whole", whole);
  const std::string expected = withoutTimings(dir / "whole" / "results.csv");
  const std::size_t cells = planStudy(spec).cells.size();
  for (int n : {1, 2, 3, static_cast<int>(cells)}) {
    for (StudyStage stage : {StudyStage::All, StudyStage::Cells}) {
      std::string leaf = "n";  // built in steps: GCC 12's -Wrestrict misreads "n" + to_string(n) + ...
      leaf += std::to_string(n);
      leaf += stage == StudyStage::All ? "all" : "staged";
      const auto out = dir / leaf;
      std::size_t computed = 0;
      if (stage == StudyStage::Cells)
        for (int i = 0; i < n; ++i) {  // first the truths, as a cluster's first array does
          StudyRunOptions o = whole;
          o.stage = StudyStage::Truths;
          o.shard = {i, n};
          (void)runStudy(spec, out, o);
        }
      for (int i = 0; i < n; ++i) {
        StudyRunOptions o = whole;
        o.stage = stage;
        o.shard = {i, n};
        const StudySummary s = runStudy(spec, out, o);
        computed += s.cellsComputed;
        EXPECT_EQ(s.truthsComputed, 0u + (stage == StudyStage::All ? s.truthsComputed : 0u));
      }
      EXPECT_EQ(computed, cells) << n << " shards: the shards are disjoint and cover the study";
      StudyRunOptions agg = whole;
      agg.reuseOnly = true;
      const StudySummary s = runStudy(spec, out, agg);
      EXPECT_EQ(s.cellsComputed, 0u);
      EXPECT_EQ(withoutTimings(out / "results.csv"), expected) << n << " shards";
    }
  }
  // --reuse-only on an incomplete directory names what is missing.
  StudyRunOptions o = whole;
  o.shard = {0, 2};
  (void)runStudy(spec, dir / "half", o);
  StudyRunOptions agg = whole;
  agg.reuseOnly = true;
  try {
    (void)runStudy(spec, dir / "half", agg);
    ADD_FAILURE() << "reuse-only accepted an incomplete study";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cells of study 'small' are not in"), std::string::npos) << e.what();
  }
}

TEST(StudyShards, AShardKilledMidWayAndRerunLosesAndDuplicatesNothing) {
  const auto dir = test::freshTempDir("shardkill");
  test::writeFile(dir / "small.json", smallStudy());
  const std::string study = "study '" + (dir / "small.json").string() + "' --no-report -q --out '" +
                            (dir / "out").string() + "'";
  ASSERT_EQ(runCliStatus(study, ""), 0);  // a whole run, for the expected results
  const std::string expected = withoutTimings(dir / "out" / "results.csv");
  std::filesystem::remove_all(dir / "out");
  EXPECT_EQ(runCliStatus(study + " --shard 0/2", "PENUMBRA_TEST_KILL_AFTER_CELLS=1"), 128 + 9);
  EXPECT_EQ(runCliStatus(study + " --shard 0/2"), 0);
  EXPECT_EQ(runCliStatus(study + " --shard 1/2"), 0);
  EXPECT_EQ(runCliStatus(study + " --reuse-only"), 0);
  EXPECT_EQ(withoutTimings(dir / "out" / "results.csv"), expected);
  std::size_t entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir / "out" / "cells")) entries += e.path().extension() == ".json";
  EXPECT_EQ(entries, planStudy(studyFrom(smallStudy())).cells.size());  // nothing duplicated, nothing lost
}

/// Bit patterns of an image file's pixels: NaN (no surface in an AOV) must compare equal to itself.
std::vector<std::uint32_t> pixels(const std::filesystem::path& p) {
  const std::vector<float> data = readImage(p).data;
  std::vector<std::uint32_t> bits(data.size());
  if (!data.empty()) std::memcpy(bits.data(), data.data(), data.size() * sizeof(float));
  return bits;
}

TEST(RenderBands, MergedBandsEqualAWholeRenderForEveryAlgorithm) {
  const auto dir = test::freshTempDir("bands");
  for (const AlgorithmInfo& a : algorithmRegistry()) {
    // The analytic scene's rect light, or a sun for the methods made for directional lights.
    const std::string scene = (a.lights & kAreaLights) ? "analytic" : "sun_ground";
    const std::string base = "render " + scene + " -q --resolution 72x54 --map-size 128 --algo " + a.name +
                             (a.name == "reference" || a.name == "afsm" || a.name == "bitmask"
                                  ? " --param samples=16 --param dump_masks=true"
                                  : "") +
                             (a.name == "pcss" || a.name == "vsm" ? " --aov" : "");
    const auto root = dir / a.name;
    ASSERT_EQ(runCliStatus(base + " --out '" + (root / "whole").string() + "'"), 0) << a.name;
    std::string bands;
    for (int i = 0; i < 3; ++i) {
      const auto b = root / ("band" + std::to_string(i));
      ASSERT_EQ(runCliStatus(base + " --shard " + std::to_string(i) + "/3 --out '" + b.string() + "'"), 0);
      bands += " '" + b.string() + "'";
    }
    ASSERT_EQ(runCliStatus("merge --out '" + (root / "merged").string() + "'" + bands), 0) << a.name;
    const auto whole = nlohmann::json::parse(readFile(root / "whole" / "stats.json"));
    const auto merged = nlohmann::json::parse(readFile(root / "merged" / "stats.json"));
    EXPECT_EQ(merged["visibility_hash"], whole["visibility_hash"]) << a.name;
    EXPECT_EQ(readFile(root / "merged" / "image.png"), readFile(root / "whole" / "image.png")) << a.name;
    for (const char* f : {"visibility.exr", "position.exr", "normal.exr", "aovs.exr"}) {
      if (!std::filesystem::exists(root / "whole" / f)) continue;
      EXPECT_EQ(pixels(root / "merged" / f), pixels(root / "whole" / f)) << a.name << " " << f;
    }
    if (std::filesystem::exists(root / "whole" / "occlusion_masks.bin")) {
      EXPECT_EQ(readFile(root / "merged" / "occlusion_masks.bin"), readFile(root / "whole" / "occlusion_masks.bin"))
          << a.name;
    }
  }
  // Bands written with --reproducible (no timings) merge too, into a finished folder
  // with its marker; merged twice, the same bytes.
  {
    const auto root = dir / "reproducible";
    const std::string base = "render two_objects -q --resolution 72x54 --map-size 128 --algo pcss --reproducible";
    std::string bands;
    for (int i = 0; i < 3; ++i) {
      const auto b = root / ("band" + std::to_string(i));
      ASSERT_EQ(runCliStatus(base + " --shard " + std::to_string(i) + "/3 --out '" + b.string() + "'"), 0);
      bands += " '" + b.string() + "'";
    }
    ASSERT_EQ(runCliStatus(base + " --out '" + (root / "whole").string() + "'"), 0);
    for (const char* out : {"m1", "m2"}) {
      const auto r = test::runCli("merge --out '" + (root / out).string() + "'" + bands);
      ASSERT_EQ(r.exitCode, 0) << r.err;
      EXPECT_TRUE(std::filesystem::exists(root / out / kOutputMarker)) << out;
    }
    EXPECT_EQ(readFile(root / "m1" / "stats.json"), readFile(root / "m2" / "stats.json"));
    const auto merged = nlohmann::json::parse(readFile(root / "m1" / "stats.json"));
    EXPECT_EQ(merged["visibility_hash"], nlohmann::json::parse(readFile(root / "whole" / "stats.json"))["visibility_hash"]);
    EXPECT_FALSE(merged["merged_from"][0].contains("timings_ms"));
  }
  // Bands of different renders are refused, and leave no output folder.
  const auto other = dir / "other";
  ASSERT_EQ(runCliStatus("render cube -q --resolution 72x54 --shard 1/3 --out '" + other.string() + "'"), 0);
  const auto r = test::runCli("merge --out '" + (dir / "bad").string() + "' '" + (dir / "hard" / "band0").string() +
                              "' '" + other.string() + "' '" + (dir / "hard" / "band2").string() + "'");
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("a band of another render"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "bad"));
}

}  // namespace
}  // namespace penumbra
