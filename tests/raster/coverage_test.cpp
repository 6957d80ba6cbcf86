// Coverage, fill rule and watertightness of the tiled rasterizer, against an
// independent double-precision pixel-centre test.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "penumbra/raster/light_map.h"
#include "penumbra/raster/rasterizer.h"
#include "test_support.h"

namespace penumbra {
namespace {

using test::CaptureResolver;
using test::pixelAlignedOrthoView;
using test::screenToWorld;

struct P2 {
  double x, y;
};

double snap(double v) { return std::nearbyint(v * 256.0) / 256.0; }

/// Independent reference for the top-left rule in y-down screen space: a pixel
/// centre is covered when it is strictly inside the (snapped) triangle, or on an
/// edge whose interior side is to its right ("left edge") or, for a horizontal
/// edge, below it ("top edge"). Orientation-agnostic by construction.
bool referenceCovers(P2 a, P2 b, P2 c, double px, double py) {
  const P2 v[3] = {a, b, c};
  const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
  if (area == 0.0) return false;
  for (int k = 0; k < 3; ++k) {
    const P2 u = v[k], w = v[(k + 1) % 3], third = v[(k + 2) % 3];
    const double ex = w.x - u.x, ey = w.y - u.y;
    // Normal of the edge pointing into the triangle (towards the third vertex).
    double nx = -ey, ny = ex;
    if (nx * (third.x - u.x) + ny * (third.y - u.y) < 0.0) {
      nx = -nx;
      ny = -ny;
    }
    const double s = nx * (px - u.x) + ny * (py - u.y);
    if (s < 0.0) return false;
    if (s == 0.0) {
      const bool left = nx > 0.0;
      const bool top = nx == 0.0 && ny > 0.0;
      if (!left && !top) return false;
    }
  }
  return true;
}

struct Fixture {
  RasterView view;
  std::vector<glm::vec3> positions;
  std::vector<glm::uvec3> tris;
};

Fixture singleTriangle(int w, int h, P2 a, P2 b, P2 c) {
  Fixture f;
  f.view = pixelAlignedOrthoView(w, h);
  f.positions = {screenToWorld(f.view, a.x, a.y), screenToWorld(f.view, b.x, b.y), screenToWorld(f.view, c.x, c.y)};
  f.tris = {{0, 1, 2}};
  return f;
}

void expectCoverageMatches(P2 a, P2 b, P2 c, int w, int h, int tileSize, const char* what) {
  Fixture f = singleTriangle(w, h, a, b, c);
  TileRasterizer r;
  CaptureResolver cap(w, h);
  r.draw(f.view, f.positions, f.tris, RasterConfig{tileSize, CullMode::None, false}, cap);
  const P2 sa{snap(a.x), snap(a.y)}, sb{snap(b.x), snap(b.y)}, sc{snap(c.x), snap(c.y)};
  int mismatches = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool expected = referenceCovers(sa, sb, sc, x + 0.5, y + 0.5);
      const bool got = cap.prim[static_cast<std::size_t>(y) * w + x] == 0;
      if (expected != got && ++mismatches <= 5)
        ADD_FAILURE() << what << ": pixel (" << x << "," << y << ") expected " << expected << " got " << got
                      << " for triangle (" << a.x << "," << a.y << ") (" << b.x << "," << b.y << ") (" << c.x << ","
                      << c.y << ")";
    }
  EXPECT_EQ(mismatches, 0) << what;
  // One triangle on a cleared tile: every covered pixel is tested once and written.
  int expectedCovered = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) expectedCovered += referenceCovers(sa, sb, sc, x + 0.5, y + 0.5);
  EXPECT_EQ(r.stats().fragmentsTested, static_cast<std::uint64_t>(expectedCovered)) << what;
  EXPECT_EQ(r.stats().fragmentsWritten, static_cast<std::uint64_t>(expectedCovered)) << what;
}

TEST(Coverage, RandomTrianglesMatchPixelCentreReference) {
  std::mt19937 rng(1234);
  const int W = 61, H = 47;
  std::uniform_real_distribution<double> ux(-8.0, W + 8.0), uy(-8.0, H + 8.0);
  std::uniform_int_distribution<int> halfX(-16, 2 * W + 16), halfY(-16, 2 * H + 16);
  for (int i = 0; i < 300; ++i) {
    P2 v[3];
    for (auto& p : v) {
      if (i % 3 == 0) {
        // Vertices on the half-pixel lattice put pixel centres exactly on edges
        // and vertices, which is where the fill rule matters.
        p = {halfX(rng) * 0.5, halfY(rng) * 0.5};
      } else {
        p = {ux(rng), uy(rng)};
      }
    }
    expectCoverageMatches(v[0], v[1], v[2], W, H, i % 2 ? 8 : 32, "random");
  }
}

TEST(Coverage, LargeTrianglesMatchPixelCentreReference) {
  // Triangles reaching far outside the image, so that each row's span ends are
  // quotients of edge values much larger than the tile's, and long thin slivers
  // whose edges cross each tile at a shallow angle. The vertices are snapped to
  // 1/256 px first, so that the float positions the rasterizer gets are exactly the
  // reference's (multiples of 1/256 up to 2^12 have at most 20 significant bits).
  std::mt19937 rng(99);
  const int W = 61, H = 47;
  std::uniform_real_distribution<double> far(-3000.0, 3000.0), near(-4.0, 65.0);
  for (int i = 0; i < 200; ++i) {
    P2 v[3];
    for (int k = 0; k < 3; ++k) {
      // Every third triangle: two vertices far away on nearly the same line through
      // the image and one inside it, a sliver a few pixels wide.
      if (i % 3 == 2 && k < 2) {
        const double t = k == 0 ? -2500.0 : 2500.0;
        v[k] = {30.0 + t, 23.0 + t * (0.01 * (i % 7) - 0.03)};
      } else {
        v[k] = i % 3 != 0 && k == 2 ? P2{near(rng), near(rng)} : P2{far(rng), far(rng)};
      }
      // Half the triangles on the half-pixel lattice: edges through pixel centres,
      // where a span's end is an exact quotient and the fill rule decides.
      if (i % 2) v[k] = {std::round(2.0 * v[k].x) * 0.5, std::round(2.0 * v[k].y) * 0.5};
      v[k] = {snap(v[k].x), snap(v[k].y)};
    }
    // On every SIMD path: in a 16-pixel tile column many of these triangles' int32
    // edge values do not fit (edges thousands of pixels long), and the AVX2 path's
    // per-pixel loop hands them to the span loop.
    for (const char* path : test::supportedSimdPaths())
      test::withSimd(path, [&] { expectCoverageMatches(v[0], v[1], v[2], W, H, i % 2 ? 16 : 64, path); });
  }
}

TEST(Coverage, MidSizedTrianglesMatchPixelCentreReference) {
  // Triangles 6 to 40 pixels across, placed across the edges of tiles 16, 32 and 64
  // wide: their candidate rectangles within a tile are 8 to 33 pixels wide, where the
  // AVX2 path tests every candidate pixel in one to four groups of eight (up to 32)
  // and the other paths find span ends, on every SIMD path against the pixel-centre
  // reference. Half the vertices on the half-pixel lattice.
  std::mt19937 rng(2468);
  const int W = 130, H = 70;
  std::uniform_real_distribution<double> size(6.0, 40.0), jitter(-3.0, 3.0), y(-6.0, H + 6.0);
  std::uniform_int_distribution<int> edge(0, 3);
  for (int i = 0; i < 240; ++i) {
    const int tile = i % 3 == 0 ? 16 : i % 3 == 1 ? 32 : 64;
    const double cx = tile * (1 + edge(rng) % (W / tile)) + jitter(rng), cy = y(rng), s = size(rng);
    P2 v[3] = {{cx - 0.5 * s, cy + jitter(rng)}, {cx + 0.5 * s, cy + 0.3 * s + jitter(rng)},
               {cx + jitter(rng), cy - 0.6 * s}};
    for (auto& p : v) {
      if (i % 2) p = {std::round(2.0 * p.x) * 0.5, std::round(2.0 * p.y) * 0.5};
      p = {snap(p.x), snap(p.y)};
    }
    for (const char* path : test::supportedSimdPaths())
      test::withSimd(path, [&] { expectCoverageMatches(v[0], v[1], v[2], W, H, tile, path); });
  }
}

TEST(Coverage, ClippedRowsGiveTheBitsOfTilesTooShortToClipThem) {
  // The rasterizer first narrows a tall triangle's rows in a tile to those meeting
  // the triangle cut to the tile's columns (clipRowsToStrip, for candidate
  // rectangles of more than 24 rows). Tiles 16 rows tall never do; tiles 256 rows
  // tall always can. Both must give the same depth bits, primitive ids and counts:
  // a soup of large triangles, guard-band slivers and lattice-aligned triangles,
  // plain and conservative, whole and scissored.
  const int W = 240, H = 200;
  const RasterView view = pixelAlignedOrthoView(W, H);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> inside(-20.0, W + 20.0), guard(-30000.0, 30000.0), z(-90.0, -2.0);
  std::uniform_int_distribution<int> lattice(-40, 2 * W + 40), tilt(-12, 12);
  std::vector<glm::vec3> positions;
  std::vector<glm::uvec3> tris;
  for (std::uint32_t i = 0; i < 1500; ++i) {
    P2 v[3];
    switch (i % 4) {
      case 0:  // large, anywhere near the image
        for (auto& p : v) p = {inside(rng), inside(rng)};
        break;
      case 1:  // a sliver through the image with far vertices in the guard band
        v[0] = {guard(rng), -25000.0};
        v[1] = {v[0].x + tilt(rng) * 0.37, 25000.0};
        v[2] = {inside(rng), inside(rng)};
        break;
      case 2:  // steep, spanning the image's height
        v[0] = {inside(rng), -10.0};
        v[1] = {v[0].x + tilt(rng), H + 10.0};
        v[2] = {v[0].x + 3 * tilt(rng), inside(rng)};
        break;
      default:  // vertices on the half-pixel lattice: edges through pixel centres
        for (auto& p : v) p = {lattice(rng) * 0.5, lattice(rng) * 0.5};
    }
    for (const P2& p : v) {
      const glm::vec3 w = screenToWorld(view, p.x, p.y);
      positions.push_back({w.x, w.y, static_cast<float>(z(rng))});
    }
    tris.push_back({3 * i, 3 * i + 1, 3 * i + 2});
  }
  for (bool conservative : {false, true})
    for (bool scissor : {false, true}) {
      RasterConfig shortTiles{16, CullMode::None, conservative}, tallTiles{16, CullMode::None, conservative};
      tallTiles.tileHeight = 256;
      RasterConfig square{64, CullMode::None, conservative};
      if (scissor) shortTiles.scissor = tallTiles.scissor = square.scissor = PixelRect{21, 13, 203, 187};
      const test::DrawDigest expected = test::drawDigest(view, positions, tris, shortTiles);
      const std::string what = std::string(conservative ? "conservative" : "plain") + (scissor ? ", scissor" : "");
      EXPECT_GT(expected.tested, expected.written) << what << ": the soup must overdraw";
      EXPECT_EQ(test::drawDigest(view, positions, tris, tallTiles), expected) << what << ", tiles 16 x 256";
      EXPECT_EQ(test::drawDigest(view, positions, tris, square), expected) << what << ", tiles 64";
    }
}

TEST(Coverage, SmallTrianglesMatchPixelCentreReference) {
  // Triangles up to 8.5 pixels across, most of them under 8 and so taking the
  // rasterizer's per-pixel (narrow) loop, four pixels at a time on SSE2, on every
  // SIMD path: place them across tile edges and the image's edges, with vertices
  // on the half-pixel lattice a third of the time.
  std::mt19937 rng(4321);
  const int W = 37, H = 29;
  std::uniform_real_distribution<double> corner(-4.0, W + 2.0), cornerY(-4.0, H + 2.0), size(0.2, 8.5);
  std::uniform_int_distribution<int> half(0, 17);
  for (int i = 0; i < 600; ++i) {
    const P2 o{corner(rng), cornerY(rng)};
    P2 v[3];
    for (auto& p : v) p = i % 3 == 0 ? P2{std::floor(o.x) + half(rng) * 0.5, std::floor(o.y) + half(rng) * 0.5}
                                      : P2{o.x + size(rng), o.y + size(rng)};
    const int tile = i % 3 == 0 ? 4 : i % 3 == 1 ? 8 : 16;
    for (const char* path : test::supportedSimdPaths())
      test::withSimd(path, [&] { expectCoverageMatches(v[0], v[1], v[2], W, H, tile, path); });
    // Drawn twice: the copy at equal depth is tested on every covered pixel and
    // wins none (the depth test is strict), so tested = 2 covered, written = covered.
    Fixture f = singleTriangle(W, H, v[0], v[1], v[2]);
    f.tris.push_back(f.tris[0]);
    TileRasterizer r;
    CaptureResolver cap(W, H);
    r.draw(f.view, f.positions, f.tris, RasterConfig{tile, CullMode::None, false}, cap);
    std::uint64_t covered = 0;
    for (auto p : cap.prim) covered += p != kNoPrim;
    EXPECT_EQ(r.stats().fragmentsTested, 2 * covered) << "small, drawn twice, #" << i;
    EXPECT_EQ(r.stats().fragmentsWritten, covered) << "small, drawn twice, #" << i;
  }
}

TEST(Coverage, EverySimdPathGivesTheSameBitsOnATriangleSoup) {
  // The rasterizer's depth loops run scalar, on SSE2 or on AVX2 (core/simd.h); each
  // must give the scalar loop's depth bits, primitive ids and fragment counts. A
  // soup of 3000 overlapping triangles from a third of a pixel to 80 pixels across,
  // with tilted depth planes (independent z per vertex), drawn plain, conservative,
  // with a scissor and with non-square and partial edge tiles (203 x 157 image).
  // Needs no mesh (the bunny determinism test covers a real one).
  const int W = 203, H = 157;
  const RasterView view = pixelAlignedOrthoView(W, H);
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> cx(-10.0, W + 10.0), cy(-10.0, H + 10.0), logSize(std::log(0.3), std::log(80.0));
  std::uniform_real_distribution<double> unit(-1.0, 1.0), z(-90.0, -2.0);
  std::vector<glm::vec3> positions;
  std::vector<glm::uvec3> tris;
  for (std::uint32_t i = 0; i < 3000; ++i) {
    const double x = cx(rng), y = cy(rng), size = std::exp(logSize(rng));
    for (int k = 0; k < 3; ++k) {
      const glm::vec3 p = screenToWorld(view, x + size * unit(rng), y + size * unit(rng));
      positions.push_back({p.x, p.y, static_cast<float>(z(rng))});
    }
    tris.push_back({3 * i, 3 * i + 1, 3 * i + 2});
  }
  struct Mode {
    const char* what;
    RasterConfig cfg;
  };
  std::vector<Mode> modes = {{"tile 8", RasterConfig{8, CullMode::None, false}},
                             {"tile 64", RasterConfig{64, CullMode::None, false}},
                             {"tile 16x4, conservative", RasterConfig{16, CullMode::None, true}},
                             {"tile 32, scissor", RasterConfig{32, CullMode::None, false}}};
  modes[2].cfg.tileHeight = 4;
  modes[3].cfg.scissor = PixelRect{17, 9, 150, 120};
  for (const Mode& m : modes) test::expectSameDigestOnEverySimdPath(m.what, view, positions, tris, m.cfg);
}

TEST(Coverage, AxisAlignedEdgesThroughPixelCentres) {
  // Right triangle with a horizontal and a vertical edge through pixel centres:
  // the top edge and the left edge include their centres, the others do not.
  expectCoverageMatches({2.5, 2.5}, {10.5, 2.5}, {2.5, 10.5}, 16, 16, 4, "top-left");
  expectCoverageMatches({10.5, 10.5}, {2.5, 10.5}, {10.5, 2.5}, 16, 16, 4, "bottom-right");
  // An exact count derived by hand: the 8x8-pixel square [2,10]^2 split on its
  // diagonal covers 64 pixels in total across the two halves.
  Fixture f;
  f.view = pixelAlignedOrthoView(16, 16);
  f.positions = {screenToWorld(f.view, 2, 2), screenToWorld(f.view, 10, 2), screenToWorld(f.view, 10, 10),
                 screenToWorld(f.view, 2, 10)};
  f.tris = {{0, 1, 2}, {0, 2, 3}};
  TileRasterizer r;
  CaptureResolver cap(16, 16);
  r.draw(f.view, f.positions, f.tris, RasterConfig{}, cap);
  int covered = 0;
  for (auto p : cap.prim) covered += p != kNoPrim;
  EXPECT_EQ(covered, 64);
}

/// Draws each triangle alone and counts how often each pixel is covered.
std::vector<int> coverageCounts(const RasterView& view, const std::vector<glm::vec3>& pos,
                                const std::vector<glm::uvec3>& tris, int tileSize) {
  std::vector<int> count(static_cast<std::size_t>(view.width) * view.height, 0);
  TileRasterizer r;
  for (const auto& t : tris) {
    CaptureResolver cap(view.width, view.height);
    const std::vector<glm::uvec3> one = {t};
    r.draw(view, pos, one, RasterConfig{tileSize, CullMode::None, false}, cap);
    for (std::size_t i = 0; i < count.size(); ++i) count[i] += cap.prim[i] != kNoPrim;
  }
  return count;
}

TEST(Watertight, JitteredGridCoversEveryPixelExactlyOnce) {
  const int W = 40, H = 36, N = 7;
  RasterView view = pixelAlignedOrthoView(W, H);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> jitter(-3, 3);
  std::vector<glm::vec3> pos;
  // Grid from -2 to W+2 so the mesh overhangs the screen; interior vertices are
  // jittered by multiples of half a pixel so many edges pass through pixel centres.
  for (int j = 0; j <= N; ++j)
    for (int i = 0; i <= N; ++i) {
      double x = -2.0 + (W + 4.0) * i / N, y = -2.0 + (H + 4.0) * j / N;
      if (i > 0 && i < N && j > 0 && j < N) {
        x = std::round(x * 2.0) / 2.0 + jitter(rng) * 0.5;
        y = std::round(y * 2.0) / 2.0 + jitter(rng) * 0.5;
      }
      pos.push_back(test::screenToWorld(view, x, y));
    }
  std::vector<glm::uvec3> tris;
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i) {
      const unsigned a = j * (N + 1) + i, b = a + 1, c = a + N + 1, d = c + 1;
      if ((i + j) % 2) {
        tris.push_back({a, b, d});
        tris.push_back({a, d, c});
      } else {
        tris.push_back({a, b, c});
        tris.push_back({b, d, c});
      }
    }
  for (int tile : {4, 16}) {
    const auto count = coverageCounts(view, pos, tris, tile);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) ASSERT_EQ(count[static_cast<std::size_t>(y) * W + x], 1) << "pixel " << x << "," << y;
  }
}

TEST(Watertight, FanAroundPixelCentreCoversEveryPixelExactlyOnce) {
  const int W = 32, H = 32;
  RasterView view = pixelAlignedOrthoView(W, H);
  std::vector<glm::vec3> pos = {test::screenToWorld(view, 16.5, 16.5)};  // centre exactly on a pixel centre
  const int K = 24;
  // Rim: a square around the screen, vertices on the half-pixel lattice.
  for (int k = 0; k < K; ++k) {
    const double a = 2.0 * 3.14159265358979 * k / K;
    double x = 16.5 + 30.0 * std::cos(a), y = 16.5 + 30.0 * std::sin(a);
    pos.push_back(test::screenToWorld(view, std::round(x * 2) / 2, std::round(y * 2) / 2));
  }
  std::vector<glm::uvec3> tris;
  for (int k = 0; k < K; ++k) tris.push_back({0u, 1u + k, 1u + (k + 1) % K});
  const auto count = coverageCounts(view, pos, tris, 8);
  for (int i = 0; i < W * H; ++i) ASSERT_EQ(count[i], 1) << "pixel " << i % W << "," << i / W;
}

TEST(Rasterizer, BinningStatisticsCountTileOverlaps) {
  // One triangle whose bounds span exactly 2x2 tiles of 8 pixels, and one inside a single tile.
  RasterView view = pixelAlignedOrthoView(32, 32);
  std::vector<glm::vec3> pos = {test::screenToWorld(view, 4, 4), test::screenToWorld(view, 12, 4),
                                test::screenToWorld(view, 4, 12), test::screenToWorld(view, 17, 17),
                                test::screenToWorld(view, 22, 17), test::screenToWorld(view, 17, 22)};
  std::vector<glm::uvec3> tris = {{0, 1, 2}, {3, 4, 5}, {0, 0, 1}};
  TileRasterizer r;
  CaptureResolver cap(32, 32);
  r.draw(view, pos, tris, RasterConfig{8, CullMode::None, false}, cap);
  const RasterStats& s = r.stats();
  EXPECT_EQ(s.trianglesIn, 3u);
  EXPECT_EQ(s.degenerate, 1u);
  EXPECT_EQ(s.binEntries, 5u);
  EXPECT_EQ(s.maxTrisPerTile, 1u);
  EXPECT_EQ(s.tilesX, 4);
  EXPECT_EQ(s.tilesY, 4);
}

TEST(Rasterizer, BackFaceCullingUsesCounterClockwiseFront) {
  RasterView view = pixelAlignedOrthoView(16, 16);
  // Counter-clockwise seen from the eye (world x right, y up): front facing.
  std::vector<glm::vec3> pos = {test::screenToWorld(view, 2, 12), test::screenToWorld(view, 12, 12),
                                test::screenToWorld(view, 2, 2)};
  std::vector<glm::uvec3> front = {{0, 1, 2}}, back = {{0, 2, 1}};
  TileRasterizer r;
  CaptureResolver cap(16, 16);
  r.draw(view, pos, front, RasterConfig{8, CullMode::Back, false}, cap);
  EXPECT_EQ(r.stats().culledFace, 0u);
  r.draw(view, pos, back, RasterConfig{8, CullMode::Back, false}, cap);
  EXPECT_EQ(r.stats().culledFace, 1u);
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

TEST(Scissor, ScissoredDrawIsTheFullDrawRestrictedToTheScissor) {
  // Random triangles drawn whole and with a scissor, for several tile sizes: inside
  // the scissor every pixel's primitive and depth are those of the full draw; the
  // resolver is never handed a pixel outside it.
  std::mt19937 rng(77);
  const int W = 97, H = 71;
  std::uniform_real_distribution<double> ux(-10.0, W + 10.0), uy(-10.0, H + 10.0);
  Fixture f;
  f.view = pixelAlignedOrthoView(W, H);
  for (int i = 0; i < 60; ++i) {
    for (int k = 0; k < 3; ++k) f.positions.push_back(screenToWorld(f.view, ux(rng), uy(rng)));
    f.positions.back().z = -1.0f - 0.01f * static_cast<float>(i % 7);  // different depths
    f.tris.emplace_back(3 * i, 3 * i + 1, 3 * i + 2);
  }
  TileRasterizer r;
  CaptureResolver full(W, H);
  r.draw(f.view, f.positions, f.tris, RasterConfig{16, CullMode::None, false}, full);
  const PixelRect scissors[] = {{13, 7, 58, 40}, {0, 0, 5, 71}, {90, 60, 200, 200}, {-5, -5, 3, 2}, {30, 30, 30, 50}};
  for (const PixelRect& sc : scissors)
    for (int tile : {4, 16, 32, 256}) {
      CaptureResolver cut(W, H);
      r.draw(f.view, f.positions, f.tris, RasterConfig{tile, CullMode::None, false, false, sc}, cut);
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
          const std::size_t p = static_cast<std::size_t>(y) * W + x;
          if (sc.contains(x, y)) {
            ASSERT_EQ(cut.prim[p], full.prim[p]) << x << "," << y << " tile " << tile;
            ASSERT_EQ(cut.depth[p], full.depth[p]) << x << "," << y << " tile " << tile;
          } else {
            ASSERT_EQ(cut.prim[p], kNoPrim) << "pixel " << x << "," << y << " outside the scissor was resolved";
          }
        }
    }
}

TEST(Scissor, ScissoredLightMapStoresItsWindow) {
  Fixture f = singleTriangle(40, 30, {2, 2}, {38, 4}, {20, 28});
  TileRasterizer r;
  LightDepthMap whole, part;
  renderLightMap(r, f.view, f.positions, f.tris, RasterConfig{8, CullMode::None, false}, whole, LightMapPayloads{true});
  renderLightMap(r, f.view, f.positions, f.tris, RasterConfig{8, CullMode::None, false, false, PixelRect{10, 5, 31, 19}}, part,
                 LightMapPayloads{true});
  EXPECT_EQ(whole.window, (PixelRect{0, 0, 40, 30}));
  EXPECT_EQ(part.window, (PixelRect{10, 5, 31, 19}));
  ASSERT_EQ(part.lsDepth.size(), 21u * 14u);
  for (int y = 5; y < 19; ++y)
    for (int x = 10; x < 31; ++x) {
      EXPECT_EQ(part.depthAt(x, y), whole.depthAt(x, y));
      EXPECT_EQ(part.triIdAt(x, y), whole.triIdAt(x, y));
    }
}

}  // namespace
}  // namespace penumbra
