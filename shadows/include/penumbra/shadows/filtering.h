// Shared machinery of the filtered shadow-map family (pcf, pcss, vsm, esm, csm):
// receiver lookup with receiver-plane depth, the light's depth range, separable
// prefilters, summed-area tables and bilinear sampling. All functions are pure;
// the map builders parallelise over rows, bands of rows or columns only, with each
// output value computed sequentially, so results do not depend on the thread count.
//
// Conventions (see raster/light_map.h): texel (i, j) has its centre at
// (i + 0.5, j + 0.5) in texel space; lsDepth is linear depth along the light's
// forward axis; empty texels hold +inf and never occlude.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/core/parallel.h"
#include "penumbra/raster/light_map.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/shadows/algorithm.h"

namespace penumbra {

/// Depth bias in texel footprints, as in hard.h:
///   bias = texelWorldSize(z) * (constant + slope * min(tan(theta), maxSlope)).
struct DepthBias {
  double constant = 0.5;  // texel footprints
  double slope = 1.0;     // texel footprints per unit tan(theta)
  double maxSlope = 10.0;
};

/// A receiver projected into the light's map.
struct ReceiverLookup {
  enum class Kind { Outside, BackFacing, Inside } kind = Kind::Outside;
  double sx = 0, sy = 0;      // texel-space position
  double z = 0;               // lsDepth of the receiver
  double gx = 0, gy = 0;      // receiver-plane depth change per texel in x and y (0 when disabled)
  double texelWorld = 0;      // world size of one texel at depth z
  double bias = 0;            // DepthBias evaluated at this receiver (scene units)

  double base = 0;             // z - bias + gx (0.5 - sx) + gy (0.5 - sy), see compareDepth

  /// Receiver depth (bias applied) to compare against texel (tx, ty): the receiver's
  /// tangent plane evaluated at the texel centre (Isidoro 2006, receiver plane depth bias).
  [[nodiscard]] double compareDepth(int tx, int ty) const { return base + gx * tx + gy * ty; }
  /// Smallest and largest compareDepth over the texel rectangle [x0, x1] x [y0, y1].
  [[nodiscard]] double minCompare(int x0, int y0, int x1, int y1) const {
    return base + std::min(gx * x0, gx * x1) + std::min(gy * y0, gy * y1);
  }
  [[nodiscard]] double maxCompare(int x0, int y0, int x1, int y1) const {
    return base + std::max(gx * x0, gx * x1) + std::max(gy * y0, gy * y1);
  }
};

/// floor() for the texel loops, without a libm call (baseline x86-64 has no SSE4.1
/// round instruction). v is clamped to +-2^30 first: search regions of receivers
/// next to a tiny near plane can exceed int, and callers clamp to the map anyway.
/// NaN becomes -2^30 (std::clamp would let it through to an undefined conversion).
inline int fastFloor(double v) {
  constexpr double kLimit = 1073741824.0;
  if (!(v >= -kLimit)) v = -kLimit;  // also NaN
  if (v > kLimit) v = kLimit;
  const int i = static_cast<int>(v);
  return i - (v < static_cast<double>(i) ? 1 : 0);
}

/// Projects a view sample. Back-facing means the geometric normal faces away from
/// the light's centre, or for a directional light its direction (V = 0 by
/// convention); Outside means the receiver is outside the map's depth range or image
/// (V = 1). Any view kind works; General (warped) views take the receiver plane's
/// depth along the texel rays one texel away. With receiverPlane, gx/gy are the
/// exact depth changes of the receiver's tangent plane one texel away, clamped to
/// maxSlope texel footprints.
ReceiverLookup lookupReceiver(const ViewSample& s, const LightCentre& light, const RasterView& lightView,
                              const DepthBias& bias, bool receiverPlane);

/// Finite depth range of a light map: [nearest, farthest] non-empty texel, widened
/// to at least 0.1% of the depth (a map of one flat receiver has no range).
struct DepthRange {
  double minDepth = 0.0, maxDepth = 1.0;
  [[nodiscard]] double normalize(double z) const {
    const double r = maxDepth - minDepth;
    return r > 0.0 ? (z - minDepth) / r : 0.0;
  }
};
DepthRange depthRange(const LightDepthMap& map);

/// A multi-channel float image, row-major, channels interleaved.
struct MapImage {
  int width = 0, height = 0, channels = 1;
  std::vector<float> data;
  /// Sets the size; contents are unspecified (callers overwrite every value). Storage
  /// is kept across calls, so per-frame rebuilds do not allocate (or page-fault).
  void resize(int w, int h, int c) {
    width = w;
    height = h;
    channels = c;
    data.resize(static_cast<std::size_t>(w) * h * c);
  }
  [[nodiscard]] const float* at(int x, int y) const {
    return data.data() + (static_cast<std::size_t>(y) * width + x) * channels;
  }
  float* at(int x, int y) { return data.data() + (static_cast<std::size_t>(y) * width + x) * channels; }
};

enum class PrefilterKind { Box, Gaussian };

/// A payload produced row by row (moments, exponentials, Fourier terms of a depth
/// map), so that prefilterRows can filter each band of rows while it is in cache
/// instead of writing the unfiltered image out and reading it back.
class PayloadRows {
 public:
  virtual ~PayloadRows() = default;
  [[nodiscard]] virtual int width() const = 0;
  [[nodiscard]] virtual int height() const = 0;
  [[nodiscard]] virtual int channels() const = 0;
  /// Floats of scratch that row() may use, owned by the caller: zeroed before a
  /// worker's first row of each band of rows, then kept between that band's calls
  /// (which ask for rows in increasing order), so a source may cache in it.
  [[nodiscard]] virtual std::size_t scratchFloats() const { return 0; }
  /// Writes row y (width() * channels() floats, channels interleaved). Its values
  /// are a pure function of y: it may be called more than once per row, from any
  /// thread.
  virtual void row(int y, float* out, std::span<float> scratch) const = 0;
};

/// Buffers the prefilter keeps across frames, so per-frame rebuilds neither allocate
/// nor page-fault: the input copy of an in-place filter (or the running sum's
/// intermediate pass) and each worker's band rows.
struct PrefilterScratch {
  MapImage image;
  PerThread<std::vector<float>> rows;
};

/// Separable prefilter of every channel with a kernel `taps` texels wide (odd,
/// >= 1), edges clamped. Box: equal weights 1/taps. Gaussian: weights
/// exp(-i^2 / (2 s^2)), s = taps / 4, normalised; the same support as the box.
///
/// Each output is a direct weighted sum in float, w_0 x_0 + w_1 x_1 + ... left to
/// right with every product and sum rounded (no contraction), first along rows, then
/// along columns: it depends only on its own window, so neither the thread count nor
/// the band split nor the SIMD path (core/simd.h) changes a bit. Box kernels wider
/// than kPrefilterDirectMaxTaps keep a running sum in double instead (O(1) per texel)
/// when `runningSum` is true. A running sum cancels catastrophically when the values
/// span many orders of magnitude: after a 1 has passed through a window of 1e-35s the
/// sum holds rounding residue, not their total. ESM's exp(c (z - 1)) maps are such
/// values, so ESM passes runningSum = false; moments and Fourier coefficients in
/// [-1, 1] may keep it. The float sums do not preserve a constant exactly (an
/// 11-tap box of 1s gives 1.00000024: the float weight 1/11 is rounded), an error of
/// a few 1e-7 against float payloads' own 6e-8 — below VSM's min_variance default of
/// 1e-5, not below min_variance = 0.
/// prefilter() filters in place through scratch.image, whose buffer it swaps with
/// image.data: pointers into image.data do not survive the call.
inline constexpr int kPrefilterDirectMaxTaps = 15;
void prefilter(MapImage& image, int taps, PrefilterKind kind, PrefilterScratch& scratch, bool runningSum = true);
/// The same filter over the rows `source` produces, written to `out` (resized to the
/// source's size). Works on bands of rows held in the workers' scratch rows. The
/// source must not read `out` (bands are written while others are still made).
void prefilterRows(const PayloadRows& source, int taps, PrefilterKind kind, MapImage& out, PrefilterScratch& scratch,
                   bool runningSum = true);

/// The same filter applied to values stored as logarithms: each output is
/// log(sum_i w_i exp(L_i)), evaluated as m + log(sum_i w_i exp(L_i - m)) with m the
/// window maximum, so exponentials of any size never overflow (ESM).
void prefilterLogSpace(MapImage& image, int taps, PrefilterKind kind, MapImage& scratch);

/// Bilinear sample of all channels at texel-space (sx, sy), edges clamped.
void sampleBilinear(const MapImage& image, double sx, double sy, float* out);
/// Bilinear interpolation of exp(L) for a one-channel log-space image, returned as a
/// logarithm (log-sum-exp over the four texels).
double sampleBilinearLog(const MapImage& image, double sx, double sy);

/// Bilinear texel positions and weights around texel-space (sx, sy), unclamped.
struct BilinearTaps {
  int x0, y0;        // top-left texel of the 2x2 footprint
  double wx, wy;     // weight of the +1 texel in x and in y
};
inline BilinearTaps bilinearTaps(double sx, double sy) {
  const double fx = sx - 0.5, fy = sy - 0.5;
  const int x0 = fastFloor(fx), y0 = fastFloor(fy);
  return {x0, y0, fx - x0, fy - y0};
}

/// Min-max depth pyramid of a light map (Guennebaud et al. 2006; Dmitriev & Uralsky
/// 2007 use one to accelerate PCSS): level 0 is the map, level l + 1 holds the min and
/// max of 2 x 2 blocks of level l. Empty texels are +inf in both. A query returns the
/// min and max over a superset of the rectangle (the at most 2 x 2 blocks of the
/// finest level at which it touches no more), which is what exact early-outs need.
class MinMaxPyramid {
 public:
  void build(const LightDepthMap& map);
  /// min/max over blocks covering texels [x0, x1] x [y0, y1] (inclusive, inside the map).
  void query(int x0, int y0, int x1, int y1, float& minDepth, float& maxDepth) const {
    query(blocks(x0, y0, x1, y1), minDepth, maxDepth);
  }
  /// The blocks a query of a rectangle reads: blocks [x0, x1] x [y0, y1] of `level`,
  /// the finest level at which the rectangle touches at most 2 x 2 of them. Two
  /// rectangles with equal Blocks have equal query results.
  struct Blocks {
    int level = 0, x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    bool operator==(const Blocks&) const = default;
  };
  [[nodiscard]] Blocks blocks(int x0, int y0, int x1, int y1) const {
    // The finest level at which the rectangle touches at most 2 x 2 blocks. With
    // n = x1 - x0 (the rectangle is n + 1 texels wide), two blocks at level L need
    // 2^(L + 1) > n, so the search starts at bit_width(n) - 1, not at 0.
    const int top = static_cast<int>(levels_.size()) - 1;
    const auto span = static_cast<unsigned>(std::max(x1 - x0, y1 - y0));
    int L = std::min(span > 1 ? static_cast<int>(std::bit_width(span)) - 1 : 0, top);
    while (L < top && (((x1 >> L) - (x0 >> L)) > 1 || ((y1 >> L) - (y0 >> L)) > 1)) ++L;
    return {L, x0 >> L, y0 >> L, x1 >> L, y1 >> L};
  }
  void query(const Blocks& b, float& minDepth, float& maxDepth) const {
    const Level& l = levels_[static_cast<std::size_t>(b.level)];
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    for (int y = b.y0; y <= b.y1; ++y)
      for (int x = b.x0; x <= b.x1; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * l.width + x;
        lo = std::min(lo, l.lo[i]);
        hi = std::max(hi, l.hi[i]);
      }
    minDepth = lo;
    maxDepth = hi;
  }
  [[nodiscard]] bool empty() const { return levels_.empty(); }
  /// Number of levels (0 when not built); level 0 is the map.
  [[nodiscard]] int levelCount() const { return static_cast<int>(levels_.size()); }
  /// Row `y` of level `level`'s minima: texel x of it is the min over texels
  /// [x 2^level, (x + 1) 2^level) x [y 2^level, (y + 1) 2^level) of the map (clamped
  /// to the map). For level >= 1 it is never NaN (min ignores NaN texels: NaN compares
  /// false), so a texel's depth is either NaN or at least its block's minimum.
  [[nodiscard]] const float* minRow(int level, int y) const {
    const Level& l = levels_[static_cast<std::size_t>(level)];
    return l.lo + static_cast<std::size_t>(y) * l.width;
  }
  /// Row `y` of level `level`'s maxima, as minRow (NaN texels ignored the same way).
  [[nodiscard]] const float* maxRow(int level, int y) const {
    const Level& l = levels_[static_cast<std::size_t>(level)];
    return l.hi + static_cast<std::size_t>(y) * l.width;
  }

 private:
  struct Level {
    int width, height;
    const float* lo;  // level 0 points into the light map itself; others into storage
    const float* hi;
  };
  std::vector<Level> levels_;
  std::vector<std::vector<float>> storage_;
};

/// Summed-area table of one or more channels in double precision (Crow 1984;
/// Lauritzen 2007 uses it for variable-size VSM filtering). Doubles keep box sums of
/// 2048^2 maps exact to ~1e-12 without offset-and-scale tricks.
class SummedAreaTable {
 public:
  void build(const MapImage& image);
  /// Same, with every value transformed by fn(value) in double first (e.g. exp).
  template <typename Fn>
  void build(const MapImage& image, Fn&& fn);
  /// The table of the image `source` produces, without storing the image (each row
  /// is made in a worker's scratch and summed at once); the same values as build()
  /// of that image.
  void build(const PayloadRows& source);
  /// Mean of every channel over the axis-aligned box [x0, x1] x [y0, y1] in texel
  /// space (continuous coordinates, edges at texel borders), clamped to the map.
  /// Fractional edges use bilinear interpolation of the table, so the box grows
  /// smoothly (no popping when the kernel size changes by a fraction of a texel).
  void boxMean(double x0, double y0, double x1, double y1, double* out) const;
  [[nodiscard]] int channels() const { return channels_; }

 private:
  int width_ = 0, height_ = 0, channels_ = 0;
  std::vector<double> table_;  // (width+1) x (height+1) x channels; row/column 0 are zero
  [[nodiscard]] double tableAt(int x, int y, int c) const {
    return table_[(static_cast<std::size_t>(y) * (width_ + 1) + x) * channels_ + c];
  }
  /// Sum over [0, x) x [0, y) for continuous x, y (bilinear in the table).
  void integral(double x, double y, double* out) const;
  /// Adds each row of the table to the next (row sums done): the column prefix sums.
  void columnSums();
  double& cell(int x, int y, int c) { return table_[(static_cast<std::size_t>(y) * (width_ + 1) + x) * channels_ + c]; }
  /// Table row y + 1 before the column sums: per channel, the sequential sums of
  /// value(x, c) along image row y (one owner per row, so rows may run in parallel).
  template <typename Value>
  void sumRow(int y, Value&& value) {
    for (int c = 0; c < channels_; ++c) {
      cell(0, y + 1, c) = 0.0;
      double acc = 0.0;
      for (int x = 0; x < width_; ++x) {
        acc += value(x, c);
        cell(x + 1, y + 1, c) = acc;
      }
    }
  }
};

template <typename Fn>
void SummedAreaTable::build(const MapImage& img, Fn&& fn) {
  width_ = img.width;
  height_ = img.height;
  channels_ = img.channels;
  table_.resize(static_cast<std::size_t>(width_ + 1) * (height_ + 1) * channels_);
  for (int x = 0; x <= width_; ++x)
    for (int c = 0; c < channels_; ++c) cell(x, 0, c) = 0.0;
  // Each row's values through fn, summed along the row: one sequential sum per row
  // and channel, rows in parallel.
  parallelForRange(0, static_cast<std::size_t>(height_), 1, [&](std::size_t rowsLo, std::size_t rowsHi) {
    for (int y = static_cast<int>(rowsLo); y != static_cast<int>(rowsHi); ++y)
      sumRow(y, [&](int x, int c) { return fn(static_cast<double>(img.at(x, y)[c])); });
  });
  columnSums();
}

/// Summed-area table of one channel of values in [0, 1], held exactly: every value
/// is rounded once to a 192-bit fixed-point integer with 160 fractional bits, and
/// the table's sums and box differences are integer arithmetic, so a box sum is
/// exact whatever the rest of the map holds. A double table cannot do this for
/// values spanning many orders of magnitude: its prefix sums grow to the map's
/// total (~1e6 for a map of 1s), so the box of e^-80 = 1.8e-35 values in front of a
/// lit surface comes out as rounding residue of ~1e-10, or as 0 or a negative
/// number, and ESM's V = exp(c (mu - z)) becomes 0 or garbage. ESM's exp(c (z - 1))
/// payload is such a map (esm and pcss's esm filter with sat=true use this table).
/// Resolution: values are multiples of 2^-160 = 6.8e-49, so exp(c (z - 1)) keeps
/// at least 45 significant bits for c <= 80 (the largest exponent those allow).
/// Maps up to 2^28 texels (16384^2) cannot overflow (2^28 x 2^160 < 2^192).
/// 24 bytes per table entry.
class ExactSummedAreaTable {
 public:
  struct Fixed {  // little-endian 64-bit words
    std::uint64_t w[3] = {0, 0, 0};
  };
  /// The table of fn(image value) for a one-channel image; fn must return [0, 1].
  template <typename Fn>
  void build(const MapImage& image, Fn&& fn);
  /// Mean over [x0, x1] x [y0, y1] exactly as SummedAreaTable::boxMean defines it
  /// (continuous texel coordinates, clamped to the map, fractional edges weighted
  /// by coverage), to double precision relative to the box's own sum.
  [[nodiscard]] double boxMean(double x0, double y0, double x1, double y1) const;
  /// The fixed-point value of v in [0, 1] (round half up), for tests.
  static Fixed toFixed(double v);
  static double toDouble(const Fixed& f);

 private:
  int width_ = 0, height_ = 0;
  std::vector<Fixed> table_;  // (width+1) x (height+1); row and column 0 are zero
  [[nodiscard]] const Fixed& at(int x, int y) const { return table_[static_cast<std::size_t>(y) * (width_ + 1) + x]; }
  Fixed& at(int x, int y) { return table_[static_cast<std::size_t>(y) * (width_ + 1) + x]; }
  void prefixSums();
};

template <typename Fn>
void ExactSummedAreaTable::build(const MapImage& img, Fn&& fn) {
  PENUMBRA_CHECK(img.channels == 1, "exact summed-area tables are single-channel, got ", img.channels);
  width_ = img.width;
  height_ = img.height;
  table_.assign(static_cast<std::size_t>(width_ + 1) * (height_ + 1), Fixed{});
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) at(x + 1, y + 1) = toFixed(fn(static_cast<double>(*img.at(x, y))));
  prefixSums();
}

/// The per-pixel visibility loop over the view samples: background -> 1, otherwise
/// fn(sample, pixel index) (a double, stored as float). forEachReceiver below and the
/// methods that pick a map per pixel (one filtered map, cascades, adaptive pages) run on it.
template <typename Fn>
void forEachCoveredSample(const ShadowInputs& in, std::span<float> vis, Fn&& fn) {
  forEachRow(
      in.view, vis,
      [&](int y, std::span<float> row) {
        for (int x = 0; x < in.view.width; ++x) {
          const std::size_t p = static_cast<std::size_t>(y) * in.view.width + x;
          const ViewSample& s = in.view.samples[p];
          row[x] = s.covered() ? static_cast<float>(fn(s, p)) : 1.0f;
        }
      },
      in.progress);
}

/// Per-pixel visibility loop shared by the filtered algorithms: background -> 1,
/// back-facing -> 0, outside the map -> 1, otherwise fn(lookup, pixel index).
template <typename Fn>
void forEachReceiver(const ShadowInputs& in, std::span<float> vis, const DepthBias& bias, bool receiverPlane, Fn&& fn) {
  const LightCentre light = in.light.centre();
  forEachCoveredSample(in, vis, [&](const ViewSample& s, std::size_t p) -> double {
    const ReceiverLookup r = lookupReceiver(s, light, in.map().view, bias, receiverPlane);
    if (r.kind == ReceiverLookup::Kind::BackFacing) return 0.0;
    if (r.kind == ReceiverLookup::Kind::Outside) return 1.0;
    return static_cast<double>(fn(r, p));
  });
}

}  // namespace penumbra
