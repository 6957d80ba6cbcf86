// The filtered shadow-map family against independently derived expectations.
#include <gtest/gtest.h>

#include <cmath>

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
  std::vector<float> vis;
  std::vector<ViewSample> samples;
  std::vector<std::uint8_t> covered;
};

Frame renderFrame(const Scene& scene, const std::string& algo, const Params& p, int threads = 0, int tile = 32) {
  ConfiguredAlgorithm a = makeAlgorithm(algo, p);
  FrameRenderer r(RenderOptions{tile, threads, CullMode::None, 0});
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

TEST(Filtered, PyramidEarlyOutsChangeNothing) {
  // The min-max shortcuts must return exactly what the taps would.
  const Scene scene = loadScene(test::builtinScene("analytic_overlap"));
  const Scene f = scene.atFrame(0);
  WorldGeometry world;
  buildWorldGeometry(f, world);
  TileRasterizer raster;
  LightDepthMap map;
  renderLightMap(raster, makeLightView(f.lights[0], world), world, RasterConfig{}, map);
  MinMaxPyramid pyramid;
  pyramid.build(map);
  ViewSampleBuffer view;
  renderViewSamples(raster, makeCameraView(f.camera, world), world, RasterConfig{}, view);
  int decided = 0, checked = 0;
  for (std::size_t i = 0; i < view.samples.size(); i += 7) {
    const ViewSample& s = view.samples[i];
    if (!s.covered()) continue;
    const ReceiverLookup r = lookupReceiver(s, glm::dvec3(f.lights[0].wsPosition), map.view, DepthBias{}, true);
    if (r.kind != ReceiverLookup::Kind::Inside) continue;
    for (double width : {3.0, 9.0, 31.0}) {
      const PcfKernel k{5, PcfSampling::Grid, true, false};
      const double with = pcfFilter(map, r, width, k, 0.0, &pyramid), without = pcfFilter(map, r, width, k, 0.0, nullptr);
      ASSERT_EQ(with, without) << "pixel " << i << " width " << width;
      decided += pcfEarlyOut(map, r, width, pyramid) >= 0;
      ++checked;
    }
  }
  EXPECT_GT(decided, checked / 4);  // the shortcut really is taken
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
