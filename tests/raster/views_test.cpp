// General (projective) views, cropped views, directional fits, the second depth
// layer and the texel footprint. Expected values are closed forms or the existing
// perspective and orthographic views, which the depth tests check analytically.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "penumbra/raster/footprint.h"
#include "penumbra/raster/light_map.h"
#include "penumbra/raster/view_samples.h"
#include "test_support.h"

namespace penumbra {
namespace {

/// Quads parallel to the image plane of `v`, one per depth, each a square of `half`
/// world units centred `offset` apart along right, all at the given view depths.
WorldGeometry stackedQuads(const RasterView& v, const std::vector<double>& depths, double half, double offset) {
  WorldGeometry w;
  for (std::size_t i = 0; i < depths.size(); ++i) {
    const glm::dvec3 c = v.wsEye + v.basis.forward * depths[i] + v.basis.right * (offset * static_cast<double>(i));
    const auto base = static_cast<std::uint32_t>(w.wsPositions.size());
    for (const auto& [sx, sy] : std::vector<std::pair<double, double>>{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}})
      w.wsPositions.emplace_back(c + v.basis.right * (sx * half) + v.basis.up * (sy * half));
    w.triangles.push_back({base, base + 1, base + 2});
    w.triangles.push_back({base, base + 2, base + 3});
    w.triObject.insert(w.triObject.end(), {static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(i)});
  }
  w.wsNormals.assign(w.wsPositions.size(), glm::vec3(0.0f));
  w.boundsMin = w.wsPositions[0];
  w.boundsMax = w.wsPositions[0];
  for (const auto& p : w.wsPositions) {
    w.boundsMin = glm::min(w.boundsMin, p);
    w.boundsMax = glm::max(w.boundsMax, p);
  }
  return w;
}

RasterView orthoView(int size) {
  RasterView v;
  v.kind = ProjectionKind::Orthographic;
  v.wsEye = {0.3, 0.2, 10.0};
  v.basis = makeBasis({0.1, -0.2, -1.0}, {0, 1, 0});
  v.width = v.height = size;
  v.halfWidth = v.halfHeight = 4.0;
  v.nearPlane = 0.5;
  v.farPlane = 20.0;
  return v;
}

RasterView perspectiveView(int size) {
  RasterView v;
  v.wsEye = {0.3, 0.2, 10.0};
  v.basis = makeBasis({0.1, -0.2, -1.0}, {0, 1, 0});
  v.width = v.height = size;
  v.tanHalfX = v.tanHalfY = std::tan(glm::radians(30.0));
  v.nearPlane = 0.5;
  return v;
}

/// The clip matrix an orthographic view's toClip implements, written out.
glm::dmat4 orthoMatrix(const RasterView& v) {
  glm::dmat4 m(0.0);
  for (int a = 0; a < 3; ++a) {
    m[a][0] = v.basis.right[a] / v.halfWidth;
    m[a][1] = v.basis.up[a] / v.halfHeight;
    m[a][2] = -v.basis.forward[a] / (v.farPlane - v.nearPlane);
  }
  m[3][0] = -glm::dot(v.basis.right, v.wsEye) / v.halfWidth;
  m[3][1] = -glm::dot(v.basis.up, v.wsEye) / v.halfHeight;
  m[3][2] = (v.farPlane + glm::dot(v.basis.forward, v.wsEye)) / (v.farPlane - v.nearPlane);
  m[3][3] = 1.0;
  return m;
}

TEST(SecondDepth, KeepsTheSecondNearestSurfaceInOnePass) {
  const RasterView v = orthoView(96);
  // Three overlapping quads at view depths 3, 5 and 8, submitted far-to-near-to-mid.
  const WorldGeometry w = stackedQuads(v, {8.0, 3.0, 5.0}, 2.0, 0.9);
  TileRasterizer r;
  for (int tile : {4, 32, 256}) {
    LightDepthMap one, two;
    renderLightMap(r, v, w, RasterConfig{tile, CullMode::None, false, false}, one);
    renderLightMap(r, v, w, RasterConfig{tile, CullMode::None, false, true}, two);
    ASSERT_TRUE(one.lsDepth2.empty());
    ASSERT_EQ(two.lsDepth2.size(), two.lsDepth.size());
    // The nearest layer is the depth-only result, bit for bit.
    EXPECT_EQ(std::memcmp(one.lsDepth.data(), two.lsDepth.data(), one.lsDepth.size() * sizeof(float)), 0);
    int both = 0, single = 0;
    for (int y = 0; y < v.height; ++y)
      for (int x = 0; x < v.width; ++x) {
        // Which quads cover this texel centre (analytically)?
        const Ray ray = v.ray(x + 0.5, y + 0.5);
        std::vector<double> hits;
        const double depths[3] = {8.0, 3.0, 5.0};
        for (int q = 0; q < 3; ++q) {
          const glm::dvec3 c = v.wsEye + v.basis.forward * depths[q] + v.basis.right * (0.9 * q);
          const glm::dvec3 p = ray.origin + ray.dir * (depths[q] - glm::dot(ray.origin - v.wsEye, v.basis.forward));
          const double lx = glm::dot(p - c, v.basis.right), ly = glm::dot(p - c, v.basis.up);
          // Skip texel centres within 1/100 texel of an edge (snapping decides them).
          const double texel = 8.0 / 96;
          if (std::abs(std::abs(lx) - 2.0) < 0.01 * texel || std::abs(std::abs(ly) - 2.0) < 0.01 * texel) goto next;
          if (std::abs(lx) < 2.0 && std::abs(ly) < 2.0) hits.push_back(depths[q]);
        }
        std::sort(hits.begin(), hits.end());
        {
          const float d1 = two.depthAt(x, y), d2 = two.lsDepth2[static_cast<std::size_t>(y) * v.width + x];
          if (hits.empty()) {
            EXPECT_TRUE(std::isinf(d1) && std::isinf(d2));
          } else {
            EXPECT_NEAR(d1, hits[0], 1e-4) << x << "," << y;
            if (hits.size() >= 2) {
              EXPECT_NEAR(d2, hits[1], 1e-4) << x << "," << y;
              ++both;
            } else {
              EXPECT_TRUE(std::isinf(d2)) << x << "," << y;
              ++single;
            }
          }
        }
      next:;
      }
    EXPECT_GT(both, 1000);
    EXPECT_GT(single, 500);
  }
}

TEST(GeneralView, AnOrthographicMatrixRendersTheOrthographicMap) {
  const RasterView o = orthoView(128);
  const RasterView g = makeGeneralView(orthoMatrix(o), o.wsEye, o.basis, o.width, o.height);
  const WorldGeometry w = stackedQuads(o, {6.0, 9.0}, 3.0, 1.5);
  TileRasterizer r;
  LightDepthMap a, b;
  renderLightMap(r, o, w, RasterConfig{16, CullMode::None, false}, a);
  renderLightMap(r, g, w, RasterConfig{16, CullMode::None, false}, b);
  std::size_t same = 0, finite = 0;
  for (std::size_t i = 0; i < a.lsDepth.size(); ++i) {
    same += std::isinf(a.lsDepth[i]) == std::isinf(b.lsDepth[i]);
    if (std::isfinite(a.lsDepth[i]) && std::isfinite(b.lsDepth[i])) {
      ++finite;
      EXPECT_NEAR(a.lsDepth[i], b.lsDepth[i], 1e-4 * a.lsDepth[i]) << i;
    }
  }
  EXPECT_GE(same, a.lsDepth.size() - a.lsDepth.size() / 1000);  // coverage may differ by snapping only
  EXPECT_GT(finite, a.lsDepth.size() / 4);
  // Geometry: a point's projection unprojects to it, and texel sizes are the box's.
  const glm::dvec3 p = o.wsEye + o.basis.forward * 7.0 + o.basis.right * 1.3 - o.basis.up * 0.4;
  const glm::dvec3 q = g.project(p);
  const glm::dvec3 back = g.unproject(q.x, q.y, static_cast<double>(g.toClip(p).z / g.toClip(p).w));
  EXPECT_NEAR(glm::length(back - p), 0.0, 1e-9);
  EXPECT_NEAR(q.z, 7.0, 1e-12);
  EXPECT_NEAR(g.texelWorldSize(p), 8.0 / 128, 1e-12);
  EXPECT_TRUE(g.inDepthRange(p));
  EXPECT_FALSE(g.inDepthRange(o.wsEye - o.basis.forward));
  const Ray ray = g.ray(q.x, q.y);
  EXPECT_NEAR(glm::length(glm::cross(p - ray.origin, o.basis.forward)), 0.0, 1e-9);
}

TEST(GeneralView, ACroppedPerspectiveMapIsTheFullMapsSubImage) {
  const RasterView full = perspectiveView(512);
  // Texels [128, 256) x [192, 320) of the full map, at one texel per texel.
  const RasterView crop = cropView(full, 128, 192, 256, 320, 128, 128);
  ASSERT_EQ(crop.kind, ProjectionKind::General);
  const WorldGeometry w = stackedQuads(full, {4.0, 6.5}, 1.2, 0.8);
  TileRasterizer r;
  LightDepthMap a, b;
  renderLightMap(r, full, w, RasterConfig{32, CullMode::None, false}, a);
  renderLightMap(r, crop, w, RasterConfig{32, CullMode::None, false}, b);
  std::size_t same = 0, finite = 0;
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) {
      const float da = a.depthAt(x + 128, y + 192), db = b.depthAt(x, y);
      same += std::isinf(da) == std::isinf(db);
      if (std::isfinite(da) && std::isfinite(db)) {
        ++finite;
        EXPECT_NEAR(db, da, 1e-5 * da) << x << "," << y;
      }
    }
  EXPECT_GE(same, 128u * 128u - 16u);
  EXPECT_GT(finite, 128u * 128u / 4u);
  // The crop keeps the full map's depth and texel size.
  const glm::dvec3 p = full.wsEye + full.basis.forward * 5.0 + full.basis.right * 0.4;
  const glm::dvec3 pf = full.project(p), pc = crop.project(p);
  EXPECT_NEAR(pc.x, pf.x - 128.0, 1e-9);
  EXPECT_NEAR(pc.y, pf.y - 192.0, 1e-9);
  EXPECT_NEAR(crop.texelWorldSize(p), full.pixelWorldSize(5.0), 1e-3 * full.pixelWorldSize(5.0));
}

TEST(GeneralView, AnOrthographicCropIsANarrowerBox) {
  const RasterView full = orthoView(256);
  const RasterView crop = cropView(full, 64, 32, 192, 96, 512, 256);
  ASSERT_EQ(crop.kind, ProjectionKind::Orthographic);
  const glm::dvec3 p = full.wsEye + full.basis.forward * 5.0 + full.basis.right * 0.4 + full.basis.up * 2.1;
  const glm::dvec3 pf = full.project(p), pc = crop.project(p);
  EXPECT_NEAR(pc.x, (pf.x - 64.0) * 4.0, 1e-9);
  EXPECT_NEAR(pc.y, (pf.y - 32.0) * 4.0, 1e-9);
}

TEST(DirectionalView, HoldsEveryFocusPointAndEveryCasterTowardsTheLight) {
  Light sun;
  sun.shape = LightShape::Directional;
  sun.wsNormal = glm::normalize(glm::vec3(0.3f, -1.0f, 0.2f));
  WorldGeometry world;
  world.boundsMin = {-10, -1, -10};
  world.boundsMax = {10, 5, 10};
  std::vector<glm::dvec3> focus;
  for (int i = 0; i < 50; ++i) focus.emplace_back(-3.0 + 0.13 * i, 0.02 * i, 2.0 - 0.09 * i);
  const RasterView v = makeDirectionalView(sun, world, focus, 256, 128, 2.0);
  EXPECT_EQ(v.kind, ProjectionKind::Orthographic);
  double minX = 1e9, maxX = -1e9, minY = 1e9, maxY = -1e9;
  for (const glm::dvec3& p : focus) {
    const glm::dvec3 q = v.project(p);
    minX = std::min(minX, q.x);
    maxX = std::max(maxX, q.x);
    minY = std::min(minY, q.y);
    maxY = std::max(maxY, q.y);
    EXPECT_TRUE(v.inDepthRange(p));
    EXPECT_LT(q.z, v.farPlane);
  }
  // Fitted with two texels to spare on each side.
  EXPECT_NEAR(minX, 2.0, 1e-6);
  EXPECT_NEAR(maxX, 254.0, 1e-6);
  EXPECT_NEAR(minY, 2.0, 1e-6);
  EXPECT_NEAR(maxY, 126.0, 1e-6);
  // Every scene corner is past the near plane (casters between the sun and a focus
  // point are never clipped).
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 p((c & 1) ? world.boundsMax.x : world.boundsMin.x, (c & 2) ? world.boundsMax.y : world.boundsMin.y,
                       (c & 4) ? world.boundsMax.z : world.boundsMin.z);
    EXPECT_GT(v.viewDepth(p), v.nearPlane);
  }
}

// Found by fuzzing: a triangle with collinear vertices has no plane, yet after the
// projection's rounding it can cover pixels; its normal was 0/0 and the NaN reached
// the ray-origin offset (undefined float-to-int conversion). Its samples lie on the
// pixel's ray at the rasterized depth and face the eye.
TEST(ViewSamples, ATriangleWithoutAreaGivesAFiniteSampleFacingTheEye) {
  const RasterView cam = perspectiveView(64);
  WorldGeometry w;
  // Exactly collinear in float (every coordinate and sum is exact), in view.
  const glm::vec3 p0(0.75f, -0.75f, 5.0f), d(0.125f, 0.0625f, 0.0f);
  w.wsPositions = {p0, p0 + d, p0 + 2.0f * d};
  w.triangles.push_back({0, 1, 2});
  w.triObject.push_back(0);
  w.wsNormals.assign(3, glm::vec3(0.0f));
  const glm::dvec3 ss = cam.project(glm::dvec3(p0 + d));
  ASSERT_TRUE(ss.x > 0 && ss.x < 64 && ss.y > 0 && ss.y < 64 && ss.z > 0) << ss.x << " " << ss.y << " " << ss.z;
  const double depth = ss.z;
  const ViewSample s = computeViewSample(cam, w, 0, static_cast<int>(ss.x), static_cast<int>(ss.y),
                                         static_cast<float>(cam.nearPlane / depth));
  for (int a = 0; a < 3; ++a) {
    ASSERT_TRUE(std::isfinite(s.wsPos[a])) << a;
    ASSERT_TRUE(std::isfinite(s.wsGeomNormal[a])) << a;
    ASSERT_TRUE(std::isfinite(s.wsNormal[a])) << a;
  }
  EXPECT_NEAR(s.viewDepth, depth, 1e-5 * depth);
  EXPECT_NEAR(glm::length(s.wsGeomNormal), 1.0f, 1e-6f);
  const glm::dvec3 toEye = cam.wsEye - glm::dvec3(s.wsPos);
  EXPECT_NEAR(glm::dot(glm::dvec3(s.wsGeomNormal), toEye / glm::length(toEye)), 1.0, 1e-6);
  EXPECT_EQ(s.wsNormal, s.wsGeomNormal);
}

TEST(TexelFootprint, IsTheTexelOverThePixelSizeOnAFacingPlane) {
  // Camera straight above a floor at height 4, map straight down (orthographic): at
  // the image centre a pixel covers 2 h tan(fov/2) / W of floor, a texel 2 hw / Wm.
  RasterView cam = perspectiveView(200);
  cam.wsEye = {0, 4, 0};
  cam.basis = makeBasis({0, -1, 0}, {0, 0, -1});
  RasterView map;
  map.kind = ProjectionKind::Orthographic;
  map.wsEye = {0, 10, 0};
  map.basis = makeBasis({0, -1, 0}, {0, 0, -1});
  map.width = map.height = 64;
  map.halfWidth = map.halfHeight = 3.0;
  map.nearPlane = 0.1;
  map.farPlane = 20.0;
  ViewSample s;
  s.wsPos = {0.0f, 0.0f, 0.0f};
  s.wsGeomNormal = {0.0f, 1.0f, 0.0f};
  s.triId = 0;
  // Pixel (100, 100)'s centre is the image centre plus half a pixel: use the exact
  // closed form for its ray's footprint at the floor (the perspective pixel size
  // varies only to second order there).
  const double pixel = 2.0 * 4.0 * cam.tanHalfX / 200.0, texel = 6.0 / 64.0;
  const double got = texelFootprintPixels(cam, map, s, 100, 100);
  EXPECT_NEAR(got, texel / pixel, 1e-3 * texel / pixel);
  // Parallel to the ray: infinite.
  s.wsGeomNormal = {1.0f, 0.0f, 0.0f};
  EXPECT_TRUE(std::isinf(texelFootprintPixels(cam, map, s, 100, 100)));
}

}  // namespace
}  // namespace penumbra
