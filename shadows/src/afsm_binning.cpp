// afsm step 2b: influence regions binned into tiles in triangle order
// (afsm_internal.h; the reasoning is in afsm.cpp, step 2).
#include "afsm_internal.h"

namespace penumbra::afsm {

namespace {

/// Blocks of kBlockTiles x kBlockTiles tiles whose receivers' bounds a deep triangle's
/// culls are tried on first (see binInfluenceRegions).
constexpr int kBlockTiles = 4;

}  // namespace

void binInfluenceRegions(const std::vector<TriLS>& tris, const ReceiverGrid& grid, const SampleTable& S, double wx,
                         double wy, OrderedBins<std::uint32_t>& bins) {
  const int tilesX = grid.tilesX, tilesY = grid.tilesY;
  // Whether T can block a receiver of bounds tb lying in tiles [x0, x1] x [y0, y1]:
  // the tile tests, on a tile or on a block's merged bounds. The influence box is
  // compared in grid columns and rows (GridAxis::column, monotone), as testTiles
  // finds its receivers: a receiver whose position lies in the box has its column
  // between those of the box's ends. (Border columns take every receiver beyond the
  // grid's bounds, and a box beyond them is clamped into them the same way.)
  auto reaches = [&](const TriLS& T, const TileBounds& tb, int x0, int x1, int y0, int y1) {
    if (!tb.used() || tb.zmax() <= T.zmin) return false;
    double ta0, ta1, tb0, tb1;
    influenceRange(T, tb.zmax(), wx, wy, ta0, ta1, tb0, tb1);
    if (grid.cellX(ta1) < x0 * kTileCells || grid.cellX(ta0) >= (x1 + 1) * kTileCells ||
        grid.cellY(tb1) < y0 * kTileCells || grid.cellY(tb0) >= (y1 + 1) * kTileCells)
      return false;
    return !(T.deep && (tileOnLightSide(T, tb) || outsideLightPyramidOfTile(T, tb, S)));
  };
  // A deep triangle's box often spans every tile (floors, walls; unbounded where it
  // crosses the light's plane), and the culls of each tile were most of this step's
  // time in Sponza. They are tried on a block's merged bounds first: the block's
  // receivers lie in the frustum piece of those bounds, a convex set holding every
  // tile's piece. The pyramid cull is linear in the receiver, and the plane cull
  // compares a linear function with a margin convex in it, so both hold on the whole
  // piece when they hold at its corners, and a block the culls reject has every tile
  // rejected (the block's tolerances, from its larger coordinates, are at least each
  // tile's). Its deepest receiver is the deepest of its tiles, so its influence box
  // holds theirs.
  const int blocksX = (tilesX + kBlockTiles - 1) / kBlockTiles, blocksY = (tilesY + kBlockTiles - 1) / kBlockTiles;
  std::vector<TileBounds> blocks(static_cast<std::size_t>(blocksX) * blocksY);
  for (int ty = 0; ty < tilesY; ++ty)
    for (int tx = 0; tx < tilesX; ++tx) {
      const TileBounds& t = grid.tiles[static_cast<std::size_t>(ty) * tilesX + tx];
      if (t.used()) blocks[static_cast<std::size_t>(ty / kBlockTiles) * blocksX + tx / kBlockTiles].merge(t);
    }
  auto forTiles = [&](const TriLS& T, auto&& fn) {
    double ga0, ga1, gb0, gb1;
    influenceRange(T, grid.globalZmax, wx, wy, ga0, ga1, gb0, gb1);
    // Receivers outside the grid's bounds sit in the border cells, so regions are
    // clamped to the grid the same way (a region entirely beyond an edge still
    // reaches the border tiles).
    const int tx0 = grid.cellX(ga0) / kTileCells, tx1 = grid.cellX(ga1) / kTileCells;
    const int ty0 = grid.cellY(gb0) / kTileCells, ty1 = grid.cellY(gb1) / kTileCells;
    auto tilesOf = [&](int x0, int x1, int y0, int y1) {
      for (int ty = y0; ty <= y1; ++ty)
        for (int tx = x0; tx <= x1; ++tx) {
          const std::size_t t = static_cast<std::size_t>(ty) * tilesX + tx;
          if (reaches(T, grid.tiles[t], tx, tx, ty, ty)) fn(t);
        }
    };
    if (!T.deep) {
      tilesOf(tx0, tx1, ty0, ty1);
      return;
    }
    for (int by = ty0 / kBlockTiles; by <= ty1 / kBlockTiles; ++by)
      for (int bx = tx0 / kBlockTiles; bx <= tx1 / kBlockTiles; ++bx) {
        const int x0 = bx * kBlockTiles, x1 = std::min(tilesX, x0 + kBlockTiles) - 1;
        const int y0 = by * kBlockTiles, y1 = std::min(tilesY, y0 + kBlockTiles) - 1;
        if (!reaches(T, blocks[static_cast<std::size_t>(by) * blocksX + bx], x0, x1, y0, y1)) continue;
        tilesOf(std::max(x0, tx0), std::min(x1, tx1), std::max(y0, ty0), std::min(y1, ty1));
      }
  };
  // Binned in chunk order, so every bin lists its triangles in submission order (the
  // tiles of one triangle may come in any fixed order).
  // OrderedBins calls emit twice per chunk (count, then fill), so the culls run twice:
  // keeping the (tile, triangle) pairs between the two passes instead cost 8 bytes a
  // pair at afsm's memory peak, for a few milliseconds saved.
  constexpr std::size_t kChunk = 1024;
  const std::size_t nChunks = (tris.size() + kChunk - 1) / kChunk;
  bins.build(grid.tiles.size(), nChunks, [&](std::size_t c, auto&& sink) {
    for (std::size_t i = c * kChunk; i < std::min(tris.size(), (c + 1) * kChunk); ++i)
      forTiles(tris[i], [&](std::size_t t) { sink(t, static_cast<std::uint32_t>(i)); });
  });
}

}  // namespace penumbra::afsm
