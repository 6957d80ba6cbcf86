// afsm step 2b: influence regions binned into tiles in triangle order
// (afsm_internal.h; the reasoning is in afsm.cpp, step 2).
#include <limits>

#include "afsm_internal.h"

namespace penumbra::afsm {

void binInfluenceRegions(const std::vector<TriLS>& tris, const ReceiverGrid& grid, const SampleTable& S, double wx,
                         double wy, OrderedBins<std::uint32_t>& bins) {
  const double tileSpan = grid.cell * kTileCells;
  const int tilesX = grid.tilesX, tilesY = grid.tilesY;
  auto forTiles = [&](const TriLS& T, auto&& fn) {
    double ga0, ga1, gb0, gb1;
    influenceRange(T, grid.globalZmax, wx, wy, ga0, ga1, gb0, gb1);
    // Receivers outside the grid's bounds sit in the border cells, so regions are
    // clamped to the grid the same way (a region entirely beyond an edge still
    // reaches the border tiles), and border tiles extend to infinity.
    const int tx0 = clampedIndex(ga0, grid.a0, tileSpan, tilesX), tx1 = clampedIndex(ga1, grid.a0, tileSpan, tilesX);
    const int ty0 = clampedIndex(gb0, grid.b0, tileSpan, tilesY), ty1 = clampedIndex(gb1, grid.b0, tileSpan, tilesY);
    for (int ty = ty0; ty <= ty1; ++ty)
      for (int tx = tx0; tx <= tx1; ++tx) {
        const std::size_t t = static_cast<std::size_t>(ty) * tilesX + tx;
        const TileBounds& tb = grid.tiles[t];
        if (!tb.used() || tb.zmax() <= T.zmin) continue;
        double ta0, ta1, tb0, tb1;
        influenceRange(T, tb.zmax(), wx, wy, ta0, ta1, tb0, tb1);
        const double inf = std::numeric_limits<double>::infinity();
        const double cx0 = tx == 0 ? -inf : grid.a0 + tx * tileSpan;
        const double cx1 = tx == tilesX - 1 ? inf : grid.a0 + (tx + 1) * tileSpan;
        const double cy0 = ty == 0 ? -inf : grid.b0 + ty * tileSpan;
        const double cy1 = ty == tilesY - 1 ? inf : grid.b0 + (ty + 1) * tileSpan;
        if (ta1 < cx0 || ta0 > cx1 || tb1 < cy0 || tb0 > cy1) continue;
        if (T.deep && (tileOnLightSide(T, tb) || outsideLightPyramidOfTile(T, tb, S))) continue;
        fn(t);
      }
  };
  // Binned in chunk order, so every bin lists its triangles in submission order.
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
