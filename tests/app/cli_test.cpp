// The penumbra binary: outputs, stats.json, help, and the exit-code-2 contract
// for bad input (one line on stderr, no output that looks complete).
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <fstream>
#include <sstream>
#include <string>
#include <tuple>

#include <nlohmann/json.hpp>

#include "test_support.h"

namespace penumbra {
namespace {

using test::runCli;

std::string q(const std::filesystem::path& p) {
  std::string s = "'";  // built up, not "'" + ...: GCC 12 -Wrestrict false positive (PR 105329)
  s += p.string();
  s += "'";
  return s;
}

int lineCount(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

TEST(Cli, TileFlagSetsEveryPassAndTheLightFlagOnlyTheLightPasses) {
  // Defaults: 128 for both (RenderOptions); each pass reports the tile it was drawn
  // with. --light-tile-size overrides --tile-size for the light passes only.
  for (const auto& [flags, view, light] :
       {std::tuple{std::string(""), 128, 128}, {std::string("--tile-size 16 --light-tile-size 64"), 16, 64},
        {std::string("--light-tile-size 32x8"), 128, 0}}) {
    const auto out = test::freshTempDir("render_tiles");
    const auto r = runCli("render analytic --algo hard " + flags + " --out " + q(out));
    ASSERT_EQ(r.exitCode, 0) << flags << ": " << r.err;
    std::ifstream in(out / "stats.json");
    const auto stats = nlohmann::json::parse(in);
    const auto lightTile = light ? nlohmann::json::array({light, light}) : nlohmann::json::array({32, 8});
    EXPECT_EQ(stats["tile"], nlohmann::json::array({view, view})) << flags;
    EXPECT_EQ(stats["light_tile"], lightTile) << flags;
    EXPECT_EQ(stats["raster"]["lights"][0]["passes"][0]["tile"], lightTile) << flags;
    EXPECT_EQ(stats["raster"]["view"]["tile"], nlohmann::json::array({view, view})) << flags;
  }
}

TEST(Cli, RenderWritesEveryOutputWithConsistentStats) {
  const auto out = test::freshTempDir("render");
  const auto r = runCli("render analytic --algo hard --param bias=0.7 --tile-size 16 --threads 2 --out " + q(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* f : {"image.png", "visibility.exr", "position.exr", "normal.exr", "stats.json"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  std::ifstream in(out / "stats.json");
  const auto stats = nlohmann::json::parse(in);
  EXPECT_EQ(stats["algorithm"]["name"], "hard");
  EXPECT_EQ(stats["algorithm"]["params"]["bias"], "0.7");
  EXPECT_EQ(stats["tile_size"], 16);
  EXPECT_EQ(stats["tile"], nlohmann::json::array({16, 16}));
  EXPECT_EQ(stats["light_tile"], nlohmann::json::array({16, 16}));  // --tile-size sets every pass's tile
  EXPECT_EQ(stats["raster"]["lights"][0]["passes"][0]["tile"], nlohmann::json::array({16, 16}));
  EXPECT_EQ(stats["threads"], 2);
  EXPECT_EQ(stats["frame"], 0);
  EXPECT_EQ(stats["resolution"], nlohmann::json::array({640, 480}));
  EXPECT_EQ(stats["triangles"], 4);  // two quads
  for (const char* k : {"view_raster", "light_raster", "shadow", "shade", "total", "scene_load", "wall_including_io"})
    EXPECT_TRUE(stats["timings_ms"].contains(k)) << k;
  EXPECT_TRUE(stats["scene"]["content_hash"].get<std::string>().rfind("fnv1a64:", 0) == 0);
  EXPECT_TRUE(stats.contains("git_revision"));
  EXPECT_EQ(stats["raster"]["view"]["triangles_in"], 4);

  // visibility.exr: one float channel per light named V0; background pixels hold 1.
  auto img = OIIO::ImageInput::open((out / "visibility.exr").string());
  ASSERT_TRUE(img);
  const OIIO::ImageSpec& spec = img->spec();
  EXPECT_EQ(spec.nchannels, 1);
  EXPECT_EQ(spec.channelnames[0], "V0");
  std::vector<float> v(static_cast<std::size_t>(spec.width) * spec.height);
  ASSERT_TRUE(img->read_image(0, 0, 0, 1, OIIO::TypeDesc::FLOAT, v.data()));
  int dark = 0;
  for (float x : v) {
    EXPECT_TRUE(x == 0.0f || x == 1.0f);  // hard shadows are binary
    dark += x == 0.0f;
  }
  EXPECT_GT(dark, 1000);  // the occluder's shadow is on the ground
}

TEST(Cli, SameInputsGiveIdenticalVisibilityAcrossTileSizesAndThreads) {
  std::string first;
  int run = 0;
  for (const char* opts : {"--tile-size 8 --threads 1", "--tile-size 64 --threads 2", "--tile-size 32x8 --threads 2"}) {
    const auto out = test::freshTempDir("det" + std::to_string(run++));
    ASSERT_EQ(runCli(std::string("render two_objects -q ") + opts + " --out " + q(out)).exitCode, 0);
    std::ifstream in(out / "stats.json");
    const std::string h = nlohmann::json::parse(in)["visibility_hash"];
    if (first.empty()) first = h;
    EXPECT_EQ(h, first) << opts;
  }
}

TEST(Cli, HelpAndListingsSucceed) {
  EXPECT_EQ(runCli("--help").exitCode, 0);
  EXPECT_EQ(runCli("render --help").exitCode, 0);
  const auto scenes = runCli("scenes");
  EXPECT_EQ(scenes.exitCode, 0);
  for (const char* s : {"analytic", "bunny", "cube", "dynamic", "mobile_sponza", "mobile_dragon", "mobile_bunny"})
    EXPECT_NE(scenes.out.find(s), std::string::npos) << s;
  const auto algos = runCli("algos");
  EXPECT_EQ(algos.exitCode, 0);
  EXPECT_NE(algos.out.find("hard.slope_bias"), std::string::npos);
}

/// Bad input: exit code 2, exactly one line on stderr containing `needle`, and no stats.json.
void expectBadInput(const std::string& args, const std::string& needle) {
  const auto out = test::freshTempDir("bad");
  const auto r = runCli(args + " --out " + q(out / "o"));
  EXPECT_EQ(r.exitCode, 2) << args << "\n" << r.err;
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << "'" << needle << "' not in: " << r.err;
  EXPECT_FALSE(std::filesystem::exists(out / "o" / "stats.json"));
  EXPECT_FALSE(std::filesystem::exists(out / "o" / "image.png"));
}

TEST(Cli, BadInputExitsWithCode2AndOneLine) {
  const auto dir = test::freshTempDir("inputs");
  test::writeFile(dir / "broken.json", "{\"camera\": [1,2,\n");
  expectBadInput("render " + q(dir / "broken.json"), "broken.json:2:");
  test::writeFile(dir / "nomesh.json", R"({"camera": {"position": [0,1,5], "look_at": [0,0,0]},
    "objects": [{"mesh": "missing.ply"}], "lights": [{"type": "spot", "fov_deg": 60, "position": [0,3,0], "look_at": [0,0,0]}]})");
  expectBadInput("render " + q(dir / "nomesh.json"), "not found");
  test::writeFile(dir / "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 5\n");
  test::writeFile(dir / "badmesh.json", R"({"camera": {"position": [0,1,5], "look_at": [0,0,0]},
    "objects": [{"mesh": "bad.obj"}], "lights": [{"type": "spot", "fov_deg": 60, "position": [0,3,0], "look_at": [0,0,0]}]})");
  expectBadInput("render " + q(dir / "badmesh.json"), "bad.obj");
  expectBadInput("render no_such_scene", "no built-in scene");
  expectBadInput("render analytic --algo nope", "unknown algorithm");
  expectBadInput("render analytic --param hard.nope=1", "unknown parameter");
  expectBadInput("render analytic --param bias=x", "expected a number");
  expectBadInput("render analytic --tile-size 3", "tile-size");
  expectBadInput("render analytic --tile-size 300", "tile-size");
  expectBadInput("render analytic --frame 1", "out of range");
  expectBadInput("render analytic --threads -1", "threads");
  expectBadInput("render analytic --cull sideways", "cull");
  expectBadInput("render analytic --bogus", "bogus");
  // Library errors are worded with the flags the user typed.
  expectBadInput("render analytic --tile-size 3", "--tile-size 3: must be in [4, 256]");
  expectBadInput("render analytic --tile-size 32x3", "--tile-size 32x3: the tile height must be in [4, 256]");
  expectBadInput("render analytic --tile-size 8y8", "--tile-size 8y8: expected WIDTHxHEIGHT or N");
  expectBadInput("render analytic --light-tile-size 2", "--light-tile-size 2: must be in [4, 256]");
  expectBadInput("render analytic --light-tile-size 64x512", "--light-tile-size 64x512: the tile height must be in [4, 256]");
  expectBadInput("render analytic --param bias=-1", "--param hard.bias=-1: out of range");
  // A parameter given twice, in either form, is refused (it used to be last-one-wins).
  expectBadInput("render analytic --param bias=1 --param hard.bias=2",
                 "--param hard.bias=2: sets 'bias' of 'hard' again (already 1): give each parameter once");
  expectBadInput("compare analytic --algos hard,pcf --param pcf.taps=3 --param pcf.taps=5",
                 "--param pcf.taps=5: sets 'taps' of 'pcf' again (already 3)");
  expectBadInput("render analytic --algo nope", "--algo nope: unknown algorithm");
  expectBadInput("render analytic --map-size 0x5", "--map-size 0x5");
  expectBadInput("render analytic --resolution 20000x10", "--resolution 20000x10");
  expectBadInput("render analytic --resolution wide", "expected WIDTHxHEIGHT");
  expectBadInput("render analytic --resolution 640",
                 "expected WIDTHxHEIGHT, e.g. 1280x720 (640x640 for a square image)");
  expectBadInput("compare analytic --algos hard --resolution 640", "--resolution 640");
  expectBadInput("compare analytic --algos hard --param truth.samples=64 --reference-samples 256",
                 "--reference-samples 256: conflicts with the truth's samples=64");
  expectBadInput("compare analytic --algos hard --reference analytic --reference-samples 16",
                 "--reference-samples 16: the analytic ground truth is exact visibility and takes no samples");
  expectBadInput("render analytic --algo afsm --param afsm.lut_angles=9", "--param afsm.lut_angles=9: must be even");
  expectBadInput("render analytic --algo afsm --param afsm.samples=100", "--param afsm.samples=100: must be one of");
  expectBadInput("render analytic --algo afsm --param afsm.rotate=true", "--param afsm.rotate=true");
  expectBadInput("compare analytic --algos hard@a --param hard@a.bias=-2", "--param hard@a.bias=-2");
  expectBadInput("compare analytic --algos hard,nope", "--algos nope: unknown algorithm");
  expectBadInput("compare analytic --algos 'hard@x/../../d'", "--algos hard@x/../../d");
}

TEST(Cli, ResolutionAndMapSizeOverrideTheSceneFile) {
  const auto out = test::freshTempDir("override");
  const auto r = runCli("render analytic -q --resolution 160x90 --map-size 256x128 --out " + q(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::ifstream in(out / "stats.json");
  const auto stats = nlohmann::json::parse(in);
  EXPECT_EQ(stats["resolution"], nlohmann::json::array({160, 90}));
  const auto& pass = stats["raster"]["lights"][0]["passes"][0];
  EXPECT_EQ(pass["label"], "map");
  EXPECT_EQ(pass["resolution"], nlohmann::json::array({256, 128}));
  EXPECT_EQ(pass["raster"]["tiles"], nlohmann::json::array({2, 1}));  // the light passes' 128-pixel tiles
  auto img = OIIO::ImageInput::open((out / "image.png").string());
  ASSERT_TRUE(img);
  EXPECT_EQ(img->spec().width, 160);
  EXPECT_EQ(img->spec().height, 90);
}

TEST(Cli, AlgorithmsThatReadNoMapDrawNone) {
  const auto out = test::freshTempDir("mapless");
  ASSERT_EQ(runCli("render analytic -q --algo reference --param samples=16 --out " + q(out)).exitCode, 0);
  std::ifstream in(out / "stats.json");
  const auto stats = nlohmann::json::parse(in);
  EXPECT_TRUE(stats["raster"]["lights"][0]["passes"].empty());
  EXPECT_EQ(stats["timings_ms"]["light_raster"], 0.0);
}

TEST(Cli, StudyListsBuiltinsAndRejectsBadStudiesWithOneLine) {
  const auto list = runCli("study --list");
  EXPECT_EQ(list.exitCode, 0);
  for (const char* s : {"quick", "s0", "mobile", "afsm"}) EXPECT_NE(list.out.find(s), std::string::npos) << s;
  const auto dir = test::freshTempDir("studies");
  test::writeFile(dir / "bad.json", R"({"scenes": ["cube"], "algorithms": [{"algorithm": "pcf", "params": {"taps": 2.5}}]})");
  expectBadInput("study " + q(dir / "bad.json"), "bad.json: /algorithms/0/params/taps: expected an integer");
  expectBadInput("study no_such_study", "no built-in study of that name");
  expectBadInput("study quick --scale 0", "--scale 0");
  // Nothing was run: no results.
  EXPECT_FALSE(std::filesystem::exists(dir / "o" / "results.csv"));
}

TEST(Docs, AlgorithmTablesMatchTheRegistry) {
  // docs/algorithms.md embeds `penumbra algos --markdown` between two markers
  // (scripts/gen-algorithm-docs.sh rewrites it).
  std::ifstream f(std::filesystem::path(PENUMBRA_SOURCE_DIR) / "docs" / "algorithms.md");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string doc = ss.str();
  const auto begin = doc.find('\n', doc.find("<!-- BEGIN generated"));
  const auto end = doc.find("<!-- END generated -->");
  ASSERT_NE(begin, std::string::npos);
  ASSERT_NE(end, std::string::npos);
  const auto r = runCli("algos --markdown");
  ASSERT_EQ(r.exitCode, 0);
  EXPECT_EQ(doc.substr(begin + 1, end - begin - 1), r.out)
      << "docs/algorithms.md is out of date: run scripts/gen-algorithm-docs.sh";
}

TEST(Cli, AliasesSelectTheSameAlgorithm) {
  const auto a = test::freshTempDir("alias"), b = test::freshTempDir("canonical");
  ASSERT_EQ(runCli("render analytic -q --resolution 64x48 --algo csm --out " + q(a)).exitCode, 0);
  ASSERT_EQ(runCli("render analytic -q --resolution 64x48 --algo convolution --out " + q(b)).exitCode, 0);
  std::ifstream fa(a / "stats.json"), fb(b / "stats.json");
  const auto ja = nlohmann::json::parse(fa), jb = nlohmann::json::parse(fb);
  EXPECT_EQ(ja["algorithm"]["name"], "convolution");
  EXPECT_EQ(ja["visibility_hash"], jb["visibility_hash"]);
  EXPECT_NE(runCli("algos").out.find("alias: csm"), std::string::npos);
}

TEST(Cli, AFailedRenderNeverLeavesADirectoryBehind) {
  // The error is found after rendering started (analytic rejects the scene when it
  // starts the frame): no output directory, no staging directory, no temporary.
  const auto root = test::freshTempDir("late");
  const auto r = runCli("render two_objects -q --algo analytic --out " + q(root / "out"));
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_FALSE(std::filesystem::exists(root / "out"));
  EXPECT_TRUE(std::filesystem::is_empty(root));
}

std::vector<std::string> csvLines(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  std::string l;
  while (std::getline(in, l)) lines.push_back(l);
  return lines;
}

TEST(Cli, CompareWritesOutputsMetricsAndSheet) {
  const auto out = test::freshTempDir("compare");
  const auto r = runCli("compare analytic -q --algos hard,reference --reference analytic "
                        "--param reference.samples=64 --out " + q(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* f : {"metrics.csv", "metrics.json", "sheet.png", "truth/visibility.exr", "truth/stats.json",
                        "hard/error.png", "hard/image.png", "hard/visibility.exr", "hard/stats.json",
                        "reference/error.png", "reference/stats.json"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  const auto lines = csvLines(out / "metrics.csv");
  ASSERT_EQ(lines.size(), 3u);  // header + 2 algorithms x 1 light x 1 frame
  for (const char* col : {"rmse", "mae", "max_abs", "p99_abs", "umbra_rmse", "lit_rmse", "penumbra_rmse", "light_leak",
                          "over_darkening", "temporal_instability", "shadow_ms", "total_ms"})
    EXPECT_NE(lines[0].find(col), std::string::npos) << col;
  std::ifstream in(out / "metrics.json");
  const auto doc = nlohmann::json::parse(in);
  const auto& rows = doc["rows"];
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0]["algorithm"], "hard");
  EXPECT_EQ(rows[1]["algorithm"], "reference");
  // Against the exact answer, 64 rays per pixel beat a hard shadow everywhere that matters.
  EXPECT_LT(rows[1]["penumbra_rmse"].get<double>(), rows[0]["penumbra_rmse"].get<double>() / 5.0);
  EXPECT_GT(rows[0]["over_darkening"].get<double>(), 0.0);
  EXPECT_GT(rows[0]["light_leak"].get<double>(), 0.0);
  EXPECT_TRUE(rows[0]["temporal_instability"].is_null());  // one frame only
}

TEST(Cli, CompareDrawsEveryAlgorithmWithTheTilesItWasGiven) {
  // compare forwards --tile-size and --light-tile-size to every algorithm's frames,
  // as render does: each algorithm's stats report the tiles its passes were drawn with.
  const auto out = test::freshTempDir("compare_tiles");
  const auto r = runCli("compare analytic -q --algos hard,pcf --reference analytic --tile-size 16 "
                        "--light-tile-size 64x32 --out " + q(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* algo : {"hard", "pcf"}) {
    std::ifstream in(out / algo / "stats.json");
    ASSERT_TRUE(in) << algo;
    const auto stats = nlohmann::json::parse(in);
    EXPECT_EQ(stats["tile"], nlohmann::json::array({16, 16})) << algo;
    EXPECT_EQ(stats["light_tile"], nlohmann::json::array({64, 32})) << algo;
    EXPECT_EQ(stats["raster"]["view"]["tile"], nlohmann::json::array({16, 16})) << algo;
    EXPECT_EQ(stats["raster"]["lights"][0]["passes"][0]["tile"], nlohmann::json::array({64, 32})) << algo;
  }
}

TEST(Cli, CompareVariantsAndFrameRangesWithTemporalInstability) {
  const auto dir = test::freshTempDir("anim");
  // The analytic scene with its occluder sliding along x over 3 frames.
  std::ifstream src(test::builtinScene("analytic"));
  std::string text((std::istreambuf_iterator<char>(src)), std::istreambuf_iterator<char>());
  text.replace(text.rfind('}'), 1, R"(, "animation": {"frames": 3, "tracks": [{"target": "object:occluder",
      "keys": [{"frame": 0, "translate": [0, 2, 0]}, {"frame": 2, "translate": [0.2, 2, 0]}]}]}})");
  test::writeFile(dir / "moving.json", text);
  const auto out = dir / "out";
  const auto r = runCli("compare " + q(dir / "moving.json") + " -q --algos hard@tight,hard@loose --reference analytic "
                        "--param hard@tight.bias=0.1 --param hard@loose.bias=5 --frames 0:2 --out " + q(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(out / "hard@tight" / "frame_0002" / "error.png"));
  std::ifstream in(out / "metrics.json");
  const auto doc = nlohmann::json::parse(in);
  ASSERT_EQ(doc["rows"].size(), 6u);  // 2 variants x 1 light x 3 frames
  int withTemporal = 0;
  for (const auto& row : doc["rows"]) {
    if (row["frame"] == 0) EXPECT_TRUE(row["temporal_instability"].is_null());
    else withTemporal += row["temporal_instability"].get<double>() > 0.0;
    EXPECT_NE(row["params"].get<std::string>().find(row["algorithm"] == "hard@tight" ? "bias=0.1" : "bias=5"),
              std::string::npos);
  }
  EXPECT_EQ(withTemporal, 4);  // hard shadows snap from texel to texel as the occluder moves
}

TEST(Cli, CompareRejectsBadRequestsBeforeWritingAnything) {
  expectBadInput("compare analytic --algos ,", "--algos ,: give at least one algorithm");
  expectBadInput("compare analytic --algos hard,hard", "--algos hard: listed twice");
  expectBadInput("compare analytic --algos hard --param pcss.x=1",
                 "--param pcss.x=1: 'pcss' is not one of the compared algorithms (hard) nor 'truth'");
  expectBadInput("compare analytic --algos hard --param bias=1", "--param bias=1: expected algo.key=value");
  expectBadInput("compare analytic --algos hard --frames 0:3", "--frames 0:3: out of range");
  expectBadInput("compare analytic --algos hard --reference-samples 100",
                 "--reference-samples 100: must be 1, 16, 64, 128, 256, 1024 or 4096");
  expectBadInput("compare analytic --algos hard --reference bogus", "--reference: bogus not in");
  PENUMBRA_REQUIRE_MESHES();
  expectBadInput("compare cube --algos hard --reference analytic", "analytic");
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

TEST(Cli, ALocalLightWithAnOrthographicMapGetsANoteAndOthersNone) {
  // The map-based algorithms treat such a light as directional; the reference does
  // not. The run succeeds, with one note naming the light; a perspective map, and a
  // sun (always orthographic), get none.
  const auto dir = test::freshTempDir("ortho_note");
  const std::string scene = R"({"camera": {"position": [0, 5, 6], "look_at": [0, 0, 0], "resolution": [32, 24]},
    "objects": [{"name": "floor", "primitive": "plane", "size": [12, 12]},
                {"name": "box", "primitive": "box", "size": 0.5, "transform": {"translate": [0, 1, 0]}}],
    "lights": [{"name": "lamp", "type": "rect", "size": [1, 1], "position": [0, 4, 0], "look_at": [0, 0, 0],
                "map": {"resolution": 64 PROJECTION}}]})";
  auto withProjection = [&](const std::string& p) {
    std::string t = scene;
    t.replace(t.find("PROJECTION"), 10, p);
    return t;
  };
  test::writeFile(dir / "ortho.json", withProjection(R"(, "projection": "orthographic")"));
  test::writeFile(dir / "persp.json", withProjection(""));
  const auto ortho = runCli("render " + q(dir / "ortho.json") + " --algo hard --out " + q(dir / "o1"));
  EXPECT_EQ(ortho.exitCode, 0) << ortho.err;
  EXPECT_NE(ortho.err.find("note: light 0 lamp (rect) has an orthographic map"), std::string::npos) << ortho.err;
  const auto persp = runCli("render " + q(dir / "persp.json") + " --algo hard --out " + q(dir / "o2"));
  EXPECT_EQ(persp.exitCode, 0) << persp.err;
  EXPECT_EQ(persp.err.find("note:"), std::string::npos) << persp.err;
  const auto sun = runCli("render sun_ground --algo hard --resolution 32x24 --out " + q(dir / "o3"));
  EXPECT_EQ(sun.exitCode, 0) << sun.err;
  EXPECT_EQ(sun.err.find("note:"), std::string::npos) << sun.err;
}

TEST(Cli, SceneExtentIsBoundedToWhatEmbreeHandles) {
  // A rect light or object scale of 1e20 used to abort in Embree's ray.valid()
  // assertion with --algo reference (and in every compare); now it is bad input,
  // while the largest scene allowed (+-1e9 scene units) renders.
  const auto dir = test::freshTempDir("extent");
  const std::string base = R"({"camera": {"position": [0, 6e8, 9e8], "look_at": [0, 0, 0], "resolution": [48, 36]},
    "objects": [{"name": "floor", "primitive": "plane", "size": [1e9, 1e9]},
                {"name": "box", "primitive": "box", "size": 1e8, "transform": {"translate": [2e8, 1e8, 0]}}],
    "lights": [{"type": "rect", "size": [SIZE, 2e8], "position": [-8e8, 8e8, 0], "look_at": [0, 0, 0]}]})";
  auto scene = [&](const std::string& size) {
    std::string t = base;
    t.replace(t.find("SIZE"), 4, size);
    return t;
  };
  test::writeFile(dir / "huge.json", scene("1e20"));
  expectBadInput("render " + q(dir / "huge.json") + " --algo reference --param samples=16", "/lights/0/size/0");
  test::writeFile(dir / "edge.json", scene("2e8"));
  const auto r = runCli("render " + q(dir / "edge.json") + " -q --algo reference --param samples=16 --out " +
                        q(dir / "out"));
  EXPECT_EQ(r.exitCode, 0) << r.err;
  std::ifstream in(dir / "out" / "stats.json");
  EXPECT_TRUE(nlohmann::json::parse(in).contains("visibility_hash"));
}

}  // namespace
}  // namespace penumbra
