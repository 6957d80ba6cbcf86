// Warped, partitioned and adaptive shadow maps (shadows/light_views.h and the
// algorithms midpoint, lispsm, psm, cascades, adaptive): closed forms of the splits
// and of n_opt, LiSPSM's limit, cascade coverage, and the aliasing claims measured
// exactly against afsm's hard shadow.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "penumbra/eval/aliasing.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/light_views.h"
#include "penumbra/shadows/registry.h"
#include "test_support.h"

namespace penumbra {
namespace {

using Params = std::vector<std::pair<std::string, std::string>>;

TEST(CascadeSplits, EqualTheClosedForms) {
  // near 1, far 100, four cascades: log z_i = 100^(i/4) = 1, 10^0.5, 10, 10^1.5, 100;
  // uniform z_i = 1 + 99 i / 4; practical (lambda 0.5) their mean.
  const double r = std::sqrt(10.0);
  const std::vector<double> lg = {1.0, r, 10.0, 10.0 * r, 100.0}, un = {1.0, 25.75, 50.5, 75.25, 100.0};
  const auto L = cascadeSplits(1.0, 100.0, 4, SplitScheme::Logarithmic, 0.0);
  const auto U = cascadeSplits(1.0, 100.0, 4, SplitScheme::Uniform, 0.0);
  const auto P = cascadeSplits(1.0, 100.0, 4, SplitScheme::Practical, 0.5);
  const auto P1 = cascadeSplits(1.0, 100.0, 4, SplitScheme::Practical, 1.0);
  ASSERT_EQ(L.size(), 5u);
  for (int i = 0; i <= 4; ++i) {
    EXPECT_NEAR(L[i], lg[i], 1e-12 * lg[i]) << i;
    EXPECT_NEAR(U[i], un[i], 1e-12 * un[i]) << i;
    EXPECT_NEAR(P[i], 0.5 * (lg[i] + un[i]), 1e-12 * un[i]) << i;
    EXPECT_NEAR(P1[i], lg[i], 1e-12 * lg[i]) << i;
  }
  EXPECT_EQ(L.front(), 1.0);
  EXPECT_EQ(L.back(), 100.0);
  // Selection: [z_i, z_{i+1}); the last cascade also holds z = far.
  EXPECT_EQ(cascadeOf(U, 1.0), 0);
  EXPECT_EQ(cascadeOf(U, 25.74), 0);
  EXPECT_EQ(cascadeOf(U, 25.75), 1);
  EXPECT_EQ(cascadeOf(U, 100.0), 3);
  // Blend band of cascade 0 with blend 0.2: [25.75 - 0.2 * 24.75, 25.75) = [20.8, 25.75).
  EXPECT_EQ(cascadeBlendWeight(U, 0, 20.7, 0.2), 0.0);
  EXPECT_NEAR(cascadeBlendWeight(U, 0, 20.8 + 0.5 * 4.95, 0.2), 0.5, 1e-12);
  EXPECT_EQ(cascadeBlendWeight(U, 0, 25.75, 0.2), 0.0);  // the next cascade's own
  EXPECT_EQ(cascadeBlendWeight(U, 3, 99.0, 0.2), 0.0);    // no cascade after the last
}

TEST(Lispsm, NoptIsTheFormula) {
  // The study's equation (1) for gamma = 90 degrees: z_n + sqrt(z_f z_n) = 1 + 10.
  EXPECT_DOUBLE_EQ(lispsmNopt(1.0, 100.0, 1.0), 11.0);
  // Wimmer et al.'s general gamma: (4 + sqrt(64 * 4)) / sin(30 deg) = 20 / 0.5.
  EXPECT_NEAR(lispsmNopt(4.0, 64.0, 0.5), 40.0, 1e-12);
}

/// A sun, a world box and focus points on a ground strip in front of a camera.
struct GroundSetup {
  Light sun;
  WorldGeometry world;
  RasterView camera;
  std::vector<glm::dvec3> focus;
  double zNear = 0, zFar = 0;
};

GroundSetup groundSetup() {
  GroundSetup s;
  s.sun.shape = LightShape::Directional;
  s.sun.wsNormal = glm::normalize(glm::vec3(1.0f, -0.5f, -0.3f));
  s.world.boundsMin = {-20, 0, -200};
  s.world.boundsMax = {20, 5, 5};
  s.camera.wsEye = {0, 1.5, 0};
  s.camera.basis = makeBasis({0, -0.1, -1}, {0, 1, 0});
  s.camera.width = 320;
  s.camera.height = 180;
  s.camera.tanHalfY = std::tan(glm::radians(25.0));
  s.camera.tanHalfX = s.camera.tanHalfY * 320 / 180;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 9; ++j) s.focus.emplace_back(-4.0 + j, 0.0, -3.0 - 4.5 * i);
  s.zNear = 1e300;
  s.zFar = -1e300;
  for (const auto& p : s.focus) {
    s.zNear = std::min(s.zNear, s.camera.viewDepth(p));
    s.zFar = std::max(s.zFar, s.camera.viewDepth(p));
  }
  return s;
}

TEST(Lispsm, AnInfiniteWarpIsTheUniformMap) {
  const GroundSetup s = groundSetup();
  Basis frame;
  double sinGamma = 0.0;
  ASSERT_TRUE(lispsmBasis(s.sun, s.camera, frame, sinGamma));
  const RasterView uniform = uniformViewInFrame(s.sun, frame, s.world, s.focus, 512, 512, 4.0);
  WarpInfo info;
  const RasterView huge = lispsmView(s.sun, s.world, s.camera, s.focus, s.zNear, s.zFar, 1e8, 512, 512, 4.0, &info);
  const RasterView opt = lispsmView(s.sun, s.world, s.camera, s.focus, s.zNear, s.zFar, 0.0, 512, 512, 4.0);
  ASSERT_TRUE(info.warped);
  ASSERT_EQ(huge.kind, ProjectionKind::General);
  double maxHuge = 0.0, maxOpt = 0.0;
  for (const glm::dvec3& p : s.focus) {
    const glm::dvec3 a = uniform.project(p), b = huge.project(p), c = opt.project(p);
    maxHuge = std::max({maxHuge, std::abs(a.x - b.x), std::abs(a.y - b.y)});
    maxOpt = std::max({maxOpt, std::abs(a.x - c.x), std::abs(a.y - c.y)});
    // Texels are light lines whatever the warp: a point moved towards the sun stays in its texel.
    const glm::dvec3 up = p - glm::dvec3(s.sun.wsNormal) * 3.0;
    const glm::dvec3 cu = opt.project(up);
    EXPECT_NEAR(cu.x, c.x, 1e-6);
    EXPECT_NEAR(cu.y, c.y, 1e-6);
    EXPECT_LT(opt.viewDepth(up), opt.viewDepth(p));
  }
  // n = 1e8 against a focus 180 deep: texel positions agree to O(depth / n) of the map.
  EXPECT_LT(maxHuge, 1e-3);
  EXPECT_GT(maxOpt, 20.0);  // while n_opt warps the map
}

/// Renders `scene` with `algo` at the camera and map sizes given, with footprints.
struct Rendered {
  LargeVector<float> vis;
  std::vector<float> footprint;
  std::vector<std::uint8_t> covered;
  LargeVector<ViewSample> samples;
  std::vector<LightDepthMap> maps;
  std::vector<std::string> labels;
  Counters counters;
  RasterView camera;
  Light light;
};

Rendered run(const Scene& scene, const std::string& algo, const Params& p, int width, int map, int threads = 0,
        int tile = 32) {
  ConfiguredAlgorithm a = makeAlgorithm(algo, p);
  RenderOptions o;
  o.setAllTiles(tile);  // camera and light passes
  o.threads = threads;
  o.resolution = glm::ivec2(width, width * 9 / 16);
  o.mapSize = glm::ivec2(map, map);
  o.texelFootprint = true;
  FrameRenderer r(o);
  const FrameOutput& f = r.render(scene, 0, *a.algorithm);
  Rendered out{f.lights[0].visibility, f.lights[0].texelFootprint, {}, f.view.samples, f.lights[0].maps, {},
          f.lights[0].counters, f.camera, f.scene.lights[0]};
  for (const auto& s : f.view.samples) out.covered.push_back(s.covered() ? 1 : 0);
  for (const auto& pass : f.lights[0].passes) out.labels.push_back(pass.label);
  return out;
}

double counter(const Rendered& r, const std::string& name) {
  for (const auto& [k, v] : r.counters)
    if (k == name) return v;
  ADD_FAILURE() << "no counter " << name;
  return 0.0;
}

TEST(Lispsm, PlansNoptForTheViewsFittedDepths) {
  const Scene scene = loadScene(test::builtinScene("sun_ground"));
  const Rendered r = run(scene, "lispsm", {}, 240, 256);
  // Independently: the covered samples' depth range and the angle between the view
  // and light directions.
  double zn = 1e300, zf = -1e300;
  for (const ViewSample& s : r.samples)
    if (s.covered()) {
      zn = std::min(zn, static_cast<double>(s.viewDepth));
      zf = std::max(zf, static_cast<double>(s.viewDepth));
    }
  const glm::dvec3 v = glm::normalize(glm::dvec3(scene.camera.wsLookAt - scene.camera.wsPosition));
  const glm::dvec3 l = glm::normalize(glm::dvec3(r.light.wsNormal));
  const double sinGamma = std::sqrt(1.0 - glm::dot(v, l) * glm::dot(v, l));
  const double expected = (zn + std::sqrt(zn * zf)) / sinGamma;
  EXPECT_NEAR(counter(r, "sin_gamma"), sinGamma, 1e-6);
  EXPECT_NEAR(counter(r, "n_opt"), expected, 1e-5 * expected);
  EXPECT_NEAR(counter(r, "n"), expected, 1e-5 * expected);
  EXPECT_EQ(counter(r, "warped"), 1.0);
}

/// Which map decides each pixel, from the pass labels "cascade i".
int passOfCascade(const Rendered& r, int c) {
  for (std::size_t k = 0; k < r.labels.size(); ++k)
    if (r.labels[k] == "cascade " + std::to_string(c)) return static_cast<int>(k);
  return -1;
}

bool inside(const RasterView& v, const glm::dvec3& p) {
  if (!v.inDepthRange(p)) return false;
  const glm::dvec3 q = v.project(p);
  return q.x >= 0.0 && q.x < v.width && q.y >= 0.0 && q.y < v.height;
}

TEST(Cascades, EveryViewSampleFallsInExactlyOneCascadeOrItsBlendBand) {
  const Scene scene = loadScene(test::builtinScene("sun_ground"));
  for (const double blend : {0.0, 0.25}) {
    SCOPED_TRACE(blend);
    const Rendered r = run(scene, "cascades", {{"blend", std::to_string(blend)}}, 240, 512);
    double zn = 1e300, zf = -1e300;
    for (const ViewSample& s : r.samples)
      if (s.covered()) {
        zn = std::min(zn, static_cast<double>(s.viewDepth));
        zf = std::max(zf, static_cast<double>(s.viewDepth));
      }
    // The splits are the practical scheme's closed form (lambda 0.5, four cascades).
    std::vector<double> z(5);
    for (int i = 0; i <= 4; ++i) {
      z[i] = counter(r, "split_" + std::to_string(i));
      const double expected = 0.5 * zn * std::pow(zf / zn, i / 4.0) + 0.5 * (zn + (zf - zn) * i / 4.0);
      EXPECT_NEAR(z[i], expected, 1e-9 * expected) << i;
    }
    int banded = 0;
    for (std::size_t p = 0; p < r.samples.size(); ++p) {
      const ViewSample& s = r.samples[p];
      if (!s.covered()) continue;
      const double d = s.viewDepth;
      int holders = 0, c = -1;
      for (int i = 0; i < 4; ++i)
        if ((d >= z[i] && d < z[i + 1]) || (i == 3 && d == z[4])) {
          ++holders;
          c = i;
        }
      ASSERT_EQ(holders, 1) << "pixel " << p << " depth " << d;
      const int m = passOfCascade(r, c);
      ASSERT_GE(m, 0);
      EXPECT_TRUE(inside(r.maps[m].view, glm::dvec3(s.wsPos))) << "pixel " << p << " cascade " << c;
      // In the band at the far end of its cascade it is in the next cascade's map too.
      if (c < 3 && d >= z[c + 1] - blend * (z[c + 1] - z[c])) {
        ++banded;
        const int next = passOfCascade(r, c + 1);
        ASSERT_GE(next, 0);
        EXPECT_TRUE(inside(r.maps[next].view, glm::dvec3(s.wsPos))) << "pixel " << p << " band of " << c;
      }
    }
    if (blend > 0.0) {
      EXPECT_GT(banded, 100);
    }
  }
}

/// Mismatch and footprint of `algo` against afsm's exact hard shadow.
AliasingMetrics aliasing(const Scene& scene, const std::string& algo, const Params& p, int width, int map,
                         const Rendered& exact) {
  const Rendered r = run(scene, algo, p, width, map);
  return computeAliasing(r.vis, exact.vis, exact.covered, r.footprint, static_cast<int>(width),
                         static_cast<int>(r.samples.size() / width));
}

TEST(Aliasing, OnTheGroundPlaneCascadesAndLispsmBeatTheUniformMapOfEqualTexels) {
  // The ground seen from 1.5 above it: a uniform map's texels cover many pixels near
  // the camera (perspective aliasing). At equal texels (one 512^2 map, four 256^2
  // cascades, one 512^2 LiSPSM map) partitioning and warping shrink the footprint of
  // the texels where the view needs them, so fewer pixels differ from the exact shadow.
  const Scene scene = loadScene(test::builtinScene("sun_ground"));
  const int W = 320;
  const Rendered exact = run(scene, "afsm", {{"samples", "1"}}, W, 512);
  const AliasingMetrics uniform = aliasing(scene, "hard", {}, W, 512, exact);
  const AliasingMetrics cascades = aliasing(scene, "cascades", {}, W, 512, exact);
  const AliasingMetrics lispsm = aliasing(scene, "lispsm", {}, W, 512, exact);
  std::printf("sun_ground %dx%d, 512^2 texels: mismatch uniform %.4f, cascades %.4f, lispsm %.4f; median texel "
              "footprint %.2f, %.2f, %.2f px\n",
              W, W * 9 / 16, uniform.mismatch, cascades.mismatch, lispsm.mismatch, uniform.footprintMedian,
              cascades.footprintMedian, lispsm.footprintMedian);
  // The footprint analysis: both shrink the texels the view sees...
  EXPECT_LT(cascades.footprintMedian, 0.75 * uniform.footprintMedian);
  EXPECT_LT(lispsm.footprintMedian, 0.75 * uniform.footprintMedian);
  // ... and so the shadows' mismatch against the exact answer.
  EXPECT_LT(cascades.mismatch, 0.75 * uniform.mismatch);
  EXPECT_LT(lispsm.mismatch, 0.75 * uniform.mismatch);
  EXPECT_GT(uniform.mismatch, 0.01);  // the comparison is not between near-zeros
}

TEST(Aliasing, AdaptivePagesRemoveEdgeAliasingWithinTheirBudget) {
  // Pages of a fixed size (split_texels=false): the root alone is the uniform map;
  // with a budget of 16 the pages go where the view's shadow edges are undersampled.
  const Scene scene = loadScene(test::builtinScene("sun_ground"));
  const int W = 320;
  const Rendered exact = run(scene, "afsm", {{"samples", "1"}}, W, 256);
  const AliasingMetrics one = aliasing(scene, "adaptive", {{"pages", "1"}, {"split_texels", "false"}}, W, 256, exact);
  const AliasingMetrics many = aliasing(scene, "adaptive", {{"pages", "16"}, {"split_texels", "false"}}, W, 256, exact);
  const AliasingMetrics uniform = aliasing(scene, "hard", {}, W, 256, exact);
  std::printf("sun_ground adaptive 256^2 pages: mismatch 1 page %.4f, 16 pages %.4f (uniform map %.4f)\n", one.mismatch,
              many.mismatch, uniform.mismatch);
  EXPECT_NEAR(one.mismatch, uniform.mismatch, 0.1 * uniform.mismatch);  // the root is the uniform map
  EXPECT_LT(many.mismatch, 0.5 * one.mismatch);
}

TEST(Midpoint, RemovesAcneOnAClosedSphereWithoutBias) {
  // A lone closed sphere: it is convex, so exactly the facets facing the light are lit.
  // With zero bias, hard shadows compare a surface with its own rasterized depth and
  // self-shadow (acne) on its lit side; the mid-point lies between the sphere's front
  // and back layers, so its lit side is clear of it. Facets within the terminator
  // band (cos theta < 0.2), where the two layers meet, are not counted.
  for (const char* light : {R"({"type": "directional", "direction": [0.3, -1, -0.4], "map": {"resolution": 256}})",
                            R"({"type": "spot", "fov_deg": 40, "position": [2, 5, 3], "look_at": [0, 0, 0],
                                "map": {"resolution": 256}})"}) {
    SCOPED_TRACE(light);
    const Scene scene = parseScene(std::string(R"({
      "camera": {"position": [0, 1.2, 3.5], "look_at": [0, 0, 0], "fov_y_deg": 45, "resolution": [160, 90]},
      "objects": [{"name": "ball", "primitive": "sphere", "radius": 1, "segments": 48, "rings": 24}],
      "lights": [)") + light + "]}",
                                   "sphere.json");
    ASSERT_TRUE(scene.objects[0].mesh->closed);
    auto overDark = [&](const std::string& algo) {
      const Rendered r = run(scene, algo, {{"bias", "0"}, {"slope_bias", "0"}}, 160, 256);
      const LightCentre c = r.light.centre();
      int lit = 0, dark = 0;
      for (std::size_t p = 0; p < r.samples.size(); ++p) {
        const ViewSample& s = r.samples[p];
        if (!s.covered()) continue;
        const glm::dvec3 toLight = glm::normalize(c.toLight(glm::dvec3(s.wsPos)));
        if (glm::dot(glm::dvec3(s.wsGeomNormal), toLight) < 0.2) continue;
        ++lit;
        dark += r.vis[p] < 0.5f;
      }
      EXPECT_GT(lit, 1000);
      return static_cast<double>(dark) / lit;
    };
    const double hard = overDark("hard"), mid = overDark("midpoint");
    std::printf("zero bias, lit side of the sphere: hard shadows %.4f of pixels dark, midpoint %.4f\n", hard, mid);
    EXPECT_GT(hard, 0.05);
    EXPECT_LT(mid, 0.002);
  }
}

TEST(Psm, TheSunsSideInPostPerspectiveSpaceFollowsTheView) {
  // Facing the sun (duelling frusta) the sun is a point in front of the camera in
  // post-perspective space (w > 0); with the sun behind or beside the viewer it lies
  // "beyond infinity" (w < 0). Both warp.
  const Rendered d = run(loadScene(test::builtinScene("sun_duelling")), "psm", {}, 160, 256);
  const Rendered g = run(loadScene(test::builtinScene("sun_ground")), "psm", {}, 160, 256);
  EXPECT_GT(counter(d, "light_pps_w"), 0.0);
  EXPECT_LT(counter(g, "light_pps_w"), 0.0);
  EXPECT_EQ(counter(d, "warped"), 1.0);
  EXPECT_EQ(counter(g, "warped"), 1.0);
}

TEST(Psm, FallsBackToTheUniformMapWhenTheSunIsAmongTheReceivers) {
  // Two walls facing the camera fill the view, at depths 5 and 100; the sun shines from
  // just above the view axis, in front of the camera. In post-perspective space it lies
  // 0.1 beyond the far wall's image (at z = (f + n) / (f - n)) with receivers all around
  // it laterally: no single perspective from it holds them (some are behind its image
  // plane).
  Light sun;
  sun.shape = LightShape::Directional;
  sun.wsNormal = -glm::normalize(glm::vec3(0.05f, 0.1f, -1.0f));  // towards the sun: in front, slightly up
  WorldGeometry world;
  world.boundsMin = {-60, -60, -101};
  world.boundsMax = {60, 60, 0};
  RasterView cam;
  cam.wsEye = {0, 0, 0};
  cam.basis = makeBasis({0, 0, -1}, {0, 1, 0});
  cam.width = cam.height = 100;
  cam.tanHalfX = cam.tanHalfY = std::tan(glm::radians(30.0));
  std::vector<glm::dvec3> focus;
  for (int i = -10; i <= 10; ++i)
    for (int j = -10; j <= 10; ++j) {
      focus.emplace_back(0.25 * i, 0.25 * j, -5.0);
      focus.emplace_back(5.0 * i, 5.0 * j, -100.0);
    }
  WarpInfo info;
  const RasterView v = psmView(sun, world, cam, focus, 5.0, 100.0, true, 256, 256, 4.0, &info);
  EXPECT_TRUE(info.fallback);
  EXPECT_FALSE(info.warped);
  EXPECT_GT(info.pssLightW, 0.0);
  EXPECT_EQ(v.kind, ProjectionKind::Orthographic);  // the uniform map
  for (const glm::dvec3& p : focus) EXPECT_TRUE(inside(v, p));
}

TEST(Psm, CastersBehindTheCameraStillShadowTheView) {
  // Towers behind the camera shadow the view. Texels are light lines, so PSM keeps
  // them with or without the paper's move-back (which only weakens the warp).
  const Scene scene = loadScene(test::builtinScene("sun_behind"));
  const int W = 240;
  const Rendered exact = run(scene, "afsm", {{"samples", "1"}}, W, 512);
  int shadowed = 0;
  for (std::size_t p = 0; p < exact.vis.size(); ++p) shadowed += exact.covered[p] && exact.vis[p] < 0.5f;
  ASSERT_GT(shadowed, static_cast<int>(exact.vis.size() / 10));
  const Rendered moved = run(scene, "psm", {}, W, 512), still = run(scene, "psm", {{"move_back", "false"}}, W, 512);
  EXPECT_GT(counter(moved, "move_back"), 1.0);
  EXPECT_EQ(counter(still, "move_back"), 0.0);
  for (const Rendered* r : {&moved, &still}) {
    const AliasingMetrics m =
        computeAliasing(r->vis, exact.vis, exact.covered, {}, W, static_cast<int>(r->vis.size() / W));
    EXPECT_LT(m.leak, 0.01);  // no shadow of the towers lost
  }
}

TEST(Warped, IdenticalAcrossThreadsAndTiles) {
  const Scene scene = loadScene(test::builtinScene("sun_ground"));
  for (const auto& [algo, p] : std::vector<std::pair<std::string, Params>>{{"midpoint", {}},
                                                                           {"lispsm", {}},
                                                                           {"psm", {{"filter", "pcf"}}},
                                                                           {"cascades", {{"warp", "lispsm"}}},
                                                                           {"cascades", {{"blend", "0.2"}}},
                                                                           {"adaptive", {}}}) {
    const Rendered a = run(scene, algo, p, 160, 256, 1, 8), b = run(scene, algo, p, 160, 256, 3, 128);
    EXPECT_EQ(a.vis, b.vis) << algo;
    EXPECT_EQ(a.footprint, b.footprint) << algo;
    EXPECT_EQ(a.labels, b.labels) << algo;
  }
}

}  // namespace
}  // namespace penumbra
