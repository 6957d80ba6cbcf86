// The filtered shadow-map family against independently derived expectations.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "penumbra/eval/metrics.h"
#include "penumbra/core/random.h"
#include "penumbra/shadows/registry.h"
#include "penumbra/shadows/analytic.h"
#include "penumbra/shadows/filtering.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/pcf.h"
#include "penumbra/shadows/pcss.h"
#include "test_support.h"

namespace penumbra {
namespace {

using Params = std::vector<std::pair<std::string, std::string>>;

struct Frame {
  LargeVector<float> vis;
  LargeVector<ViewSample> samples;
  std::vector<std::uint8_t> covered;
};

Frame renderFrame(const Scene& scene, const std::string& algo, const Params& p, int threads = 0, int tile = 32) {
  ConfiguredAlgorithm a = makeAlgorithm(algo, p);
  FrameRenderer r(test::tiledOptions(tile, threads));
  const FrameOutput& f = r.render(scene, 0, *a.algorithm);
  Frame out{f.lights[0].visibility, f.view.samples, {}};
  for (const auto& s : f.view.samples) out.covered.push_back(s.covered());
  return out;
}

TEST(Filtered, PcfWithOneTapIsHard) {
  const Scene scene = loadScene(test::builtinScene("analytic_overlap"));
  const Frame hard = renderFrame(scene, "hard", {{"bias", "0.7"}});
  const Frame pcf = renderFrame(scene, "pcf", {{"taps", "1"}, {"bilinear", "false"}, {"receiver_plane", "false"}, {"bias", "0.7"}});
  EXPECT_EQ(hard.vis, pcf.vis);
}

TEST(Filtered, DeepUmbraIsZeroAndFullyLitIsOne) {
  // analytic: umbra |x|, |z| <= 0.3 and penumbra up to 1.3 on the ground (docs/scenes.md).
  const Scene scene = loadScene(test::builtinScene("analytic"));
  const std::vector<std::pair<std::string, Params>> algos = {
      {"pcf", {}}, {"pcf", {{"sampling", "poisson"}}}, {"pcss", {}}, {"pcss", {{"filter", "vsm"}}},
      {"pcss", {{"filter", "esm"}}}, {"pcss", {{"filter", "vsm"}, {"sat", "true"}}}, {"vsm", {}}, {"vsm", {{"sat", "true"}}},
      {"esm", {}}, {"esm", {{"sat", "true"}}}, {"csm", {}}};
  for (const auto& [name, params] : algos) {
    const Frame f = renderFrame(scene, name, params);
    int umbra = 0, lit = 0;
    for (std::size_t i = 0; i < f.vis.size(); ++i) {
      const ViewSample& s = f.samples[i];
      if (!s.covered() || s.objectId != 0) continue;  // ground only
      const double m = std::max(std::abs(s.wsPos.x), std::abs(s.wsPos.z));
      if (m <= 0.15) {
        EXPECT_NEAR(f.vis[i], 0.0f, 0.01f) << name << " umbra at " << s.wsPos.x << "," << s.wsPos.z;
        ++umbra;
      } else if (m >= 2.0) {
        EXPECT_NEAR(f.vis[i], 1.0f, 0.01f) << name << " lit at " << s.wsPos.x << "," << s.wsPos.z;
        ++lit;
      }
      if (HasFailure()) return;
    }
    EXPECT_GT(umbra, 200) << name;
    EXPECT_GT(lit, 10000) << name;
  }
}

/// A 1x1 light at y = 4 facing down over an occluder whose edge is the line x = 0 at
/// height h (the occluder covers x < 0), and a ground plane at y = 0.
Scene edgeScene(double h) {
  const std::string text = R"({
    "camera": {"position": [0, 6, 6], "look_at": [0, 0, 0], "resolution": [32, 32]},
    "objects": [{"name": "ground", "primitive": "plane", "size": [40, 40]},
                {"name": "occluder", "primitive": "plane", "size": [12, 12], "transform": {"translate": [-6, H, 0]}}],
    "lights": [{"type": "rect", "size": 1, "position": [0, 4, 0], "normal": [0, -1, 0], "up": [0, 0, -1],
                "map": {"resolution": 1024, "fov_deg": 120}}]})";
  std::string t = text;
  t.replace(t.find('H'), 1, std::to_string(h));
  return parseScene(t, "edge.json");
}

/// V of `algo` at ground points (x, 0, 0), x in [-range, range], as one row of view samples.
std::vector<float> scanline(const Scene& scene, const std::string& algo, const Params& p, double range, int n,
                            std::vector<double>& xs) {
  const Scene f = scene.atFrame(0);
  WorldGeometry world;
  buildWorldGeometry(f, world);
  TileRasterizer raster;
  LightDepthMap map;
  renderLightMap(raster, makeLightView(f.lights[0], world), world, RasterConfig{}, map);
  ViewSampleBuffer row;
  row.resize(n, 1);
  xs.resize(n);
  for (int i = 0; i < n; ++i) {
    xs[i] = -range + 2.0 * range * i / (n - 1);
    ViewSample& s = row.samples[i];
    s.wsPos = glm::vec3(static_cast<float>(xs[i]), 0.0f, 0.0f);
    s.wsNormal = s.wsGeomNormal = glm::vec3(0, 1, 0);
    s.triId = 0;
    s.objectId = 0;
  }
  ConfiguredAlgorithm a = makeAlgorithm(algo, p);
  const RasterView cam = makeCameraView(f.camera, world);
  const ShadowInputs in{row, cam, world, f.lights[0], 0, std::span<const LightDepthMap>(&map, 1), 0, nullptr};
  a.algorithm->beginFrame(FrameContext{f, world, 0});
  a.algorithm->buildMaps(in);
  std::vector<float> v(n);
  a.algorithm->computeVisibility(in, v);
  return v;
}

/// Distance between the first crossings of V = 0.05 and V = 0.95 along x.
double width5to95(const std::vector<float>& v, const std::vector<double>& xs) {
  auto crossing = [&](float level) {
    for (std::size_t i = 1; i < v.size(); ++i)
      if (v[i - 1] < level && v[i] >= level)
        return xs[i - 1] + (level - v[i - 1]) / (v[i] - v[i - 1]) * (xs[i] - xs[i - 1]);
    return std::nan("");
  };
  return crossing(0.95f) - crossing(0.05f);
}

TEST(Filtered, PcssPenumbraWidthFollowsTheAnalyticWidth) {
  // With the light's plane at y = 4, the receiver at distance 4 and the occluder's
  // edge at distance 4 - h: w = w_light (d_r - d_o) / d_o = h / (4 - h). V rises
  // linearly across the penumbra (a straight edge sweeping a square light), so the
  // 5%-95% width is 0.9 w.
  std::vector<double> widths;
  for (double h : {1.0, 2.0}) {
    const double expected = 0.9 * h / (4.0 - h);
    std::vector<double> xs;
    const std::vector<float> v = scanline(edgeScene(h), "pcss", {}, 2.0 * expected + 0.5, 801, xs);
    const double w = width5to95(v, xs);
    EXPECT_NEAR(w, expected, 0.25 * expected) << "occluder at height " << h;
    widths.push_back(w);
  }
  EXPECT_GT(widths[1], widths[0]);  // the occluder nearer the light casts the wider penumbra
}

TEST(Filtered, PcssEstimateIsExactForAPlanarBlocker) {
  const Scene s = edgeScene(2.0).atFrame(0);
  WorldGeometry world;
  buildWorldGeometry(s, world);
  TileRasterizer raster;
  LightDepthMap map;
  renderLightMap(raster, makeLightView(s.lights[0], world), world, RasterConfig{}, map);
  ViewSample v;
  v.wsPos = {-0.2f, 0.0f, 0.0f};
  v.wsNormal = v.wsGeomNormal = {0, 1, 0};
  v.triId = v.objectId = 0;
  const ReceiverLookup r = lookupReceiver(v, glm::dvec3(s.lights[0].wsPosition), map.view, DepthBias{}, true);
  const double wL[2] = {1.0, 1.0};
  const PcssEstimate e = pcssEstimate(map, r, wL, depthRange(map).minDepth, 7, 1.0);
  ASSERT_TRUE(e.blockers);
  EXPECT_NEAR(e.zBlocker, 2.0, 1e-3);           // the occluder plane, 2 below the light
  EXPECT_NEAR(e.penumbraWorld[0], 1.0, 2e-3);  // (4 - 2) / 2 * 1
}

TEST(Filtered, VsmBleedsThroughOverlappingOccludersAndReductionHelps) {
  // Light bleeding (Lauritzen, GPU Gems 3 ch. 8): where a kernel holds texels of both
  // occluders, the two depths give a large variance and a loose Chebyshev bound, so
  // pixels that both occluders shadow come out too bright. The overlap region is
  // defined geometrically: receivers from which both plates block part of the light
  // (each plate's projection onto the light's plane meets the light, as in analytic.h).
  const Scene scene = loadScene(test::builtinScene("analytic_overlap"));
  const Frame truth = renderFrame(scene, "analytic", {});
  const AxisRect light{-0.5, 0.5, -0.5, 0.5, 4.0};
  const AxisRect plates[2] = {{-0.7, 0.1, -0.4, 0.4, 2.5}, {-0.1, 0.7, -0.3, 0.5, 0.6}};  // docs/scenes.md
  std::vector<std::uint8_t> overlap(truth.covered.size());
  int region = 0;
  for (std::size_t i = 0; i < overlap.size(); ++i) {
    const ViewSample& s = truth.samples[i];
    if (!s.covered()) continue;
    bool both = true;
    for (const AxisRect& o : plates) {
      const AxisRect one[1] = {o};
      both = both && analyticVisibility(light, one, glm::dvec3(s.wsPos)) < 1.0;
    }
    overlap[i] = both;
    region += both;
  }
  ASSERT_GT(region, 500);
  auto leak = [&](const std::string& bleed) {
    const Frame f = renderFrame(scene, "vsm", {{"kernel", "15"}, {"bleed", bleed}});
    return computeMetrics(f.vis, truth.vis, overlap, scene.camera.width, scene.camera.height).lightLeak;
  };
  const double without = leak("0"), with = leak("0.6");
  std::printf("vsm light leak in the overlap region: %.4f without reduction, %.4f with threshold 0.6 (%d pixels)\n",
              without, with, region);
  // Measured 0.179 and 0.0002 (4022 pixels).
  EXPECT_GT(without, 0.10);
  EXPECT_LT(with, 0.25 * without);
}

TEST(Filtered, EsmLeaksNearContactAsTheTheoryPredicts) {
  // A plank leaning on the ground: from (0, 0, 0) it rises to (2, 1, 0). With the light
  // straight above, the ground under the plank at x is occluded by plank points only
  // dz = x / 2 nearer the light. ESM returns exp(-c dz_n) (dz_n = dz over the map's
  // depth range, here 1), so next to the contact line, where c dz_n is small, it leaks
  // (V too bright), and the leak vanishes as the gap opens.
  const Scene scene = parseScene(R"({
    "camera": {"position": [1, 0.7, 3.5], "look_at": [1, 0.1, 0], "resolution": [320, 240]},
    "objects": [{"name": "ground", "primitive": "plane", "size": [8, 8]},
                {"name": "plank", "primitive": "plane", "size": [2.2360679, 1],
                 "transform": {"rotate_deg": [0, 0, 26.5650512], "translate": [1, 0.5, 0]}}],
    "lights": [{"type": "rect", "size": 0.1, "position": [1, 4, 0], "normal": [0, -1, 0], "up": [0, 0, -1],
                "map": {"resolution": 1024, "fov_deg": 60}}]})",
                                 "plank.json");
  const double c = 20.0;
  const Frame truth = renderFrame(scene, "reference", {{"samples", "64"}});
  const Frame esm = renderFrame(scene, "esm", {{"kernel", "1"}, {"exponent", std::to_string(c)}});
  int nearN = 0, farN = 0;
  double nearErr = 0.0, farErr = 0.0, theoryGap = 0.0;
  for (std::size_t i = 0; i < truth.vis.size(); ++i) {
    const ViewSample& s = truth.samples[i];
    if (!s.covered() || s.objectId != 0 || std::abs(s.wsPos.z) > 0.4f || truth.vis[i] > 0.02f) continue;
    const double x = s.wsPos.x, e = esm.vis[i] - truth.vis[i];
    if (x > 0.05 && x < 0.25) {
      nearErr += e;
      theoryGap += std::abs(esm.vis[i] - std::exp(-c * x / 2.0));
      ++nearN;
    } else if (x > 1.2 && x < 1.8) {
      farErr += e;
      ++farN;
    }
  }
  ASSERT_GT(nearN, 20);
  ASSERT_GT(farN, 20);
  EXPECT_GT(nearErr / nearN, 0.1);         // leak next to the contact: positive error
  EXPECT_LT(theoryGap / nearN, 0.05);      // of the size exp(-c dz) predicts
  EXPECT_NEAR(farErr / farN, 0.0, 0.01);   // gone once the gap is wide
}

TEST(Filtered, SummedAreaTableMatchesBruteForceOn2048Squared) {
  const int N = 2048;
  MapImage img;
  img.resize(N, N, 1);
  for (int y = 0; y < N; ++y)
    for (int x = 0; x < N; ++x) *img.at(x, y) = uniformFloat(hashCombine(static_cast<std::uint64_t>(x), y));
  SummedAreaTable sat;
  sat.build(img);
  for (int k = 0; k < 60; ++k) {
    // Integer boxes: the exact mean of the covered texels.
    const int x0 = static_cast<int>(hashCombine(k, 1) % (N - 300)), y0 = static_cast<int>(hashCombine(k, 2) % (N - 300));
    const int w = 1 + static_cast<int>(hashCombine(k, 3) % 299), h = 1 + static_cast<int>(hashCombine(k, 4) % 299);
    double brute = 0.0;
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x) brute += *img.at(x, y);
    brute /= static_cast<double>(w) * h;
    double mean;
    sat.boxMean(x0, y0, x0 + w, y0 + h, &mean);
    ASSERT_NEAR(mean, brute, 1e-5) << "box " << k;
    // Fractional boxes: area-weighted partial texels.
    const double fx0 = x0 + 0.3, fy0 = y0 + 0.7, fx1 = x0 + w + 0.45, fy1 = y0 + h + 0.2;
    double sum = 0.0;
    for (int y = y0; y <= y0 + h; ++y)
      for (int x = x0; x <= x0 + w; ++x) {
        const double cx = std::max(0.0, std::min(fx1, x + 1.0) - std::max(fx0, double(x)));
        const double cy = std::max(0.0, std::min(fy1, y + 1.0) - std::max(fy0, double(y)));
        sum += cx * cy * *img.at(x, y);
      }
    sat.boxMean(fx0, fy0, fx1, fy1, &mean);
    ASSERT_NEAR(mean, sum / ((fx1 - fx0) * (fy1 - fy0)), 1e-5) << "fractional box " << k;
  }
}

TEST(Filtered, ExactSummedAreaTableKeepsTinyBoxesNextToOnes) {
  // A map of 1s with a 20 x 20 block of 1e-35 (ESM's exp(c (z - 1)) of a surface
  // nearer the light than its surroundings). Inside the block every box mean is
  // 1e-35; a double table's prefix sums reach ~2000 there, so its differences are
  // rounding residue (~1e-13, 0 or negative).
  const int W = 64, H = 48;
  MapImage img;
  img.resize(W, H, 1);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) *img.at(x, y) = (x >= 20 && x < 40 && y >= 10 && y < 30) ? 1e-35f : 1.0f;
  ExactSummedAreaTable sat;
  sat.build(img, [](double v) { return v; });
  const double tiny = static_cast<double>(1e-35f);
  for (const auto& b : std::vector<std::array<double, 4>>{{20, 10, 40, 30}, {25.3, 12.7, 32.1, 19.9}, {21, 11, 22, 12}})
    EXPECT_NEAR(sat.boxMean(b[0], b[1], b[2], b[3]) / tiny, 1.0, 1e-9) << b[0] << "," << b[1];
  // A box half over the block: (area of 1s + area of 1e-35s * 1e-35) / area.
  EXPECT_NEAR(sat.boxMean(10.0, 15.0, 30.0, 25.0), 0.5, 1e-12);
  // Fractional edges against brute force on random values spanning 1e-35..1.
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      *img.at(x, y) = static_cast<float>(std::exp(-80.0 * uniformFloat(hashCombine(static_cast<std::uint64_t>(x), y))));
  sat.build(img, [](double v) { return v; });
  for (int k = 0; k < 200; ++k) {
    const double x0 = 40.0 * uniformFloat(hashCombine(k, 1)), y0 = 30.0 * uniformFloat(hashCombine(k, 2));
    const double x1 = x0 + 0.2 + 20.0 * uniformFloat(hashCombine(k, 3)), y1 = y0 + 0.2 + 15.0 * uniformFloat(hashCombine(k, 4));
    double sum = 0.0;
    for (int y = static_cast<int>(y0); y <= static_cast<int>(y1) && y < H; ++y)
      for (int x = static_cast<int>(x0); x <= static_cast<int>(x1) && x < W; ++x) {
        const double cx = std::max(0.0, std::min(x1, x + 1.0) - std::max(x0, double(x)));
        const double cy = std::max(0.0, std::min(y1, y + 1.0) - std::max(y0, double(y)));
        sum += cx * cy * static_cast<double>(*img.at(x, y));
      }
    const double brute = sum / ((x1 - x0) * (y1 - y0));
    ASSERT_NEAR(sat.boxMean(x0, y0, x1, y1) / brute, 1.0, 1e-9) << "box " << k;
  }
  EXPECT_EQ(ExactSummedAreaTable::toDouble(ExactSummedAreaTable::toFixed(1.0)), 1.0);
  EXPECT_EQ(ExactSummedAreaTable::toDouble(ExactSummedAreaTable::toFixed(std::ldexp(1.0, -150))), std::ldexp(1.0, -150));
}

/// A 2 x 2 platform at y = 1 on a floor at y = 0, and a 1 x 1 plate at y = 2 over
/// x in [2.5, 3.5], |z| <= 0.5, under a 1 x 1 light at y = 4 facing down.
///  * The platform's top is fully lit (nothing is between it and the light) and
///    is the nearest surface of the map, its surroundings (the floor) 1 farther:
///    ESM's exp(c (z - 1)) is e^-c there, next to 1s.
///  * The plate's umbra on the floor: a floor point (x, 0, z) sees light point
///    (lx, 4, lz) through y = 2 at ((x + lx) / 2, (z + lz) / 2), so it is blocked for
///    every light point iff x in [5.5, 6.5] and |z| <= 0.5.
Scene platformScene() {
  return parseScene(R"({
    "camera": {"position": [2, 14, 5], "look_at": [2, 0, 0], "fov_y_deg": 50, "resolution": [240, 180]},
    "objects": [{"name": "floor", "primitive": "plane", "size": [30, 30]},
                {"name": "platform", "primitive": "plane", "size": [2, 2], "transform": {"translate": [0, 1, 0]}},
                {"name": "plate", "primitive": "plane", "size": [1, 1], "transform": {"translate": [3, 2, 0]}}],
    "lights": [{"type": "rect", "size": 1, "position": [0, 4, 0], "normal": [0, -1, 0], "up": [0, 0, -1],
                "map": {"resolution": 512, "fov_deg": 130}}]})",
                    "platform.json");
}

TEST(Filtered, LitSurfacesNearerTheLightThanTheirSurroundingsStayLit) {
  // The defect: ESM's box prefilter with a running sum (fixed in a8f6128) and its
  // summed-area table (a double table, fixed with ExactSummedAreaTable) returned a
  // mean of 0 or rounding residue over the platform's e^-80 texels: V = 0.1 or 0 on
  // a lit surface. The earlier tests checked umbra and lit limits on receivers that
  // were the farthest surface of their kernels, where the sums do not cancel.
  const Scene scene = platformScene();
  std::vector<std::pair<std::string, Params>> configs;
  for (const char* k : {"1", "3", "5", "7"})
    for (const char* sat : {"false", "true"}) {
      configs.push_back({"esm", {{"kernel", k}, {"filter", "box"}, {"sat", sat}}});
      configs.push_back({"esm", {{"kernel", k}, {"filter", "box"}, {"sat", sat}, {"exponent", "40"}}});
    }
  configs.push_back({"esm", {{"filter", "gaussian"}}});
  configs.push_back({"esm", {{"exponent", "300"}}});  // log-space path
  for (const char* sat : {"false", "true"}) {
    configs.push_back({"pcss", {{"filter", "esm"}, {"sat", sat}}});
    configs.push_back({"pcss", {{"filter", "esm"}, {"sat", sat}, {"filter_taps", "9"}}});
  }
  for (const auto& [name, params] : configs) {
    std::string label = name;
    for (const auto& [k, v] : params) label += " " + k + "=" + v;
    const Frame f = renderFrame(scene, name, params);
    int top = 0, umbra = 0, floorLit = 0;
    double worstTop = 1.0, worstUmbra = 0.0;
    for (std::size_t i = 0; i < f.vis.size(); ++i) {
      const ViewSample& s = f.samples[i];
      if (!s.covered()) continue;
      const glm::vec3 p = s.wsPos;
      if (s.objectId == 1 && std::abs(p.x) < 0.95f && std::abs(p.z) < 0.95f) {
        worstTop = std::min(worstTop, static_cast<double>(f.vis[i]));
        ++top;
      } else if (s.objectId == 0 && p.x > 5.7f && p.x < 6.3f && std::abs(p.z) < 0.3f) {
        worstUmbra = std::max(worstUmbra, static_cast<double>(f.vis[i]));
        ++umbra;
      } else if (s.objectId == 0 && p.x < -2.0f) {
        EXPECT_GE(f.vis[i], 0.99f) << label << " floor at " << p.x << "," << p.z;
        ++floorLit;
      }
    }
    EXPECT_GT(top, 300) << label;
    EXPECT_GT(umbra, 20) << label;
    EXPECT_GT(floorLit, 300) << label;
    EXPECT_GE(worstTop, 0.99) << label << ": the platform's top is lit";
    EXPECT_LE(worstUmbra, 0.01) << label << ": the plate's umbra";
    if (HasFailure()) return;
  }
}

TEST(Filtered, EsmSummedAreaTablesRejectExponentsTheyCannotHold) {
  EXPECT_THROW(makeAlgorithm("esm", {{"sat", "true"}, {"exponent", "81"}}), InputError);
  EXPECT_NO_THROW(makeAlgorithm("esm", {{"sat", "false"}, {"exponent", "500"}}));
  EXPECT_THROW(makeAlgorithm("pcss", {{"filter", "esm"}, {"exponent", "100"}}), InputError);
}

TEST(Filtered, OrthographicMapsShowNoAcneOnUnoccludedSurfaces) {
  // Surfaces nothing can shadow (V = 1 everywhere) under lights with orthographic
  // maps fitted to the scene. The defect: the slope term of the bias used the
  // angle to the light's centre, but an orthographic map's rays run along the
  // light's normal, and the footprint was a texel's width only, although fitted
  // orthographic texels are not square. A wall facing the light's centre but struck
  // obliquely by the map's rays got a bias of 0.5 texel where its slope needs 1.9:
  // acne (19.6% of two_objects' pixels over-darkened with an orthographic map).
  //  1. A floor at y = 0 and a wall at z = -3 facing +z; light at (0, 3, 1) looking at
  //     (0, 0, -1). The map's rays, along (0, -3, -2), travel away from both
  //     surfaces' other parts, and both lie in front of the light's plane.
  //  2. A lone floor under a light 60 degrees from vertical.
  const std::vector<std::string> scenes = {R"({
    "camera": {"position": [0, 2.5, 6], "look_at": [0, 1, -2], "fov_y_deg": 60, "resolution": [200, 150]},
    "objects": [{"name": "floor", "primitive": "plane", "size": [8, 8], "transform": {"translate": [0, 0, 1]}},
                {"name": "wall", "primitive": "plane", "size": [8, 4],
                 "transform": {"rotate_deg": [90, 0, 0], "translate": [0, 2, -3]}}],
    "lights": [{"type": "rect", "size": 0.5, "position": [0, 3, 1], "look_at": [0, 0, -1],
                "map": {"projection": "orthographic", "resolution": [512, 256]}}]})",
                                           R"({
    "camera": {"position": [0, 9, 4], "look_at": [0, 0, 0], "fov_y_deg": 80, "resolution": [200, 150]},
    "objects": [{"name": "floor", "primitive": "plane", "size": [16, 6]}],
    "lights": [{"type": "rect", "size": 0.5, "position": [-5.196, 3, 0.5], "look_at": [0, 0, 0.5],
                "map": {"projection": "orthographic", "resolution": [256, 512]}}]})"};
  for (std::size_t k = 0; k < scenes.size(); ++k) {
    const Scene scene = parseScene(scenes[k], "ortho" + std::to_string(k) + ".json");
    for (const auto& [name, params] : std::vector<std::pair<std::string, Params>>{
             {"hard", {}}, {"pcf", {}}, {"pcss", {}}, {"pcss", {{"filter", "vsm"}}}, {"vsm", {}}, {"esm", {}}, {"csm", {}}}) {
      const Frame f = renderFrame(scene, name, params);
      int covered = 0, dark = 0;
      for (std::size_t i = 0; i < f.vis.size(); ++i) {
        // Skipped: 0.5 from the surfaces' outer edges and 0.25 from the corner of
        // scene 1, where filters legitimately mix in texels of the other surface or
        // empty ones at the farthest depth (effects of any projection, not acne).
        const glm::vec3 p = f.samples[i].wsPos;
        const bool inside = k == 0 ? std::abs(p.x) < 3.5f && p.z < 4.5f && p.y < 3.5f && p.y > 0.25f * (p.z < -2.99f) &&
                                         (p.z < -2.99f || p.z > -2.75f)
                                   : p.x < 7.5f;
        if (!f.covered[i] || !inside) continue;
        ++covered;
        dark += f.vis[i] < 0.99f;
      }
      EXPECT_GT(covered, 4000) << name << " scene " << k;
      EXPECT_EQ(dark, 0) << name << " scene " << k << ": over-darkened pixels on unoccluded surfaces";
    }
  }
}

/// analytic_overlap's frame 0: its light's depth map, and the receivers of every
/// seventh view sample that fall inside it (bias 0, receiver plane), with their pixel.
struct OverlapReceivers {
  LightDepthMap map;
  std::vector<std::pair<std::size_t, ReceiverLookup>> receivers;
};
OverlapReceivers overlapReceivers() {
  const Scene f = loadScene(test::builtinScene("analytic_overlap")).atFrame(0);
  WorldGeometry world;
  buildWorldGeometry(f, world);
  TileRasterizer raster;
  OverlapReceivers o;
  renderLightMap(raster, makeLightView(f.lights[0], world), world, RasterConfig{}, o.map);
  ViewSampleBuffer view;
  renderViewSamples(raster, makeCameraView(f.camera, world), world, RasterConfig{}, view);
  for (std::size_t i = 0; i < view.samples.size(); i += 7) {
    const ViewSample& s = view.samples[i];
    if (!s.covered()) continue;
    const ReceiverLookup r = lookupReceiver(s, glm::dvec3(f.lights[0].wsPosition), o.map.view, DepthBias{}, true);
    if (r.kind == ReceiverLookup::Kind::Inside) o.receivers.emplace_back(i, r);
  }
  return o;
}

TEST(Filtered, PyramidEarlyOutsChangeNothing) {
  // The min-max shortcuts must return exactly what the taps would.
  const OverlapReceivers o = overlapReceivers();
  MinMaxPyramid pyramid;
  pyramid.build(o.map);
  int decided = 0, checked = 0;
  for (const auto& [i, r] : o.receivers) {
    for (double width : {3.0, 9.0, 31.0}) {
      // At the smallest kernel that consults the pyramid and one more (smaller ones
      // never do, so with and without are the same path there).
      for (int taps : {kPcfPyramidMinTaps, kPcfPyramidMinTaps + 2}) {
        const PcfKernel k{taps, PcfSampling::Grid, true, false};
        const double with = pcfFilter(o.map, r, width, k, 0.0, &pyramid),
                     without = pcfFilter(o.map, r, width, k, 0.0, nullptr);
        ASSERT_EQ(with, without) << "pixel " << i << " width " << width << " taps " << taps;
        decided += pcfEarlyOut(o.map, r, width, pyramid) >= 0;
        ++checked;
      }
    }
  }
  EXPECT_GT(decided, checked / 4);  // the shortcut really is taken
}

TEST(Filtered, PcfConsultsThePyramidFromSevenTaps) {
  // A pyramid of an empty map (every texel +inf) says every kernel is lit. pcfFilter
  // must ignore it below kPcfPyramidMinTaps (the same values as without a pyramid)
  // and consult it from there (shadowed receivers then come out lit), so callers may
  // skip building one for small kernels and must build one for large ones.
  const OverlapReceivers o = overlapReceivers();
  LightDepthMap empty = o.map;
  std::fill(empty.lsDepth.begin(), empty.lsDepth.end(), std::numeric_limits<float>::infinity());
  MinMaxPyramid wrong;
  wrong.build(empty);
  const PcfKernel small{kPcfPyramidMinTaps - 2, PcfSampling::Grid, true, false};
  const PcfKernel large{kPcfPyramidMinTaps, PcfSampling::Grid, true, false};
  EXPECT_FALSE(pcfUsesPyramid(small));
  EXPECT_TRUE(pcfUsesPyramid(large));
  int shadowed = 0, changed = 0;
  for (const auto& [i, r] : o.receivers) {
    ASSERT_EQ(pcfFilter(o.map, r, 5.0, small, 0.0, &wrong), pcfFilter(o.map, r, 5.0, small, 0.0, nullptr))
        << "pixel " << i;
    const double without = pcfFilter(o.map, r, 7.0, large, 0.0, nullptr);
    if (without < 1.0) {
      ++shadowed;
      changed += pcfFilter(o.map, r, 7.0, large, 0.0, &wrong) != without;
    }
  }
  EXPECT_GT(shadowed, 100);
  EXPECT_EQ(changed, shadowed);  // every shadowed receiver read the (wrong) pyramid
}

TEST(Filtered, PoissonDiskIsWellSpreadInsideTheUnitDisk) {
  const auto& p = poissonDisk(25);
  ASSERT_EQ(p.size(), 25u);
  double minDist = 1e9;
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_LE(glm::length(p[i]), 1.0);
    for (std::size_t j = 0; j < i; ++j) minDist = std::min(minDist, glm::length(p[i] - p[j]));
  }
  // Best-candidate sets reach roughly 0.7 of the ideal packing distance sqrt(pi/n) ~ 0.35.
  EXPECT_GT(minDist, 0.2);
}

TEST(Filtered, IdenticalAcrossThreadsAndTiles) {
  const Scene scene = loadScene(test::builtinScene("analytic_overlap"));
  for (const auto& [name, params] : std::vector<std::pair<std::string, Params>>{
           {"pcf", {{"sampling", "poisson"}}}, {"pcss", {}}, {"pcss", {{"filter", "vsm"}, {"sat", "true"}}},
           {"vsm", {{"filter", "gaussian"}}}, {"esm", {}}, {"csm", {}}}) {
    const Frame a = renderFrame(scene, name, params, 1, 8);
    const Frame b = renderFrame(scene, name, params, 3, 128);
    EXPECT_EQ(a.vis, b.vis) << name;
  }
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

TEST(Filtered, FastFloorIsDefinedForEveryDouble) {
  // std::clamp lets NaN through, and converting NaN or a huge value to int is
  // undefined behaviour (-fsanitize=float-cast-overflow reported it).
  EXPECT_EQ(fastFloor(std::numeric_limits<double>::quiet_NaN()), -1073741824);
  EXPECT_EQ(fastFloor(1e300), 1073741824);
  EXPECT_EQ(fastFloor(-std::numeric_limits<double>::infinity()), -1073741824);
  EXPECT_EQ(fastFloor(-0.5), -1);
  EXPECT_EQ(fastFloor(2.0), 2);
}

TEST(Filtered, MipmappedCsmFollowsThePenumbraLikeItsSatVariant) {
  // On the `analytic` scene (exact visibility known) the filter width chosen per pixel
  // from the PCSS estimate must track the true penumbra much better than CSM's one
  // fixed kernel, with the mipmap's trilinear lookup close to the SAT's exact box.
  Scene scene = loadScene(test::builtinScene("analytic"));
  scene.camera.width = 160;
  scene.camera.height = 120;
  scene.lights[0].map.width = scene.lights[0].map.height = 256;
  const Frame exact = renderFrame(scene, "analytic", {});
  const Frame mip = renderFrame(scene, "mipcsm", {}), sat = renderFrame(scene, "mipcsm", {{"lookup", "sat"}});
  const Frame fixed = renderFrame(scene, "convolution", {});
  auto pen = [&](const Frame& f) { return computeMetrics(f.vis, exact.vis, exact.covered, 160, 120).penumbra.mae; };
  double between = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < mip.vis.size(); ++i)
    if (exact.covered[i]) {
      between += std::abs(mip.vis[i] - sat.vis[i]);
      ++n;
    }
  between /= n;
  std::printf("analytic penumbra MAE: mipcsm %.4f, mipcsm sat %.4f, convolution %.4f; |mip - sat| %.4f\n", pen(mip),
              pen(sat), pen(fixed), between);
  EXPECT_LT(pen(mip), 0.6 * pen(fixed));
  EXPECT_LT(pen(sat), 0.6 * pen(fixed));
  EXPECT_LT(between, 0.02);
}

}  // namespace
}  // namespace penumbra
