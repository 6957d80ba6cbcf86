// Planar depth: the rasterized depth of a plane equals the analytic ray-plane
// intersection at sampled pixel centres, for perspective and orthographic views,
// in both the light-map (lsDepth) and the view-sample (wsPos, viewDepth) products.
#include <gtest/gtest.h>

#include <cmath>

#include "penumbra/raster/light_map.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/scenes/primitives.h"
#include "test_support.h"

namespace penumbra {
namespace {

/// A large tilted quad: the plane through `origin` with normal n.
WorldGeometry tiltedPlane(const glm::dvec3& origin, const glm::dvec3& n, double size) {
  WorldGeometry w;
  const Basis b = makeBasis(n, {0, 1, 0.3});
  const glm::dvec3 u = b.right * size, v = b.up * size;
  w.wsPositions = {glm::vec3(origin - u - v), glm::vec3(origin + u - v), glm::vec3(origin + u + v),
                   glm::vec3(origin - u + v)};
  w.wsNormals.assign(4, glm::vec3(0.0f));
  w.triangles = {{0, 1, 2}, {0, 2, 3}};
  w.triObject = {0, 0};
  w.boundsMin = glm::vec3(origin - glm::dvec3(size * 2));
  w.boundsMax = glm::vec3(origin + glm::dvec3(size * 2));
  return w;
}

/// Depth along `view`'s forward axis where the ray through (sx, sy) meets the plane.
double analyticDepth(const RasterView& view, double sx, double sy, const glm::dvec3& p0, const glm::dvec3& n) {
  const Ray r = view.ray(sx, sy);
  const double t = glm::dot(p0 - r.origin, n) / glm::dot(r.dir, n);
  return glm::dot(r.origin + r.dir * t - view.wsEye, view.basis.forward);
}

void checkPlaneDepth(RasterView view, const char* what) {
  // Plane 5 units in front of the eye, tilted 50 degrees from facing the view.
  const glm::dvec3 n = glm::normalize(-view.basis.forward + view.basis.right * 1.2 + view.basis.up * 0.3);
  const glm::dvec3 p0 = view.wsEye + view.basis.forward * 5.0;
  const WorldGeometry world = tiltedPlane(p0, n, 40.0);
  TileRasterizer r;
  LightDepthMap map;
  renderLightMap(r, view, world, RasterConfig{16, CullMode::None, false}, map);
  ViewSampleBuffer vs;
  renderViewSamples(r, view, world, RasterConfig{32, CullMode::None, false}, vs);
  int checked = 0;
  for (int y = 1; y < view.height; y += 7)
    for (int x = 2; x < view.width; x += 5) {
      const double expected = analyticDepth(view, x + 0.5, y + 0.5, p0, n);
      const float got = map.depthAt(x, y);
      ASSERT_TRUE(std::isfinite(got)) << what << " texel " << x << "," << y;
      // The map's depth comes from the float depth plane of the snapped triangle:
      // relative error of a few float ulps, plus the snap (1/512 px) times the slope.
      EXPECT_NEAR(got, expected, 2e-5 * expected) << what << " lsDepth at " << x << "," << y;
      const ViewSample& s = vs.at(x, y);
      ASSERT_TRUE(s.covered());
      EXPECT_NEAR(s.viewDepth, expected, 2e-6 * expected) << what << " viewDepth at " << x << "," << y;
      EXPECT_NEAR(glm::dot(glm::dvec3(s.wsPos) - p0, n), 0.0, 1e-5) << what << " wsPos off the plane";
      EXPECT_NEAR(glm::dot(glm::dvec3(s.wsGeomNormal), view.wsEye - glm::dvec3(s.wsPos)) > 0.0, 1.0, 0.0);
      ++checked;
    }
  EXPECT_GT(checked, 100);
}

TEST(Depth, PerspectivePlaneMatchesRayIntersection) {
  RasterView v;
  v.kind = ProjectionKind::Perspective;
  v.wsEye = {1.0, 2.0, 3.0};
  v.basis = makeBasis({0.2, -0.3, -1.0}, {0, 1, 0});
  v.width = 97;
  v.height = 71;
  v.tanHalfY = std::tan(glm::radians(50.0) / 2);
  v.tanHalfX = v.tanHalfY * v.width / v.height;
  v.nearPlane = 0.01;
  checkPlaneDepth(v, "perspective");
}

TEST(Depth, OrthographicPlaneMatchesRayIntersection) {
  RasterView v;
  v.kind = ProjectionKind::Orthographic;
  v.wsEye = {-2.0, 4.0, 1.0};
  v.basis = makeBasis({0.0, -1.0, 0.1}, {0, 0, -1});
  v.width = 80;
  v.height = 64;
  v.halfWidth = 3.0;
  v.halfHeight = 2.4;
  v.nearPlane = 0.1;
  v.farPlane = 50.0;
  checkPlaneDepth(v, "orthographic");
}

TEST(Depth, NearerTriangleWinsAndEmptyTexelsAreInfinite) {
  RasterView v = test::pixelAlignedOrthoView(32, 32);
  WorldGeometry w;
  // Two overlapping squares: the second is nearer (z = -2 vs z = -4 means viewDepth 2 < 4).
  auto quad = [&](double x0, double y0, double x1, double y1, float z) {
    const auto b = static_cast<unsigned>(w.wsPositions.size());
    for (auto [sx, sy] : {std::pair{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}) {
      glm::vec3 p = test::screenToWorld(v, sx, sy);
      p.z = z;
      w.wsPositions.push_back(p);
    }
    w.triangles.push_back({b, b + 1, b + 2});
    w.triangles.push_back({b, b + 2, b + 3});
  };
  quad(0, 0, 20, 20, -4.0f);
  quad(10, 10, 30, 30, -2.0f);
  w.wsNormals.assign(w.wsPositions.size(), glm::vec3(0.0f));
  w.triObject.assign(w.triangles.size(), 0);
  TileRasterizer r;
  LightDepthMap map;
  renderLightMap(r, v, w, RasterConfig{8, CullMode::None, false}, map, LightMapPayloads{true});
  EXPECT_NEAR(map.depthAt(5, 5), 4.0, 1e-5);
  EXPECT_NEAR(map.depthAt(15, 15), 2.0, 1e-5);  // overlap: nearer square
  EXPECT_NEAR(map.depthAt(25, 25), 2.0, 1e-5);
  EXPECT_TRUE(std::isinf(map.depthAt(31, 0)));
  EXPECT_EQ(map.triId[31], kNoPrim);
  EXPECT_GE(map.triId[15 * 32 + 15], 2u);
}

TEST(Depth, NearPlaneClippingKeepsTheVisiblePart) {
  // A floor plane that passes under and behind the camera must be clipped at the
  // near plane, not dropped or wrapped around.
  RasterView v;
  v.kind = ProjectionKind::Perspective;
  v.wsEye = {0.0, 1.0, 0.0};
  v.basis = makeBasis({0.0, -0.3, -1.0}, {0, 1, 0});
  v.width = 64;
  v.height = 48;
  v.tanHalfY = std::tan(glm::radians(60.0) / 2);
  v.tanHalfX = v.tanHalfY * v.width / v.height;
  v.nearPlane = 0.05;
  WorldGeometry w = tiltedPlane({0, 0, 0}, {0, 1, 0}, 1e4);
  TileRasterizer r;
  ViewSampleBuffer vs;
  renderViewSamples(r, v, w, RasterConfig{16, CullMode::None, false}, vs);
  EXPECT_GT(r.stats().clipped, 0u);
  for (int y = 0; y < v.height; ++y)
    for (int x = 0; x < v.width; ++x) {
      const Ray ray = v.ray(x + 0.5, y + 0.5);
      if (ray.dir.y >= 0.0) {
        ASSERT_FALSE(vs.at(x, y).covered()) << "above the horizon " << x << "," << y;
        continue;
      }
      const glm::dvec3 hit = ray.origin + ray.dir * (-ray.origin.y / ray.dir.y);
      if (std::max(std::abs(hit.x), std::abs(hit.z)) > 5e3) continue;  // near the far edge or horizon
      ASSERT_TRUE(vs.at(x, y).covered()) << "floor " << x << "," << y;
      EXPECT_EQ(vs.at(x, y).wsPos.y, 0.0f);
    }
}

TEST(ViewSamples, InterpolatedNormalsFollowTheSphereThroughPerspective) {
  // A finely tessellated sphere seen in strong perspective. Perspective-correct
  // barycentrics make the interpolated vertex normal at each pixel match the true
  // sphere normal at the visible point, up to the O(h^2) faceting error.
  const Scene scene = parseScene(R"({
    "camera": {"position": [0.3, 0.4, 1.6], "look_at": [0, 0, 0], "fov_y_deg": 70, "resolution": [96, 96]},
    "objects": [{"name": "ball", "primitive": "sphere", "radius": 1.0, "segments": 128, "rings": 64}],
    "lights": [{"type": "spot", "fov_deg": 60, "position": [0, 4, 0], "look_at": [0, 0, 0]}]})",
                                 "sphere.json");
  WorldGeometry world;
  buildWorldGeometry(scene.atFrame(0), world);
  const RasterView cam = makeCameraView(scene.camera, world);
  TileRasterizer r;
  ViewSampleBuffer vs;
  renderViewSamples(r, cam, world, RasterConfig{16, CullMode::None, false}, vs);
  int n = 0;
  double worst = 0.0;
  for (const ViewSample& s : vs.samples) {
    if (!s.covered()) continue;
    const glm::dvec3 truth = glm::normalize(glm::dvec3(s.wsPos));
    worst = std::max(worst, 1.0 - glm::dot(truth, glm::dvec3(s.wsNormal)));
    EXPECT_NEAR(glm::length(glm::dvec3(s.wsPos)), 1.0, 1e-3);  // on the inscribed facets
    ++n;
  }
  EXPECT_GT(n, 3000);
  EXPECT_LT(worst, 1e-4);
}

}  // namespace
}  // namespace penumbra
