// The rasterizer's counters (RasterStats) on scenes whose answers are worked out by
// hand: one triangle per tile, a full-screen quad, two overlapping quads (overdraw).
#include <gtest/gtest.h>

#include <atomic>

#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"
#include "penumbra/raster/rasterizer.h"
#include "test_support.h"

namespace penumbra {
namespace {

using test::pixelAlignedOrthoView;
using test::screenToWorld;

RasterStats drawStats(const RasterView& view, const std::vector<glm::vec3>& pos, const std::vector<glm::uvec3>& tris,
                      const RasterConfig& cfg, int threads) {
  RasterStats s;
  ThreadPool pool(threads);
  pool.execute([&] {
    TileRasterizer r;
    test::CaptureResolver cap(view.width, view.height);
    r.draw(view, pos, tris, cfg, cap);
    s = r.stats();
  });
  return s;
}

RasterConfig tile(int w, int h) {
  RasterConfig c{w, CullMode::None, false};
  c.tileHeight = h == w ? 0 : h;
  return c;
}

// 32x32 image; in every 8x8 tile (i, j) the right triangle with tile-local corners
// (1, 1), (7.25, 1), (1, 7.25). Its pixel centres (a + 0.5, b + 0.5) are those with
// a, b >= 1 and a + b <= 7 (no centre lies on an edge): 6 + 5 + 4 + 3 + 2 + 1 = 21,
// rows b = 1..3 holding 15 of them and rows 4..6 the other 6. Its candidate pixels
// are x, y in 1..6, inside its own tile.
void oneTrianglePerTile(const RasterView& view, std::vector<glm::vec3>& pos, std::vector<glm::uvec3>& tris) {
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      const auto b = static_cast<unsigned>(pos.size());
      pos.push_back(screenToWorld(view, 8 * i + 1, 8 * j + 1));
      pos.push_back(screenToWorld(view, 8 * i + 7.25, 8 * j + 1));
      pos.push_back(screenToWorld(view, 8 * i + 1, 8 * j + 7.25));
      tris.push_back({b, b + 1, b + 2});
    }
}

TEST(RasterStats, OneTrianglePerTile) {
  const RasterView view = pixelAlignedOrthoView(32, 32);
  std::vector<glm::vec3> pos;
  std::vector<glm::uvec3> tris;
  oneTrianglePerTile(view, pos, tris);
  for (int threads : {1, 2}) {
    const RasterStats s = drawStats(view, pos, tris, tile(8, 8), threads);
    EXPECT_EQ(s.trianglesIn, 16u);
    EXPECT_EQ(s.trianglesBinned, 16u);
    EXPECT_EQ(s.culledFace + s.culledFrustum + s.degenerate + s.culledNoPixel + s.clipped, 0u);
    EXPECT_EQ(s.tilesX, 4);
    EXPECT_EQ(s.tilesY, 4);
    EXPECT_EQ(s.tilesDrawn, 16u);
    EXPECT_EQ(s.binEntries, 16u);
    EXPECT_DOUBLE_EQ(s.overlapFactor, 1.0);
    EXPECT_DOUBLE_EQ(s.meanTrisPerTile, 1.0);
    EXPECT_EQ(s.maxTrisPerTile, 1u);
    EXPECT_EQ(s.trisPerTileHistogram[0], 0u);
    EXPECT_EQ(s.trisPerTileHistogram[1], 16u);  // bin 1: exactly one triangle
    EXPECT_EQ(s.fragmentsTested, 16u * 21u);
    EXPECT_EQ(s.fragmentsWritten, 16u * 21u);
    EXPECT_EQ(s.maxTileFragments, 21u);
    EXPECT_DOUBLE_EQ(s.tileImbalance, 1.0);
    EXPECT_EQ(s.tileBufferBytes, 8u * 8u * 8u);  // float depth + uint32 prim per pixel
    EXPECT_EQ(s.tileWidth, 8);
    EXPECT_EQ(s.tileHeight, 8);
  }
}

TEST(RasterStats, ADepthOnlyResolverGetsNoPrimitiveIdsAndHalfTheTileBuffer) {
  // A resolver that reads no ids is handed tiles without them (TileView::prim null)
  // and the pass's tile buffer is the depth alone, 4 bytes a pixel; the counts are
  // those of OneTrianglePerTile.
  struct DepthOnly final : TileResolver {
    std::atomic<int> tiles = 0, withIds = 0;
    std::atomic<std::uint64_t> covered = 0;
    void resolveTile(const TileView& t) override {
      ++tiles;
      if (t.prim) ++withIds;
      for (int y = 0; y < t.height; ++y)
        for (int x = 0; x < t.width; ++x) covered += t.depth[static_cast<std::size_t>(y) * t.stride + x] > 0.0f;
    }
    [[nodiscard]] bool needsPrimitiveIds() const override { return false; }
  };
  const RasterView view = pixelAlignedOrthoView(32, 32);
  std::vector<glm::vec3> pos;
  std::vector<glm::uvec3> tris;
  oneTrianglePerTile(view, pos, tris);
  for (int threads : {1, 2}) {
    ThreadPool pool(threads);
    pool.execute([&] {
      TileRasterizer r;
      DepthOnly res;
      r.draw(view, pos, tris, tile(8, 8), res);
      EXPECT_EQ(res.tiles.load(), 16);
      EXPECT_EQ(res.withIds.load(), 0);
      EXPECT_EQ(res.covered.load(), 16u * 21u);
      EXPECT_EQ(r.stats().fragmentsTested, 16u * 21u);
      EXPECT_EQ(r.stats().fragmentsWritten, 16u * 21u);
      EXPECT_EQ(r.stats().tileBufferBytes, 8u * 8u * 4u);  // float depth only
    });
  }
}

TEST(RasterStats, NonSquareTilesSplitTheSameTriangles) {
  // 16x4 tiles: 2 x 8 of them. Tile (X, Y) meets the triangles of 8-tiles (2X, Y/2)
  // and (2X + 1, Y/2): every triangle's rows 1..6 straddle two tile rows, so 32 bin
  // entries, two per tile. An upper tile (Y even) holds rows 1..3 of two
  // triangles (2 x 15 fragments), a lower one rows 4..6 (2 x 6).
  const RasterView view = pixelAlignedOrthoView(32, 32);
  std::vector<glm::vec3> pos;
  std::vector<glm::uvec3> tris;
  oneTrianglePerTile(view, pos, tris);
  for (int threads : {1, 2}) {
    const RasterStats s = drawStats(view, pos, tris, tile(16, 4), threads);
    EXPECT_EQ(s.tilesX, 2);
    EXPECT_EQ(s.tilesY, 8);
    EXPECT_EQ(s.binEntries, 32u);
    EXPECT_DOUBLE_EQ(s.overlapFactor, 2.0);
    EXPECT_EQ(s.maxTrisPerTile, 2u);
    EXPECT_EQ(s.trisPerTileHistogram[2], 16u);  // bin 2: two or three triangles
    EXPECT_EQ(s.fragmentsTested, 336u);         // the same pixels as with square tiles
    EXPECT_EQ(s.maxTileFragments, 30u);
    EXPECT_DOUBLE_EQ(s.tileImbalance, 30.0 / 21.0);
    EXPECT_EQ(s.tileBufferBytes, 16u * 4u * 8u);
    EXPECT_EQ(s.tileWidth, 16);
    EXPECT_EQ(s.tileHeight, 4);
  }
}

// Two triangles covering the 32x32 image (diagonal shared): every pixel centre is
// covered exactly once (top-left rule), and each triangle's bounds span every tile.
void fullScreenQuad(const RasterView& view, float z, std::vector<glm::vec3>& pos, std::vector<glm::uvec3>& tris,
                    double x0 = 0, double y0 = 0, double x1 = 32, double y1 = 32) {
  const auto b = static_cast<unsigned>(pos.size());
  for (auto [x, y] : {std::pair{x0, y0}, std::pair{x1, y0}, std::pair{x1, y1}, std::pair{x0, y1}}) {
    glm::vec3 p = screenToWorld(view, x, y);
    p.z = z;
    pos.push_back(p);
  }
  tris.push_back({b, b + 1, b + 2});
  tris.push_back({b, b + 2, b + 3});
}

TEST(RasterStats, FullScreenQuad) {
  const RasterView view = pixelAlignedOrthoView(32, 32);
  std::vector<glm::vec3> pos;
  std::vector<glm::uvec3> tris;
  fullScreenQuad(view, -1.0f, pos, tris);
  // A zero-area triangle and one between pixel centres (its bounds hold none).
  const auto b = static_cast<unsigned>(pos.size());
  pos.push_back(screenToWorld(view, 2.6, 2.6));
  pos.push_back(screenToWorld(view, 2.9, 2.6));
  pos.push_back(screenToWorld(view, 2.6, 2.9));
  tris.push_back({b, b + 1, b + 2});
  tris.push_back({b, b, b + 1});
  for (int threads : {1, 2}) {
    const RasterStats s = drawStats(view, pos, tris, tile(8, 8), threads);
    EXPECT_EQ(s.trianglesIn, 4u);
    EXPECT_EQ(s.degenerate, 1u);
    EXPECT_EQ(s.culledNoPixel, 1u);
    EXPECT_EQ(s.trianglesBinned, 2u);
    EXPECT_EQ(s.binEntries, 32u);  // both triangles' bounds cover all 16 tiles
    EXPECT_DOUBLE_EQ(s.overlapFactor, 16.0);
    EXPECT_EQ(s.trisPerTileHistogram[2], 16u);
    EXPECT_EQ(s.fragmentsTested, 1024u);
    EXPECT_EQ(s.fragmentsWritten, 1024u);
    EXPECT_EQ(s.maxTileFragments, 64u);
    EXPECT_DOUBLE_EQ(s.tileImbalance, 1.0);
  }
}

TEST(RasterStats, OverlappingQuadsCountOverdraw) {
  // A full-screen quad at z = -2 and a nearer 16x16 quad [8, 24)^2 at z = -1.
  // Nearer first: the far quad tests 1024 fragments but wins only the 768 outside
  // the near one. Far first: every fragment of both is written (1024 + 256).
  const RasterView view = pixelAlignedOrthoView(32, 32);
  for (bool nearFirst : {true, false}) {
    std::vector<glm::vec3> pos;
    std::vector<glm::uvec3> tris;
    if (nearFirst) {
      fullScreenQuad(view, -1.0f, pos, tris, 8, 8, 24, 24);
      fullScreenQuad(view, -2.0f, pos, tris);
    } else {
      fullScreenQuad(view, -2.0f, pos, tris);
      fullScreenQuad(view, -1.0f, pos, tris, 8, 8, 24, 24);
    }
    for (int threads : {1, 2})
      for (const RasterConfig& cfg : {tile(8, 8), tile(32, 8), tile(4, 16)}) {
        const RasterStats s = drawStats(view, pos, tris, cfg, threads);
        EXPECT_EQ(s.fragmentsTested, 1024u + 256u);
        EXPECT_EQ(s.fragmentsWritten, nearFirst ? 1024u : 1280u) << cfg.tileWidth() << "x" << cfg.tileRows();
      }
  }
}

TEST(RasterStats, BadTileHeightIsAnInputError) {
  const RasterView view = pixelAlignedOrthoView(8, 8);
  TileRasterizer r;
  test::CaptureResolver cap(8, 8);
  EXPECT_THROW(r.draw(view, {}, {}, tile(8, 3), cap), InputError);
  EXPECT_THROW(r.draw(view, {}, {}, tile(8, 512), cap), InputError);
}

}  // namespace
}  // namespace penumbra
