// afsm step 1: receivers in light space and the receiver grid (afsm_internal.h).
#include <algorithm>
#include <cmath>

#include "afsm_internal.h"
#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"
#include "penumbra/rt/shadow_rays.h"

namespace penumbra::afsm {

namespace {

/// The grid's shape, from bench_samples (afsm exact, N = 256, 2 threads; medians of
/// 3, ms, bunny / dragon / Sponza): the uniform square grid of sqrt(n) cells a side
/// over the quantile bounds took 170 / 983-989 / 1299-1311. Columns of equal counts
/// (s = 1) gave 201 / 517 / 1600: the dragon's bulk spread over many tiles, but
/// small triangles elsewhere met 2.3x as many tiles (each a bin entry, a flush of a
/// part-filled batch, a row scan set-up). Each column a quarter by count and three
/// quarters by width (s = 0.25) and half as many a side (cells of about four
/// receivers): 159-161 / 451-453 / 1259-1265. Without the count share (s = 0) the
/// dragon took 1050.
constexpr double kCountShare = 0.25;
constexpr double kGridScale = 0.5;  // G = kGridScale sqrt(receivers)

Receiver makeReceiver(const ViewSampleBuffer& view, const LightFrame& frame, std::uint32_t pixel) {
  const glm::dvec3 o = receiverOrigin(view, frame, pixel);
  Receiver r;
  r.pixel = pixel;
  const double z = std::max(o.z, 1e-30);
  r.a = static_cast<float>(o.x / z);
  r.b = static_cast<float>(o.y / z);
  r.invZ = static_cast<float>(1.0 / z);
  return r;
}

}  // namespace

void GridAxis::assignColumns(std::span<const std::uint32_t> counts, int G, double countShare) {
  PENUMBRA_CHECK(counts.size() == static_cast<std::size_t>(bins) && G >= 1 && G <= 65536, "grid axis of ", bins,
                 " bins given ", counts.size(), " counts for ", G, " columns");
  std::uint64_t n = 0;
  for (const std::uint32_t c : counts) n += c;
  columnOf.resize(counts.size());
  std::uint64_t before = 0;
  for (std::size_t k = 0; k < counts.size(); ++k) {
    const double f = countShare * static_cast<double>(before) / static_cast<double>(std::max<std::uint64_t>(n, 1)) +
                     (1.0 - countShare) * static_cast<double>(k) / static_cast<double>(counts.size());
    columnOf[k] = static_cast<std::uint16_t>(std::min(static_cast<int>(f * G), G - 1));
    before += counts[k];
  }
}

glm::dvec3 receiverOrigin(const ViewSampleBuffer& view, const LightFrame& frame, std::uint32_t pixel) {
  const ViewSample& s = view.samples[pixel];
  return frame.toLight(glm::dvec3(offsetRayOrigin(s.wsPos, s.wsGeomNormal)));
}

void buildReceiverGrid(const ViewSampleBuffer& view, const LightFrame& frame, std::span<const std::uint32_t> pixels,
                       double gridQuantile, std::span<std::byte> scratch, ReceiverGrid& grid) {
  // The receivers are made once, into arrays in `scratch` (the masks' storage, free
  // until the masks are written): their image positions and 1 / z, from which the
  // grid's bounds and columns are made and the grid then stores them, rather than
  // kept in a list beside the grid (a second copy, 40 bytes a receiver then, was the
  // largest part of afsm's peak memory after the masks).
  const std::size_t n = pixels.size();
  // n values of type T carved from `space`, or in `own` when they do not fit.
  auto place = [n]<typename T>(std::span<std::byte>& space, std::vector<T>& own) {
    std::span<T> v = carveArray<T>(space, n);
    if (v.size() == n) return v;
    own.resize(n);
    return std::span<T>(own);
  };
  std::vector<float> ownA, ownB, ownZ;
  std::vector<std::uint32_t> ownBins;
  const std::span<float> as = place(scratch, ownA), bs = place(scratch, ownB), izs = place(scratch, ownZ);
  // Each receiver's histogram bins (below), x in the low 16 bits and y in the high.
  const std::span<std::uint32_t> binsOf = place(scratch, ownBins);
  parallelFor(0, pixels.size(), 256, [&](std::size_t i) {
    const Receiver r = makeReceiver(view, frame, pixels[i]);
    as[i] = r.a;
    bs[i] = r.b;
    izs[i] = r.invZ;
  });
  // Each axis's bounds: the q and 1 - q quantiles (q = grid_quantile, 0.5%) of the
  // receivers' image positions (receivers next to the light's plane have |x/z|
  // without bound). Receivers outside fall into the border columns, and influence
  // regions are clamped the same way (GridAxis::column), so nothing is missed.
  const int G = std::clamp(static_cast<int>(kGridScale * std::sqrt(static_cast<double>(n))), 16, 2048);
  grid.G = G;
  double quantileBytes = 0;  // the selections' copies, where `scratch` has no room for them
  {
    // Each axis's selection has a copy of its positions, where the counters will go
    // (they are gone before the counters are made); the two axes are selected at
    // once, one task each (nth_element is sequential: the same bounds for any thread
    // count).
    std::span<std::byte> rest = scratch;
    std::vector<float> ownX, ownY;
    const std::span<float> vx = place(rest, ownX), vy = place(rest, ownY);
    quantileBytes = static_cast<double>((ownX.capacity() + ownY.capacity()) * sizeof(float));
    auto quantiles = [&](std::span<const float> src, std::span<float> v, double q, GridAxis& axis) {
      std::copy(src.begin(), src.end(), v.begin());
      const std::size_t kLo = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1)));
      const std::size_t kHi = std::min(v.size() - 1, static_cast<std::size_t>((1.0 - q) * (v.size() - 1)));
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(kLo), v.end());
      axis.lo = v[kLo];
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(kHi), v.end());
      axis.hi = v[kHi];
      const float pad = 0.05f * (axis.hi - axis.lo) + 1e-6f;
      axis.lo -= pad;
      axis.hi += pad;
      axis.bins = GridAxis::kBinsPerColumn * G;
      axis.perBin = axis.bins / (std::max(static_cast<double>(axis.hi - axis.lo), 1e-12) * (1.0 + 1e-6));
    };
    parallelFor(0, 2, 1, [&](std::size_t a) {
      if (a == 0) quantiles(as, vx, gridQuantile, grid.x);
      else quantiles(bs, vy, gridQuantile, grid.y);
    });
  }
  double histBytes = 0;  // the threads' histograms, freed before the sort
  // The columns (GridAxis): a histogram of each axis over its bins (integer
  // counts, summed over the threads' histograms, so the same for any thread count),
  // then GridAxis::assignColumns with s = kCountShare.
  {
    constexpr std::size_t kCountChunk = 16384;
    const std::size_t bins = static_cast<std::size_t>(grid.x.bins);  // grid.y.bins too
    PerThread<std::vector<std::uint32_t>> hist([bins] { return std::vector<std::uint32_t>(2 * bins, 0u); });
    hist.prepare();
    parallelFor(0, (n + kCountChunk - 1) / kCountChunk, 1, [&](std::size_t c) {
      std::uint32_t* h = hist.local().data();
      for (std::size_t i = c * kCountChunk; i < std::min(n, (c + 1) * kCountChunk); ++i) {
        const auto hx = static_cast<std::uint32_t>(grid.x.binOf(as[i]));
        const auto hy = static_cast<std::uint32_t>(grid.y.binOf(bs[i]));
        ++h[hx];
        ++h[bins + hy];
        binsOf[i] = hy << 16 | hx;  // (GridAxis::column of as[i] is columnOf[hx])
      }
    });
    std::vector<std::uint32_t> counts(2 * bins, 0u);  // at most n < 2^32 each
    std::size_t histograms = 0;
    hist.forEach([&](const std::vector<std::uint32_t>& h) {
      for (std::size_t k = 0; k < 2 * bins; ++k) counts[k] += h[k];
      ++histograms;
    });
    grid.x.assignColumns(std::span<const std::uint32_t>(counts).first(bins), G, kCountShare);
    grid.y.assignColumns(std::span<const std::uint32_t>(counts).subspan(bins), G, kCountShare);
    histBytes = static_cast<double>((histograms + 1) * 2 * bins * sizeof(std::uint32_t));  // and their sum
  }
  // Count, exclusive prefix sum, compact array, as in the slides: receivers are
  // stored in cell order (themselves, not indices), so that the test loop reads each
  // cell's receivers sequentially. The counters are capped at four a cell, which
  // makes at most three counting groups (each group's row has a spare cache line, so
  // four rows do not fit; one per chunk below three chunks): enough for two threads,
  // and 12 bytes a cell beside the receivers' 16.
  constexpr std::size_t kChunk = 16384;
  const std::size_t nChunks = (n + kChunk - 1) / kChunk;
  const std::size_t numCells = static_cast<std::size_t>(G) * G;
  const std::size_t countCells = 4 * numCells;
  const std::span<std::uint32_t> counters =
      carveArray<std::uint32_t>(scratch, OrderedBins<Receiver>::counterCells(numCells, nChunks, countCells));
  grid.cells.build(
      numCells, nChunks,
      [&](std::size_t c, auto&& sink) {
        for (std::size_t i = c * kChunk; i < std::min(n, (c + 1) * kChunk); ++i) {
          // The cell of grid.cellX(as[i]), grid.cellY(bs[i]), from the bins already found.
          const std::size_t cx = grid.x.columnOf[binsOf[i] & 0xFFFFu], cy = grid.y.columnOf[binsOf[i] >> 16];
          sink(cy * G + cx, Receiver{as[i], bs[i], izs[i], pixels[i]});
        }
      },
      countCells, counters);
  // Step 1's peak: the receivers' arrays `scratch` had no room for, throughout; with
  // them the selection's copy (where it did not fit either), then the axes' tables
  // and the threads' histograms, then the tables and the cells (with their own
  // counters, when `scratch` had no room for them).
  grid.peakBytes = static_cast<double>((ownA.capacity() + ownB.capacity() + ownZ.capacity()) * sizeof(float) +
                                       ownBins.capacity() * sizeof(std::uint32_t)) +
                   std::max({quantileBytes, static_cast<double>(grid.axisBytes()) + histBytes,
                             static_cast<double>(grid.axisBytes() + grid.cells.bytes())});
  grid.cells.releaseCounters();
  std::vector<float>().swap(ownA);
  std::vector<float>().swap(ownB);
  std::vector<float>().swap(ownZ);
  std::vector<std::uint32_t>().swap(ownBins);
  // Tiles, the deepest receiver of each and their receiver counts; one task per row
  // of tiles (each tile's bounds are made by one task, in cell order).
  grid.tilesX = grid.tilesY = (G + kTileCells - 1) / kTileCells;
  grid.tiles.assign(static_cast<std::size_t>(grid.tilesX) * grid.tilesY, TileBounds{});
  std::vector<std::size_t> tileCount(grid.tiles.size(), 0);
  parallelFor(0, static_cast<std::size_t>(grid.tilesY), 1, [&](std::size_t ty) {
    for (int cy = static_cast<int>(ty) * kTileCells; cy < std::min(G, (static_cast<int>(ty) + 1) * kTileCells); ++cy)
      for (int cx = 0; cx < G; ++cx) {
        const std::size_t t = ty * grid.tilesX + cx / kTileCells;
        for (const Receiver& r : grid.cells.bin(static_cast<std::size_t>(cy) * G + cx)) {
          // The depth from the receiver's 1 / z (float: within a relative 6e-8 of
          // 1 / o.z), widened by a relative 1e-6: the bounds still hold o, and o itself,
          // made again from the view sample (a cache miss per receiver in cell order),
          // is needed only outside that range of 1 / z, where z was clamped or 1 / z
          // is subnormal.
          const float iz = r.invZ;
          if (iz > 1e-30f && iz < 1e29f) {
            const double z = 1.0 / static_cast<double>(iz);
            grid.tiles[t].add(r.a, r.b, z * (1.0 - 1e-6), z * (1.0 + 1e-6));
          } else {
            grid.tiles[t].add(r.a, r.b, receiverOrigin(view, frame, r.pixel).z);
          }
          ++tileCount[t];
        }
      }
  });
  grid.globalZmax = 0.0f;
  for (const TileBounds& b : grid.tiles) grid.globalZmax = std::max(grid.globalZmax, b.zmax());
  grid.largestTile = tileCount.empty() ? 0 : *std::max_element(tileCount.begin(), tileCount.end());
  grid.peakBytes += static_cast<double>(grid.tiles.size() * sizeof(TileBounds));
}

}  // namespace penumbra::afsm
