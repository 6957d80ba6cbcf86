// Internal: the rooms of `afsm` (not a public header). The algorithm is documented
// at the top of afsm.cpp; each step lives in its own file:
//
//   afsm_receivers.cpp  step 1: receivers in light space and the receiver grid
//   afsm_triangles.cpp  step 2a: triangles classified into two phases, in light space,
//                       their planes, and the exact culls
//   afsm_binning.cpp    step 2b: influence regions binned into tiles, in triangle order
//   afsm_kernel.cpp     step 3: the pair test (slab clip, projection, sample tests)
//                       and the per-tile loop over (triangle, receiver) pairs
//
// afsm.cpp is the façade: parameters, the horizon masks, the two half-space passes
// and the resolve.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/core/large_buffer.h"
#include "penumbra/core/parallel.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/scenes/scene.h"
#include "sample_tests.h"

namespace penumbra::afsm {

using namespace ::penumbra::detail;  // SampleTable, Line and the sample tests (sample_tests.h)

constexpr int kTileCells = 8;  // tiles are kTileCells x kTileCells grid cells

enum class TestKind { Exact, Lut };

/// floor(t) clamped to [0, n - 1], clamped before the conversion: regions of
/// triangles that cross the light's plane reach |x/z| ~ 1e8 and more, which overflows
/// int (and the conversion is then undefined: on x86 it yields INT_MIN, which clamped
/// the far end of a region to 0 and dropped its tiles). Monotone in t. (Without a call
/// to floor: for t >= 0 the conversion's truncation is the floor.)
inline int clampedIndex(double t, int n) {
  if (!(t >= 0.0)) return 0;  // also NaN
  return t >= static_cast<double>(n - 1) ? n - 1 : static_cast<int>(t);
}

/// The light's frame: light-space coordinates (x along right, y along up, z along the
/// normal), z multiplied by `sign` in the mirrored pass for receivers behind the light.
///
/// Directional lights (`projective`): the sun is at z = -infinity. The projective map
///     (x, y, z) -> D (x, y, 1) / (z0 - z),   z0 = beyond the scene's far side,
/// sends the plane at infinity to z' = 0 and keeps every scene point at 0 < z' <= 1
/// (z0 - z >= D, the scene's diameter). It preserves lines, planes, convexity and
/// orientation (Jacobian determinant D^3 / (z0 - z)^4 > 0) on z < z0, and a sample
/// direction omega ~ (q.x, q.y, -1) (core/sampling.h) becomes the point D (q.x, q.y, 0):
/// the ray o + t omega, t >= 0, becomes the segment from o' to that point. So the
/// directional problem is exactly the area-light problem in the mapped space, with
/// the light's "plane" at z' = 0 and its samples at D q, and every step below runs
/// unchanged. The image-plane position x'/z' = x is the orthographic one.
struct LightFrame {
  glm::dvec3 c, R, U, F;
  double sign = 1.0;
  bool projective = false;  // directional light: the map above
  double z0 = 0.0, D = 1.0;
  [[nodiscard]] glm::dvec3 toLight(const glm::dvec3& w) const {
    const glm::dvec3 d = w - c;
    if (projective) {
      const double k = D / (z0 - glm::dot(d, F));
      return {k * glm::dot(d, R), k * glm::dot(d, U), k};
    }
    return {glm::dot(d, R), glm::dot(d, U), sign * glm::dot(d, F)};
  }
};

/// A triangle in light space (of the current half-space pass).
/// 136 bytes (one per triangle of the current chunk that can block a receiver, held
/// through that chunk's step 3).
struct TriLS {
  glm::dvec3 v[3];
  // Unit normal n, offset d (n . p = d on the plane), and the side the whole light
  // rectangle is on: +1 / -1 beyond +tol() / -tol(), 0 if cut.
  glm::dvec3 n{0.0};
  double d = 0.0, scale = 0.0;  // scale: largest |coordinate| (of T and the light)
  float zmin;
  float a0, a1, b0, b1;  // image-plane bounding box of its part in front of the light plane
  std::int8_t lightSide = 0;
  bool deep = false;  // depth range > 5% of its nearest depth (see afsm.cpp, step 2)

  /// The tolerance of side tests against T's plane.
  [[nodiscard]] double tol() const { return 1e-7 * scale; }
};
static_assert(sizeof(TriLS) == 136);

/// The receivers of one tile: the bounds of o.x / o.z, o.y / o.z and o.z. They lie in
/// the frustum piece spanned by these bounds, whose 8 corners are returned.
struct TileBounds {
  double a0 = 1e300, a1 = -1e300, b0 = 1e300, b1 = -1e300, z0 = 1e300, z1 = -1e300;
  /// a, b: o.x / o.z and o.y / o.z rounded to float (a relative 6e-8), so the bounds
  /// are widened by 1e-6 relative, which keeps the frustum piece around every o.
  void add(float a, float b, double z) { add(a, b, z, z); }
  /// ... for a depth known to lie in [zLo, zHi].
  void add(float a, float b, double zLo, double zHi) {
    const double sa = 1e-6 * std::abs(a) + 1e-30, sb = 1e-6 * std::abs(b) + 1e-30;
    a0 = std::min(a0, a - sa);
    a1 = std::max(a1, a + sa);
    b0 = std::min(b0, b - sb);
    b1 = std::max(b1, b + sb);
    z0 = std::min(z0, zLo);
    z1 = std::max(z1, zHi);
  }
  /// Grows these bounds to hold `o`'s (a block of tiles: afsm_binning.cpp).
  void merge(const TileBounds& o) {
    a0 = std::min(a0, o.a0), a1 = std::max(a1, o.a1), b0 = std::min(b0, o.b0), b1 = std::max(b1, o.b1);
    z0 = std::min(z0, o.z0), z1 = std::max(z1, o.z1);
  }
  [[nodiscard]] bool used() const { return z0 <= z1; }
  /// The deepest receiver, rounded to float as the triangles' nearest depths are.
  [[nodiscard]] float zmax() const { return used() ? static_cast<float>(z1) : 0.0f; }
  void corners(glm::dvec3 (&c)[8]) const {
    int k = 0;
    for (double z : {z0, z1})
      for (double a : {a0, a1})
        for (double b : {b0, b1}) c[k++] = {a * z, b * z, z};
  }
};

/// 16 bytes: the grid holds one per covered pixel, as many as the masks (32 bytes each
/// at N = 256), so its size decides whether afsm's memory stays within 2x the masks.
/// The ray origin itself (24 bytes in double) is not kept: receiverOrigin() makes it
/// again, the same bits, where a tile's tests need it.
struct Receiver {
  float a, b;           // image-plane position of the ray origin o: o.x / o.z, o.y / o.z
  float invZ;           // 1 / o.z
  std::uint32_t pixel;  // view-sample index
};
static_assert(sizeof(Receiver) == 16);

/// The ray origin of view sample `pixel` in light space: offset as the reference's
/// (rt/shadow_rays.h). A pure function of its arguments.
glm::dvec3 receiverOrigin(const ViewSampleBuffer& view, const LightFrame& frame, std::uint32_t pixel);

/// One axis of the receiver grid: G columns whose boundaries blend equal widths and
/// equal receiver counts (assignColumns). The axis's bounds [lo, hi] are cut into
/// kBinsPerColumn x G equal bins, and each bin belongs to one column, in order
/// (`columnOf`, non-decreasing), so column(v) is monotone in v. A receiver's cell and
/// the cells and tiles a region reaches are all found by this one function (the
/// per-receiver influence test then compares positions themselves, in float).
/// Values beyond the bounds (and NaN) fall into the border columns. Counts matter
/// because receivers' image positions have long tails (x/z grows without bound near
/// the light's plane): on the dragon a uniform grid over the bounds put 86,032 of the
/// 298,217 receivers in one tile of 8 x 8 cells.
struct GridAxis {
  static constexpr int kBinsPerColumn = 16;  // (bin indices < 2^15 for G <= 2048: step 1 packs two in 32 bits)
  float lo = 0, hi = 0;                 // bounds (quantiles, padded)
  double perBin = 1;                    // bins per image-plane unit
  int bins = 1;                         // kBinsPerColumn x G
  std::vector<std::uint16_t> columnOf;  // `bins` entries, each < G <= 2048

  /// The bin of v: floor((v - lo) perBin), clamped (monotone in v: a difference and a
  /// product by a positive constant are, in floating point too).
  [[nodiscard]] int binOf(double v) const { return clampedIndex((v - lo) * perBin, bins); }
  [[nodiscard]] int column(double v) const { return columnOf[static_cast<std::size_t>(binOf(v))]; }
  /// columnOf from the receivers' count in each bin (`bins` of them): bin h goes to
  /// column floor(G (s c(h) + (1 - s) h / bins)), clamped to G - 1, where c(h) is the
  /// fraction of receivers in the bins before h and s = countShare.
  void assignColumns(std::span<const std::uint32_t> counts, int G, double countShare);
};

/// Step 1's product: the receivers of one half-space in a G x G grid over their
/// image-plane positions (columns and rows partly by width, partly by count: GridAxis),
/// stored in cell order, grouped into tiles of kTileCells x kTileCells cells.
struct ReceiverGrid {
  int G = 0, tilesX = 0, tilesY = 0;
  GridAxis x, y;                    // columns over a = o.x / o.z, rows over b = o.y / o.z
  OrderedBins<Receiver> cells;      // cell cy * G + cx: its receivers, in pixel order
  std::vector<TileBounds> tiles;
  float globalZmax = 0.0f;   // deepest receiver of any tile
  std::size_t largestTile = 0;  // receivers of the fullest tile
  double peakBytes = 0.0;    // step 1's: the cells, the axes' tables, and what of the scratch `scratch` could not hold

  [[nodiscard]] int cellX(double a) const { return x.column(a); }
  [[nodiscard]] int cellY(double b) const { return y.column(b); }
  /// Bytes held through steps 2-3 besides the cells and tiles: the axes' tables.
  [[nodiscard]] std::size_t axisBytes() const { return (x.columnOf.size() + y.columnOf.size()) * sizeof(std::uint16_t); }
};

/// Step 1 for the receivers `pixels` (view-sample indices) in frame `frame`. The
/// sort's scratch (the receivers' image positions and 1 / z, 12 bytes each, their
/// histogram bins, 4, the bounds' selection copies of both coordinates, 8, and the cells'
/// counters, 4 bytes per cell and counting group: 12 bytes a cell, about 3 a receiver,
/// from 3 chunks of receivers up) goes in `scratch` when it fits, in the order of that
/// list (what does not fit is allocated); `scratch` is memory the caller uses for
/// something else afterwards (the masks), and its contents are overwritten.
void buildReceiverGrid(const ViewSampleBuffer& view, const LightFrame& frame, std::span<const std::uint32_t> pixels,
                       double gridQuantile, std::span<std::byte> scratch, ReceiverGrid& grid);

/// Step 2a: which of the world's triangles can block some receiver (in front of the
/// deepest receiver, not entirely behind the light's plane, and not skipped as
/// back-facing parts of closed objects, `closed` per object; `S` gives the light's
/// extent), and in which of two phases they are tested: first those that face the
/// whole light (the light on the front side of their winding's plane), then the rest.
/// A receiver meets every triangle of the first phase before any of the second, each
/// phase in triangle order, so its mask fills up (and later pairs stop at the
/// full-mask check) sooner: a closed object's far side blocks what its near side
/// already did. Masks are ORs, so the order changes no mask, only the counts (and
/// those are the same for any triangle chunk and thread count). One bit per triangle
/// and phase.
struct TrianglePhases {
  static constexpr int kPhases = 2;
  std::vector<std::uint64_t> bits[kPhases];  // bit t % 64 of word t / 64: triangle t is in the phase
  std::uint64_t backface = 0;                // triangles skipped by the back-face rule
  [[nodiscard]] std::size_t bytes() const { return (bits[0].size() + bits[1].size()) * sizeof(std::uint64_t); }
  /// The triangles of `phase`.
  [[nodiscard]] std::size_t count(int phase) const;
  /// The end of the chunk of world triangles that starts at `first` and holds `count`
  /// triangles of `phase` (or fewer, up to the last triangle).
  [[nodiscard]] std::size_t chunkEnd(int phase, std::size_t first, std::size_t count, std::size_t triangles) const;
};
void classifyTriangles(const WorldGeometry& world, const LightFrame& frame, const SampleTable& S,
                       const std::vector<bool>& closed, bool backfaceSkip, float globalZmax, TrianglePhases& out);
/// The triangles of `phase` among the world's triangles [first, last) in light space,
/// in triangle order (classifyTriangles' arguments, which must be the same).
void setupTriangles(const WorldGeometry& world, const LightFrame& frame, const SampleTable& S, float globalZmax,
                    const TrianglePhases& phases, int phase, std::size_t first, std::size_t last,
                    std::vector<TriLS>& out);

/// The exact culls of deep triangles (afsm.cpp, step 2). All return true only when
/// the triangle provably blocks no light sample for the receivers concerned.
///  * every point of `ps` strictly on the light's side of T's plane;
[[nodiscard]] bool onLightSide(const TriLS& T, const glm::dvec3* ps, int n);
[[nodiscard]] bool tileOnLightSide(const TriLS& T, const TileBounds& b);
///  * T strictly outside one side plane of the pyramid from every apex in `os`
///    (|os| <= oScale) to the light's bounding rectangle;
[[nodiscard]] bool outsidePyramids(const TriLS& T, const glm::dvec3* os, int n, double oScale, const SampleTable& S);
///    (outsideLightPyramid: for one receiver; testTiles makes it, and onLightSide for
///    one receiver, for a batch of receivers at once: batchCulls);
[[nodiscard]] bool outsideLightPyramid(const TriLS& T, const glm::dvec3& o, const SampleTable& S);
[[nodiscard]] bool outsideLightPyramidOfTile(const TriLS& T, const TileBounds& b, const SampleTable& S);

/// The influence region of T for receivers no deeper than `zmax`: its image box
/// widened by the light's half-extent (wx, wy) x (1/z_t - 1/zmax).
inline void influenceRange(const TriLS& T, float zmax, double wx, double wy, double& ta0, double& ta1, double& tb0,
                           double& tb1) {
  const double k = 1.0 / T.zmin - 1.0 / zmax;  // > 0 when the tile has receivers behind
  ta0 = T.a0 - wx * k;
  ta1 = T.a1 + wx * k;
  tb0 = T.b0 - wy * k;
  tb1 = T.b1 + wy * k;
}

/// Step 2b: every triangle (index into `tris`) in the bins of the tiles its
/// influence region reaches, in triangle order.
void binInfluenceRegions(const std::vector<TriLS>& tris, const ReceiverGrid& grid, const SampleTable& S, double wx,
                         double wy, OrderedBins<std::uint32_t>& bins);

/// Step 3: per-pair and per-tile tests.
struct PairCounts {
  std::uint64_t tests = 0, fullSkips = 0, planeSkips = 0, pyramidSkips = 0;
};
/// Blocks, in `mask`, the samples s for which the segment o -> s crosses T.
void testPair(const TriLS& T, const glm::dvec3& o, const SampleTable& S, TestKind kind, std::span<std::uint64_t> mask);
/// strataRange (sample_tests.h) of n <= 16 light-plane boxes [x0, x1] x [y0, y1], as
/// testTiles makes it for a batch of pairs on `path` (rect strata only): out[j] is
/// {c0, c1, r0, r1, found}; c0..r1 are meaningful where found is 1. (For the test that
/// every path gives strataRange's ranges.)
void batchStrataRanges(const SampleTable& S, SimdPath path, const double* x0, const double* x1, const double* y0,
                       const double* y1, int n, std::int32_t (*out)[5]);
/// lutRow (sample_tests.h) of n <= 16 triples of lines, as testTiles makes it for a
/// batch of pairs on `path`: out[k][j] is line k of triple j's row index in the
/// stored table, plus 2^30 where lutRow complements it (its flip), -1 where lutRow
/// gives none (a null row), -2 where it gives S.lutFull. (For the test that every path
/// gives lutRow's rows; it also checks the batch's flips against the 2^30s.)
void batchLutRows(const SampleTable& S, SimdPath path, const Line (*lines)[3], int n, std::int32_t (*out)[16]);
/// The lut test of n <= 16 pairs as testTiles makes it on `path`, triple j's edge
/// lines `lines[j]`: masks[j S.words, (j + 1) S.words) |= the AND of their rows
/// (none where a row holds no sample), limited to the samples.
void batchLutMasks(const SampleTable& S, SimdPath path, const Line (*lines)[3], int n, std::uint64_t* masks);
/// The receiver scan of testTiles on `path`: bit i % 64 of words[i / 64] is 1 where
/// receiver rc[i] (i < n <= 256) lies in the influence box `box` = {1 / T.zmin, T.a0,
/// T.a1, T.b0, T.b1, wx, wy} narrowed to its own depth (afsm_kernel.cpp,
/// influenceFlagsBody), 0 elsewhere and beyond n. (For the test that every path
/// flags the same receivers.)
void influenceBits(SimdPath path, const Receiver* rc, std::size_t n, const float (&box)[7], std::uint64_t* words);
/// onLightSide(T, &o, 1) and outsideLightPyramid(T, o, S) of n <= 16 receivers `os`,
/// as testTiles makes them for a batch of pairs on `path`: out[j] = {plane, pyramid}
/// (1 or 0). (For the test that every path gives those functions' answers.)
void batchCulls(const TriLS& T, const SampleTable& S, SimdPath path, const glm::dvec3* os, int n,
                std::int32_t (*out)[2]);
/// Tests every (binned triangle, receiver in its region) pair, one task per tile;
/// the masks of the grid's receivers (`wordsPerMask` words each, in the grid's
/// receiver order: entry e of grid.cells owns masks[e * wordsPerMask, ...)) are ORed
/// in place. With `testsPerPixel`, the pair tests of each receiver are counted there
/// (by pixel; each receiver belongs to one tile, so one task writes each count).
/// The receivers' ray origins are made per tile (receiverOrigin, from `view` and
/// `frame`), into a per-worker buffer of at most grid.largestTile entries.
void testTiles(const std::vector<TriLS>& tris, const ReceiverGrid& grid, const OrderedBins<std::uint32_t>& bins,
               const ViewSampleBuffer& view, const LightFrame& frame, const SampleTable& S, TestKind kind, double wx,
               double wy, std::span<std::uint64_t> masks, int wordsPerMask, PairCounts& counts,
               std::vector<float>* testsPerPixel = nullptr);

}  // namespace penumbra::afsm
