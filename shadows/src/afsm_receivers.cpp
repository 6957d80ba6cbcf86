// afsm step 1: receivers in light space and the receiver grid (afsm_internal.h).
#include <algorithm>
#include <cmath>

#include "afsm_internal.h"
#include "penumbra/rt/shadow_rays.h"

namespace penumbra::afsm {

void buildReceiverGrid(const ViewSampleBuffer& view, const LightFrame& frame, std::span<const std::uint32_t> pixels,
                       double gridQuantile, ReceiverGrid& grid) {
  std::vector<Receiver> recv(pixels.size());
  parallelFor(0, pixels.size(), 256, [&](std::size_t i) {
    const ViewSample& s = view.samples[pixels[i]];
    Receiver& r = recv[i];
    r.pixel = pixels[i];
    r.o = frame.toLight(glm::dvec3(offsetRayOrigin(s.wsPos, s.wsGeomNormal)));
    r.oScale = std::max({std::abs(r.o.x), std::abs(r.o.y), std::abs(r.o.z)});
    const double z = std::max(r.o.z, 1e-30);
    r.a = static_cast<float>(r.o.x / z);
    r.b = static_cast<float>(r.o.y / z);
    r.invZ = static_cast<float>(1.0 / z);
  });
  // Grid bounds: the q and 1 - q quantiles (q = grid_quantile, 0.5%) of the
  // receivers' image positions (receivers next to the light's plane have |x/z|
  // without bound and would otherwise squeeze everyone else into a few cells).
  // Receivers outside fall into the border cells, and influence regions are clamped
  // the same way, so nothing is missed.
  {
    std::vector<float> as(recv.size()), bs(recv.size());
    for (std::size_t i = 0; i < recv.size(); ++i) {
      as[i] = recv[i].a;
      bs[i] = recv[i].b;
    }
    auto quantile = [](std::vector<float>& v, double q) {
      const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1)));
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
      return v[k];
    };
    grid.a0 = quantile(as, gridQuantile);
    grid.a1 = quantile(as, 1.0 - gridQuantile);
    grid.b0 = quantile(bs, gridQuantile);
    grid.b1 = quantile(bs, 1.0 - gridQuantile);
    const float pa = 0.05f * (grid.a1 - grid.a0) + 1e-6f, pb = 0.05f * (grid.b1 - grid.b0) + 1e-6f;
    grid.a0 -= pa;
    grid.a1 += pa;
    grid.b0 -= pb;
    grid.b1 += pb;
  }
  const int G = std::clamp(static_cast<int>(std::sqrt(static_cast<double>(recv.size()))), 16, 2048);
  grid.G = G;
  const double extent =
      std::max({static_cast<double>(grid.a1 - grid.a0), static_cast<double>(grid.b1 - grid.b0), 1e-12});
  grid.cell = extent * (1.0 + 1e-6) / G;
  // Count, exclusive prefix sum, compact array, as in the slides: receivers are
  // stored in cell order (themselves, not indices), so that the test loop reads each
  // cell's receivers sequentially.
  constexpr std::size_t kChunk = 16384;
  const std::size_t nChunks = (recv.size() + kChunk - 1) / kChunk;
  grid.cells.build(static_cast<std::size_t>(G) * G, nChunks, [&](std::size_t c, auto&& sink) {
    for (std::size_t i = c * kChunk; i < std::min(recv.size(), (c + 1) * kChunk); ++i)
      sink(static_cast<std::size_t>(grid.cellY(recv[i].b)) * G + grid.cellX(recv[i].a), recv[i]);
  });
  // Tiles and the deepest receiver of each.
  grid.tilesX = grid.tilesY = (G + kTileCells - 1) / kTileCells;
  grid.tiles.assign(static_cast<std::size_t>(grid.tilesX) * grid.tilesY, TileBounds{});
  for (const Receiver& r : recv) {
    const int cx = grid.cellX(r.a), cy = grid.cellY(r.b);
    grid.tiles[static_cast<std::size_t>(cy / kTileCells) * grid.tilesX + cx / kTileCells].add(r.a, r.b, r.o.z);
  }
  grid.globalZmax = 0.0f;
  for (const TileBounds& b : grid.tiles) grid.globalZmax = std::max(grid.globalZmax, b.zmax());
  // Peak while sorting: the receivers twice (list and cells) plus the grid.
  grid.peakBytes = static_cast<double>(recv.size() * 2 * sizeof(Receiver) + grid.cells.bytes() -
                                       grid.cells.size() * sizeof(Receiver) +
                                       grid.tiles.size() * sizeof(TileBounds));
}

}  // namespace penumbra::afsm
