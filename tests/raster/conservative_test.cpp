// Conservative rasterization against an exact, independently formulated
// pixel-triangle overlap test: two closed convex polygons intersect iff one
// contains a vertex of the other or their boundaries cross. All arithmetic is in
// integers on the 1/256-pixel lattice, so the reference is exact.
#include <gtest/gtest.h>

#include <array>

#include <cmath>
#include <cstdint>
#include <random>

#include "penumbra/raster/rasterizer.h"
#include "test_support.h"

namespace penumbra {
namespace {

struct I2 {
  std::int64_t x, y;
};

std::int64_t orient(I2 a, I2 b, I2 c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }
int sgn(std::int64_t v) { return (v > 0) - (v < 0); }

bool onSegment(I2 a, I2 b, I2 p) {
  return std::min(a.x, b.x) <= p.x && p.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= p.y &&
         p.y <= std::max(a.y, b.y);
}

bool segmentsIntersect(I2 a, I2 b, I2 c, I2 d) {
  const int o1 = sgn(orient(a, b, c)), o2 = sgn(orient(a, b, d)), o3 = sgn(orient(c, d, a)), o4 = sgn(orient(c, d, b));
  if (o1 != o2 && o3 != o4) return true;
  if (o1 == 0 && onSegment(a, b, c)) return true;
  if (o2 == 0 && onSegment(a, b, d)) return true;
  if (o3 == 0 && onSegment(c, d, a)) return true;
  if (o4 == 0 && onSegment(c, d, b)) return true;
  return false;
}

bool pointInClosedTriangle(const I2 (&t)[3], I2 p) {
  const int s0 = sgn(orient(t[0], t[1], p)), s1 = sgn(orient(t[1], t[2], p)), s2 = sgn(orient(t[2], t[0], p));
  const bool hasNeg = s0 < 0 || s1 < 0 || s2 < 0, hasPos = s0 > 0 || s1 > 0 || s2 > 0;
  return !(hasNeg && hasPos);
}

bool overlapsPixel(const I2 (&t)[3], int px, int py) {
  const std::int64_t x0 = px * 256LL, y0 = py * 256LL, x1 = x0 + 256, y1 = y0 + 256;
  const I2 sq[4] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  for (const I2& v : t)
    if (v.x >= x0 && v.x <= x1 && v.y >= y0 && v.y <= y1) return true;
  for (const I2& c : sq)
    if (pointInClosedTriangle(t, c)) return true;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j)
      if (segmentsIntersect(t[i], t[(i + 1) % 3], sq[j], sq[(j + 1) % 4])) return true;
  return false;
}

TEST(Conservative, MatchesExactPixelTriangleOverlap) {
  const int W = 53, H = 41;
  RasterView view = test::pixelAlignedOrthoView(W, H);
  std::mt19937 rng(99);
  std::uniform_int_distribution<int> sx(-4 * 256, (W + 4) * 256), sy(-4 * 256, (H + 4) * 256);
  std::uniform_int_distribution<int> small(-600, 600), lattice(-8, 2 * W + 8);
  TileRasterizer r;
  int checkedTriangles = 0;
  for (int i = 0; i < 400; ++i) {
    I2 v[3];
    if (i % 4 == 0) {
      // Thin and tiny triangles near one point: the hard cases for conservative tests.
      const int cx = sx(rng), cy = sy(rng);
      for (auto& p : v) p = {cx + small(rng), cy + small(rng)};
    } else if (i % 4 == 1) {
      // Vertices on pixel corners and centres: edges exactly along pixel borders.
      for (auto& p : v) p = {lattice(rng) * 128LL, lattice(rng) * 128LL};
    } else if (i % 4 == 3) {
      // Steep triangles spanning the image's height, whose long edges cross tile
      // columns at a shallow angle to them: a half-pixel error in the columns is many rows.
      const int x = sx(rng), top = -2 * 256, bottom = (H + 2) * 256;
      v[0] = {x, top};
      v[1] = {x + small(rng) * 2, bottom};
      v[2] = {x + small(rng) * 3, sy(rng)};
    } else {
      for (auto& p : v) p = {sx(rng), sy(rng)};
    }
    if (orient(v[0], v[1], v[2]) == 0) continue;
    ++checkedTriangles;
    std::vector<glm::vec3> pos;
    for (const auto& p : v) pos.push_back(test::screenToWorld(view, p.x / 256.0, p.y / 256.0));
    const std::vector<glm::uvec3> tris = {{0, 1, 2}};
    test::CaptureResolver cap(W, H);
    // Tiles 4, 16, and 16 x 32: tall tiles whose columns cut large triangles, so
    // that their rows are first clipped to the tile's columns (clipRowsToStrip in
    // the rasterizer, for candidate rectangles of more than 24 rows).
    RasterConfig cfg{std::array{4, 16, 16}[i % 3], CullMode::None, true};
    if (i % 3 == 2) cfg.tileHeight = 32;
    r.draw(view, pos, tris, cfg, cap);
    int mismatches = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const bool expected = overlapsPixel(v, x, y);
        const bool got = cap.prim[static_cast<std::size_t>(y) * W + x] == 0;
        if (expected != got && ++mismatches <= 3)
          ADD_FAILURE() << "pixel (" << x << "," << y << ") expected " << expected << " got " << got << " triangle #"
                        << i << " (" << v[0].x << "," << v[0].y << ") (" << v[1].x << "," << v[1].y << ") ("
                        << v[2].x << "," << v[2].y << ") [1/256 px]";
      }
    ASSERT_EQ(mismatches, 0);
  }
  EXPECT_GT(checkedTriangles, 350);
}

TEST(Conservative, CoversAtLeastTheStandardCoverageAndDepthStaysInRange) {
  const int W = 64, H = 64;
  RasterView view = test::pixelAlignedOrthoView(W, H);
  std::vector<glm::vec3> pos = {test::screenToWorld(view, 3.3, 5.1), test::screenToWorld(view, 60.2, 20.7),
                                test::screenToWorld(view, 20.9, 58.4)};
  pos[1].z = -3.0f;  // tilt the triangle so depth varies
  const std::vector<glm::uvec3> tris = {{0, 1, 2}};
  TileRasterizer r;
  test::CaptureResolver normal(W, H), cons(W, H);
  r.draw(view, pos, tris, RasterConfig{16, CullMode::None, false}, normal);
  r.draw(view, pos, tris, RasterConfig{16, CullMode::None, true}, cons);
  const double dNear = (view.farPlane - 1.0) / (view.farPlane - view.nearPlane);
  const double dFar = (view.farPlane - 3.0) / (view.farPlane - view.nearPlane);
  int extra = 0;
  for (int i = 0; i < W * H; ++i) {
    if (normal.prim[i] == 0) {
      EXPECT_EQ(cons.prim[i], 0u) << i;
    }
    if (cons.prim[i] == 0) {
      extra += normal.prim[i] != 0;
      EXPECT_GE(cons.depth[i], static_cast<float>(dFar) - 1e-6f);
      EXPECT_LE(cons.depth[i], static_cast<float>(dNear) + 1e-6f);
    }
  }
  EXPECT_GT(extra, 50);  // the border ring of partially covered pixels
}

}  // namespace
}  // namespace penumbra
