// Sample-based visibility (afsm) and occlusion bitmaps (bitmask) against the Embree
// reference, light sample by light sample.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <string>

#include "penumbra/core/error.h"
#include "penumbra/core/simd.h"
#include "penumbra/eval/metrics.h"
#include "penumbra/shadows/registry.h"
#include "penumbra/render/frame_renderer.h"
#include "test_support.h"

namespace penumbra {
namespace {

using Params = std::vector<std::pair<std::string, std::string>>;

struct Rendered {
  LargeVector<float> vis;
  SampleMasks masks;
  std::vector<std::uint8_t> covered;
  Counters counters;
};

Rendered run(Scene scene, const std::string& algo, Params p, int width, int threads = 0, int tile = 32, int map = 512) {
  scene.camera.height = scene.camera.height * width / scene.camera.width;
  scene.camera.width = width;
  for (Light& l : scene.lights) l.map.width = l.map.height = map;
  const AlgorithmInfo& info = findAlgorithm(algo);
  if (std::any_of(info.params.begin(), info.params.end(), [](const ParamSpec& s) { return s.key == "dump_masks"; }))
    p.emplace_back("dump_masks", "true");
  ConfiguredAlgorithm a = makeAlgorithm(algo, p);
  FrameRenderer r(test::tiledOptions(tile, threads));
  const FrameOutput& f = r.render(scene, 0, *a.algorithm);
  Rendered out{f.lights[0].visibility, f.lights[0].masks, {}, f.lights[0].counters};
  for (const auto& s : f.view.samples) out.covered.push_back(s.covered());
  return out;
}

struct Agreement {
  double fraction = 1.0;
  std::uint64_t missed = 0;  // reference occluded, algorithm visible
  std::uint64_t differ = 0;  // the bits that differ
  std::uint64_t pairs = 0;
};

Agreement agreement(const Rendered& a, const Rendered& ref) {
  EXPECT_EQ(a.masks.sampleSet, ref.masks.sampleSet);
  Agreement g;
  std::uint64_t differ = 0;
  for (std::size_t p = 0; p < ref.covered.size(); ++p) {
    if (!ref.covered[p]) continue;
    for (int i = 0; i < ref.masks.samples; ++i) {
      const bool ra = (ref.masks.pixel(p)[i >> 6] >> (i & 63)) & 1, aa = (a.masks.pixel(p)[i >> 6] >> (i & 63)) & 1;
      differ += ra != aa;
      g.missed += ra && !aa;
    }
    g.pairs += static_cast<std::uint64_t>(ref.masks.samples);
  }
  g.fraction = 1.0 - static_cast<double>(differ) / static_cast<double>(g.pairs);
  g.differ = differ;
  return g;
}

TEST(SampleBased, AfsmAgreesWithTheReferenceSampleBySample) {
  std::vector<std::string> scenes = {"two_objects", "analytic_overlap"};
  if (!test::meshDirIfPresent().empty()) scenes.push_back("bunny");  // a real, open 69k-triangle mesh
  for (const std::string& name : scenes) {
    SCOPED_TRACE(name);
    const Scene scene = loadScene(test::builtinScene(name));
    const Rendered ref = run(scene, "reference", {{"samples", "256"}}, 160);
    const Agreement exact = agreement(run(scene, "afsm", {{"samples", "256"}}, 160), ref);
    const Agreement lut = agreement(run(scene, "afsm", {{"samples", "256"}, {"test", "lut"}}, 160), ref);
    std::printf("%s: afsm exact agrees on %.6f of %llu pairs, lut on %.6f\n", name.c_str(), exact.fraction,
                static_cast<unsigned long long>(exact.pairs), lut.fraction);
    EXPECT_GE(exact.fraction, 0.999);
    EXPECT_GE(lut.fraction, 0.99);
  }
}

// A light standing on the floor, partly below its plane, and nothing else: every
// mask, whose bits are the samples below the receiver's horizon, must be the
// reference's bit for bit. (afsm skips the per-sample horizon rule for receivers whose
// tangent plane has the box of all light samples above it beyond a rounding margin.
// This test does not isolate that shortcut: for a receiver on the floor, a sample
// below the floor's plane is also blocked by the floor itself in afsm's triangle
// tests, so a shortcut that dropped horizon bits here would be hidden. Its exactness
// rests on the margin argument in afsm.cpp.)
TEST(SampleBased, MasksAreTheReferencesBitForBitWhenTheLightStraddlesTheFloorsPlane) {
  const Scene scene = parseScene(R"({
    "camera": {"position": [0, 3, 6], "look_at": [0, 0, 0], "fov_y_deg": 50, "resolution": [160, 120]},
    "objects": [
      {"name": "floor", "primitive": "plane", "size": [8, 8], "receiver": true}
    ],
    "lights": [{"name": "low", "type": "rect", "position": [0.3, 0.2, -1.5], "look_at": [0.3, 0.0, 3.0],
                "size": [2.0, 1.2], "intensity": 1.0, "map": {"resolution": 512, "fov_deg": 150}}]
  })", "straddle.json");
  const Rendered ref = run(scene, "reference", {{"samples", "256"}}, 160);
  const Rendered a = run(scene, "afsm", {{"samples", "256"}}, 160);
  std::size_t partial = 0;
  for (std::size_t p = 0; p < ref.covered.size(); ++p) {
    if (!ref.covered[p]) continue;
    int below = 0;
    for (int w = 0; w < ref.masks.wordsPerPixel; ++w) {
      ASSERT_EQ(a.masks.pixel(p)[w], ref.masks.pixel(p)[w]) << "pixel " << p << " word " << w;
      below += std::popcount(ref.masks.pixel(p)[w]);
    }
    partial += below > 0 && below < 256;
  }
  EXPECT_GT(partial, 1000u);  // the light does straddle the floor's plane
}

TEST(SampleBased, HardAfsmIsTheOneRayReference) {
  for (const std::string name : {"two_objects", "analytic"}) {
    const Scene scene = loadScene(test::builtinScene(name));
    const Rendered ref = run(scene, "reference", {{"samples", "1"}}, 200);
    const Agreement g = agreement(run(scene, "afsm", {{"samples", "1"}}, 200), ref);
    EXPECT_GE(g.fraction, 0.9999) << name;  // with N = 1, pairs are pixels
  }
}

TEST(SampleBased, AfsmLutMasksHoldOnlyTheirSamplesAtEveryCount) {
  // The lut test's rows are words of 64 samples; at N < 64 (and for any N not a
  // multiple of 64) the last word's bits beyond N hold no sample and must stay clear:
  // a row of the whole light with all 64 bits set once counted 64 blocked samples of
  // 16 in the umbra (visibility -3). Every covered pixel's visibility lies in [0, 1],
  // no mask has a bit at or beyond N, there is an umbra to test it on, and the masks
  // agree with the reference's (N = 1: pixels) as at N = 256.
  const Scene scene = loadScene(test::builtinScene("two_objects"));
  for (const int n : {1, 16, 64, 256}) {
    SCOPED_TRACE("N = " + std::to_string(n));
    const Params p = {{"samples", std::to_string(n)}, {"test", "lut"}};
    const Rendered ref = run(scene, "reference", {{"samples", std::to_string(n)}}, 160);
    const Rendered a = run(scene, "afsm", p, 160);
    std::size_t umbra = 0, outside = 0, stray = 0;
    for (std::size_t px = 0; px < a.covered.size(); ++px) {
      if (!a.covered[px]) continue;
      const float v = a.vis[px];
      outside += !(v >= 0.0f && v <= 1.0f);
      umbra += v == 0.0f;
      const std::span<const std::uint64_t> m = a.masks.pixel(px);
      for (int i = n; i < 64 * a.masks.wordsPerPixel; ++i) stray += (m[i >> 6] >> (i & 63)) & 1;
    }
    EXPECT_EQ(outside, 0u);
    EXPECT_EQ(stray, 0u);
    EXPECT_GT(umbra, 100u);
    EXPECT_GE(agreement(a, ref).fraction, 0.99);
  }
}

TEST(SampleBased, AShrunkInfluenceRegionMissesTrianglesAndTheComparisonCatchesIt) {
  // The influence region must be conservative: shrinking its widening below the
  // light's extent loses blocked samples, which the sample comparison detects.
  const Scene scene = loadScene(test::builtinScene("two_objects"));
  const Rendered ref = run(scene, "reference", {{"samples", "64"}}, 160);
  const Agreement ok = agreement(run(scene, "afsm", {{"samples", "64"}}, 160), ref);
  const Agreement shrunk = agreement(run(scene, "afsm", {{"samples", "64"}, {"region_scale", "0.2"}}, 160), ref);
  EXPECT_LT(ok.missed, ok.pairs / 100000 + 1);
  EXPECT_GT(shrunk.missed, 50 * (ok.missed + 1));
}

TEST(SampleBased, ReceiversOutsideTheGridBoundsAreStillTested) {
  // With grid_quantile = 0.45, 45% of the receivers on each side lie beyond the grid's
  // bounds and share its border cells; influence regions beyond an edge must still
  // reach them (a bug once missed these, found on Sponza's hard shadows).
  const Scene scene = loadScene(test::builtinScene("two_objects"));
  const Rendered ref = run(scene, "reference", {{"samples", "16"}}, 160);
  const Agreement g = agreement(run(scene, "afsm", {{"samples", "16"}, {"grid_quantile", "0.45"}}, 160), ref);
  EXPECT_GE(g.fraction, 0.9999);
  EXPECT_LT(g.missed, g.pairs / 100000 + 1);
}

TEST(SampleBased, OccludersCrossingTheLightPlaneAreTested) {
  // Two bugs once hid here, both found on the study scenes:
  //  * A sloped wall beside the light reaches above the light's plane, so its influence
  //    region in the light's image plane is ~1e9 wide. Converting such bounds to int
  //    without clamping (undefined; on x86 INT_MIN) dropped the wall for all but the
  //    first tiles (Sponza, whose walls cross the light's plane).
  //  * The blade has a corner B between the light's plane and the receivers, F beyond
  //    them and K behind the light's plane. Clipped to a receiver's slab it gains a
  //    fourth vertex; checking only the first three for the light's plane left K
  //    unclipped when it came fourth, and K, projected from a receiver near the
  //    origin, lands on the light: the blade, which blocks nothing there, blocked whole
  //    masks (the dragon's floor). Which corner comes fourth depends on the vertex
  //    order, so all three rotations are run.
  const auto dir = test::freshTempDir("crossing");
  for (const char* face : {"f 1 2 3", "f 2 3 1", "f 3 1 2"}) {
    SCOPED_TRACE(face);
    test::writeFile(dir / "blade.obj", std::string("v 5 2 0\nv 5 -2 1\nv 0 8 0\n") + face + "\n");
    const Scene scene = parseScene(R"({
      "camera": {"position": [1, 5, 5], "look_at": [1, 0, 0], "resolution": [160, 120]},
      "objects": [{"name": "ground", "primitive": "plane", "size": [12, 12]},
                  {"name": "blade", "mesh": "blade.obj"},
                  {"name": "wall", "primitive": "plane", "size": [4, 2],
                   "transform": {"rotate_deg": [0, 0, 70], "translate": [-1.0, 4.0, 0]}}],
      "lights": [{"type": "rect", "size": 1, "position": [0, 4, 0], "normal": [0, -1, 0], "up": [0, 0, -1],
                  "map": {"resolution": 512, "fov_deg": 120}}]})",
                                   dir / "crossing.json");
    const Rendered ref = run(scene, "reference", {{"samples", "64"}}, 160);
    // The wall must matter: a good part of the view is in its penumbra or umbra.
    std::size_t shaded = 0, covered = 0;
    for (std::size_t p = 0; p < ref.covered.size(); ++p)
      if (ref.covered[p]) {
        ++covered;
        shaded += ref.vis[p] < 0.98f ? 1 : 0;
      }
    ASSERT_GT(covered, ref.covered.size() / 2);
    ASSERT_GT(shaded, covered / 10);
    const Agreement g = agreement(run(scene, "afsm", {{"samples", "64"}}, 160), ref);
    EXPECT_GE(g.fraction, 0.9999);
    EXPECT_LT(g.missed, g.pairs / 100000 + 1);
  }
}

TEST(SampleBased, BitmaskIsExactOnAPlanarOccluderWithinLightSampling) {
  const Scene scene = loadScene(test::builtinScene("analytic"));
  const Rendered exact = run(scene, "analytic", {}, 160);
  auto mae = [&](const Rendered& r) {
    return computeMetrics(r.vis, exact.vis, exact.covered, 160, 120).all.mae;
  };
  const double ref = mae(run(scene, "reference", {{"samples", "256"}}, 160));
  const double bm = mae(run(scene, "bitmask", {{"samples", "256"}}, 160, 0, 32, 1024));
  std::printf("analytic MAE: reference N=256 %.5f, bitmask N=256 %.5f\n", ref, bm);
  // Backprojected micropatches of a plate parallel to the light tile exactly, so the
  // only errors left are the light sampling (the reference's) and the occluder's edge
  // snapped to texels of the scene's 1024^2 map (half a texel: 0.007 at the plate).
  EXPECT_LT(bm, 1.5 * ref + 2e-4);
  EXPECT_LT(bm, 0.002);
}

/// A plank at 50 degrees and a plate above it: neighbouring texels of the plank lie at
/// different depths, so their flat micropatches leave slits that leak light. The
/// light (a unit rect facing down) at `lightPos`, its map of `fovDeg` and `projection`.
Scene plankScene(const std::string& lightPos = "[0, 4, 0]", int fovDeg = 100,
                 const std::string& projection = "perspective") {
  return parseScene(R"({
    "camera": {"position": [0, 5, 5], "look_at": [0, 0, 0], "resolution": [160, 120]},
    "objects": [{"name": "ground", "primitive": "plane", "size": [10, 10]},
                {"name": "plank", "primitive": "plane", "size": [1.5, 1.0],
                 "transform": {"rotate_deg": [0, 0, 50], "translate": [0.0, 1.4, 0]}},
                {"name": "plate", "primitive": "plane", "size": [0.8, 0.8], "transform": {"translate": [0.6, 2.6, 0.2]}}],
    "lights": [{"type": "rect", "size": 1, "position": )" + lightPos + R"(, "normal": [0, -1, 0], "up": [0, 0, -1],
                "map": {"resolution": 512, "fov_deg": )" + std::to_string(fovDeg) + R"(, "projection": ")" + projection +
                        R"("}}]})",
                    "plank.json");
}

TEST(SampleBased, BitmasksConeTestOnlySkipsMicropatchesBesideTheLight) {
  // A texel outside the receiver-to-light cone at its own depth projects beside the
  // light, so skipping it (and the pyramid nodes wholly outside the cone) must leave
  // the paper's masks (merge 0) unchanged, in a perspective map and in an
  // orthographic one, where the cone's centre moves towards the light's axis with
  // depth. Both maps see the same occluders, so they must block about as many
  // samples: centred on the receiver's texel at every depth, as they once were, the
  // orthographic region and cone missed nearly every blocker here (2,180 bits set
  // against the perspective map's 425,109). A light off to the side puts the
  // receivers well off the map's axis.
  std::size_t setOf[2] = {0, 0};
  for (const char* projection : {"perspective", "orthographic"}) {
    SCOPED_TRACE(projection);
    const Scene scene = plankScene("[1.5, 4, 0.5]", 110, projection);
    const Rendered on = run(scene, "bitmask", {{"samples", "256"}, {"merge", "0"}}, 160);
    const Rendered off = run(scene, "bitmask", {{"samples", "256"}, {"merge", "0"}, {"cone_test", "false"}}, 160);
    std::size_t set = 0, differ = 0;
    for (std::size_t i = 0; i < on.masks.bits.size(); ++i) {
      set += static_cast<std::size_t>(std::popcount(on.masks.bits[i]));
      differ += static_cast<std::size_t>(std::popcount(on.masks.bits[i] ^ off.masks.bits[i]));
    }
    std::printf("bitmask %s: %zu bits set, %zu differ with the cone test off\n", projection, set, differ);
    EXPECT_GT(set, 10000u) << "too little shadow to compare";
    EXPECT_EQ(differ, 0u);
    setOf[projection[0] == 'o' ? 1 : 0] = set;
  }
  EXPECT_NEAR(static_cast<double>(setOf[1]), static_cast<double>(setOf[0]), 0.2 * static_cast<double>(setOf[0]));
}

TEST(SampleBased, MicroquadsCloseTheGapsOfASlopedOccluder) {
  // The paper's micropatches, one per texel (merge 0), against microquads.
  const Scene scene = plankScene();
  const Rendered ref = run(scene, "reference", {{"samples", "256"}}, 160);
  auto leak = [&](const Rendered& r) { return computeMetrics(r.vis, ref.vis, ref.covered, 160, 120).lightLeak; };
  const Rendered none = run(scene, "bitmask", {{"samples", "256"}, {"merge", "0"}}, 160);
  const Rendered quads = run(scene, "bitmask", {{"samples", "256"}, {"gaps", "microquads"}}, 160);
  std::printf("bitmask light leak: gaps=none %.4f, microquads %.4f\n", leak(none), leak(quads));
  EXPECT_GT(leak(none), 0.005);
  EXPECT_LT(leak(quads), 0.85 * leak(none));
  EXPECT_GT(agreement(quads, ref).fraction, agreement(none, ref).fraction);
}

TEST(SampleBased, MergedNodesCloseTheSlitsWithoutDarkeningTheLitSide) {
  // A node of the min-max pyramid wholly in front of the receiver is one box on the
  // light when a corner moves by at most `merge` sample spacings between the node's
  // nearest and farthest depth: the slits between the plank's micropatches close, as
  // with microquads, and the box reaches at most that far past their union, so the
  // shadow grows by little. Against the paper's micropatches (merge 0): less light
  // leaks, at least as many samples agree with the reference's, and the samples
  // blocked where the reference's are lit grow by at most 1e-4 of all.
  const Scene scene = plankScene();
  const Rendered ref = run(scene, "reference", {{"samples", "256"}}, 160);
  auto metrics = [&](const Rendered& r) { return computeMetrics(r.vis, ref.vis, ref.covered, 160, 120); };
  const Rendered exact = run(scene, "bitmask", {{"samples", "256"}, {"merge", "0"}}, 160);
  const Rendered merged = run(scene, "bitmask", {{"samples", "256"}}, 160);  // the default, merge 2
  const VisibilityMetrics me = metrics(exact), mm = metrics(merged);
  const Agreement ge = agreement(exact, ref), gm = agreement(merged, ref);
  // Samples blocked where the reference's are not: the boxes' overshoot.
  auto falseBlocks = [](const Agreement& g) { return static_cast<double>(g.differ - g.missed); };
  std::printf("bitmask merge 0 / 2: light leak %.4f / %.4f, agreement %.5f / %.5f, false blocks %.0f / %.0f of %llu\n",
              me.lightLeak, mm.lightLeak, ge.fraction, gm.fraction, falseBlocks(ge), falseBlocks(gm),
              static_cast<unsigned long long>(gm.pairs));
  EXPECT_LT(mm.lightLeak, 0.85 * me.lightLeak);
  EXPECT_GE(gm.fraction, ge.fraction);
  EXPECT_LE(mm.all.rmse, me.all.rmse);
  EXPECT_LE(falseBlocks(gm), falseBlocks(ge) + 1e-4 * static_cast<double>(gm.pairs));
}

TEST(SampleBased, AfsmGivesTheSameMasksAndCountsForAnyTriangleChunk) {
  // Steps 2-3 of afsm run in chunks of triangle_chunk triangles (to bound the memory
  // of their set-up), in two phases (the triangles facing the light first); every
  // receiver still meets the same triangles in the same order, so the masks, the
  // full-mask skips and every count must be those of one chunk holding them all. The
  // cube scene has 24 triangles: chunks of at most 1, 5 and 7 (a phase's chunks differ
  // by one where its count is not a multiple of theirs) against 1024, on 1 and 3
  // threads; without the back-face rule too, so that the cube's far side fills the
  // second phase.
  const Scene scene = loadScene(test::builtinScene("cube"));
  for (const char* backface : {"true", "false"})
    for (const char* test : {"exact", "lut"}) {
      SCOPED_TRACE(std::string(test) + ", backface_skip " + backface);
      const Params base = {{"test", test}, {"backface_skip", backface}};
      auto with = [&](const char* chunk) {
        Params p = base;
        p.emplace_back("triangle_chunk", chunk);
        return p;
      };
      const Rendered whole = run(scene, "afsm", with("1024"), 96, 1);
      std::size_t set = 0;
      for (std::uint64_t w : whole.masks.bits) set += static_cast<std::size_t>(std::popcount(w));
      ASSERT_GT(set, 1000u) << "too little shadow to compare";
      auto count = [](const Rendered& r, const std::string& key) {
        for (const auto& [k, v] : r.counters)
          if (k == key) return v;
        ADD_FAILURE() << "no counter " << key;
        return -1.0;
      };
      for (const char* chunk : {"1", "5", "7"})
        for (int threads : {1, 3}) {
          SCOPED_TRACE(std::string("chunk ") + chunk + ", threads " + std::to_string(threads));
          const Rendered r = run(scene, "afsm", with(chunk), 96, threads);
          EXPECT_EQ(r.vis, whole.vis);
          EXPECT_TRUE(r.masks.bits == whole.masks.bits);
          for (const char* key : {"pair_tests", "pairs_skipped_full_mask", "pairs_skipped_plane",
                                  "pairs_skipped_pyramid", "bin_entries", "triangles_skipped_backface"})
            EXPECT_EQ(count(r, key), count(whole, key)) << key;
        }
    }
}

TEST(SampleBased, AfsmReusesItsStorageAcrossFramesWithinTwiceItsMasks) {
  // afsm keeps its masks' storage across passes and frames while it is at most 1/16
  // larger than a light's larger pass needs, and its step 1 sorts the receivers in
  // that storage before the masks are written there (afsm.cpp). One instance renders
  // a sequence that reuses it warm (the same scene again; a slightly smaller one, whose
  // storage is the larger one's, stale masks and all), drops it (a much smaller scene),
  // and needs it for a back pass larger than the front one (the light lowered and
  // turned up, the floor behind it). Every frame must be bit for bit a fresh instance's, and
  // memory_mb within twice the larger pass's masks (receivers x 32 bytes at N = 256).
  // The room covers every pixel, so that the masks dominate, as at 1280 x 720; with
  // the sort's buffers beside the masks it would be 76 bytes a receiver, 2.4x.
  auto scene = [](int width, bool lightUp) {
    Scene s = loadScene(test::builtinScene("cube"));
    s.camera.height = s.camera.height * width / s.camera.width;
    s.camera.width = width;
    for (Light& l : s.lights) {
      l.map.width = l.map.height = 512;
      if (lightUp) {
        l.wsLookAt.reset();
        l.wsPosition.y = 1.5f;  // the walls above it in front, the floor behind
        l.wsNormal = {0.0f, 1.0f, 0.0f};
        l.wsUpHint = {0.0f, 0.0f, 1.0f};
      }
    }
    return s;
  };
  auto count = [](const Counters& c, const std::string& key) {
    for (const auto& [k, v] : c)
      if (k == key) return v;
    ADD_FAILURE() << "no counter " << key;
    return -1.0;
  };
  const Params params = {{"samples", "256"}};
  const Scene large = scene(256, false), near = scene(250, false), small = scene(96, false), up = scene(256, true);
  struct Frame {
    const Scene* scene;
    const char* label;
  };
  const Frame frames[] = {{&large, "large, cold"}, {&large, "large, warm"}, {&near, "near, in the large storage"},
                          {&small, "small"},       {&up, "light up"},       {&large, "large again"}};
  ConfiguredAlgorithm a = makeAlgorithm("afsm", params);
  FrameRenderer r(test::tiledOptions(32, 2));
  for (const Frame& fr : frames) {
    SCOPED_TRACE(fr.label);
    const FrameOutput& f = r.render(*fr.scene, 0, *a.algorithm);
    const LargeVector<float> vis = f.lights[0].visibility;
    const Counters c = f.lights[0].counters;
    const double front = count(c, "receivers_front"), back = count(c, "receivers_behind_light");
    ASSERT_EQ(front + back, static_cast<double>(fr.scene->camera.width) * fr.scene->camera.height)
        << "the room covers every pixel";
    if (fr.scene == &up) {
      ASSERT_GT(front, 0.0) << "the walls are in front of the light";
      ASSERT_GT(back, front) << "the floor is behind the light";
    }
    const double maskBytes = std::max(front, back) * 32.0;
    const double heldBytes = count(c, "memory_mb") * 1048576.0;
    ConfiguredAlgorithm fresh = makeAlgorithm("afsm", params);
    FrameRenderer r2(test::tiledOptions(32, 2));
    const FrameOutput& cold = r2.render(*fr.scene, 0, *fresh.algorithm);
    EXPECT_TRUE(cold.lights[0].visibility == vis);
    if (fr.scene == &near) {
      EXPECT_GE(heldBytes, 256.0 * 192 * 32) << "the large frame's storage was not kept";
    } else {
      EXPECT_EQ(heldBytes, count(cold.lights[0].counters, "memory_mb") * 1048576.0) << "more than a cold frame";
    }
    // (With the light turned up, most of the floor's receivers fall in one tile of the
    // grid, and the workers' ray-origin buffers, sized for the largest tile, exceed it.)
    if (fr.scene != &up) {
      EXPECT_LE(heldBytes, 2.0 * maskBytes) << "masks " << maskBytes;
    }
  }
}

TEST(SampleBased, IdenticalAcrossThreadsAndTiles) {
  const Scene scene = loadScene(test::builtinScene("analytic_overlap"));
  for (const auto& [algo, p] : std::vector<std::pair<std::string, Params>>{
           {"afsm", {}}, {"afsm", {{"test", "lut"}}}, {"bitmask", {{"samples", "64"}}}, {"bitmask", {{"pattern", "grid"}}},
           {"bitmask", {{"merge", "0"}}}}) {
    const Rendered a = run(scene, algo, p, 96, 1, 8);
    const Rendered b = run(scene, algo, p, 96, 3, 128);
    EXPECT_EQ(a.vis, b.vis) << algo;
    EXPECT_EQ(a.masks.bits, b.masks.bits) << algo;
  }
  // bitmask's coarse nodes (finer than the light's samples): the plank has them.
  const Rendered a = run(plankScene(), "bitmask", {}, 96, 1, 8);
  const Rendered b = run(plankScene(), "bitmask", {}, 96, 3, 128);
  EXPECT_EQ(a.vis, b.vis);
  EXPECT_EQ(a.masks.bits, b.masks.bits);
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

TEST(SampleBased, EverySimdPathGivesBitIdenticalMasksAndVisibility) {
  // The half-plane tests of afsm and bitmask (shadows/src/sample_tests.cpp) forced onto
  // each instruction set this CPU has, at N = 16 (rows of 4 strata: every AVX2 step
  // half masked off), N = 64 (rows of 8: one step a row, or two SSE2 groups), N = 128
  // (16 x 8) and N = 256 (16 x 16): masks and visibility equal bit for bit to the
  // scalar path's. afsm's lut test shares the batched projection (afsm_kernel.cpp)
  // with the exact one, and its receiver scan; each has its own batched step (strata
  // ranges, table rows).
  const std::vector<const char*> paths = test::supportedSimdPaths();
  const Scene scene = loadScene(test::builtinScene("cube"));
  struct Variant {
    const char *label, *algo;
    Params params;
  };
  const Variant variants[] = {{"afsm", "afsm", {}}, {"afsm lut", "afsm", {{"test", "lut"}}}, {"bitmask", "bitmask", {}}};
  for (const Variant& variantSpec : variants)
    for (const char* n : {"16", "64", "128", "256", "1024"}) {
      const char* variant = variantSpec.label;
      const std::string algo = variantSpec.algo;
      Params p = variantSpec.params;
      p.emplace_back("samples", n);
      const Rendered scalar = test::withSimd("scalar", [&] { return run(scene, algo, p, 96); });
      std::size_t penumbra = 0;
      for (float v : scalar.vis) penumbra += v > 0.0f && v < 1.0f;
      EXPECT_GT(penumbra, 50u) << variant << " N=" << n << ": too few penumbra pixels to compare paths on";
      for (const char* path : paths) {
        const Rendered r = test::withSimd(path, [&] { return run(scene, algo, p, 96); });
        EXPECT_TRUE(r.vis == scalar.vis) << variant << " N=" << n << " " << path;
        EXPECT_TRUE(r.masks.bits == scalar.masks.bits) << variant << " N=" << n << " " << path;
      }
    }
  SUCCEED() << paths.size() << " paths compared";
}

TEST(SampleBased, AnUnknownOrUnsupportedSimdPathIsAnInputError) {
  const Scene scene = loadScene(test::builtinScene("cube"));
  try {
    test::withSimd("avx9", [&] { return run(scene, "afsm", {{"samples", "16"}}, 32); });
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("PENUMBRA_SIMD=avx9"), std::string::npos) << e.what();
  }
  if (bestSimdPath() != SimdPath::Avx2) {
    EXPECT_THROW(test::withSimd("avx2", [&] { return run(scene, "afsm", {{"samples", "16"}}, 32); }), InputError);
  }
}

}  // namespace
}  // namespace penumbra
