// Aliasing metrics of a hard shadow against the exact hard shadow (docs/metrics.md).
//
// The exact answer is `afsm` with one light sample (alias-free shadow maps: every
// view sample tested against the triangles themselves), or equally the 1-ray Embree
// reference: both give the visibility of the light's centre (for a sun, of its central
// direction) at each pixel. A shadow map's error against it is aliasing and bias:
//  * mismatch: the fraction of covered pixels whose binary visibility, V >= 1/2, differs
//    from the exact one's;
//  * split by sign: over-darkening (V < 1/2 where the exact answer is lit: acne, false
//    or widened shadow) and leak (V >= 1/2 where it is shadowed: peter-panning,
//    missing or narrowed shadow); the two add up to the mismatch;
//  * the texel footprint (raster/footprint.h): per pixel the side, in pixels, of the
//    screen square with the area of one texel of the map that decides it. Statistics
//    over the pixels some map decides: median, 90th percentile, the fraction above one
//    pixel (undersampled), and a histogram of log2(footprint) in half-octave bins from
//    1/256 to 256 pixels (values beyond fall into the end bins).
// Counts come from OpenImageIO's ImageBufAlgo (compare, histogram) on one thread, so
// results are identical from run to run; percentiles resolve 1/100 octave.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace penumbra {

struct FootprintHistogram {
  static constexpr double kLog2Min = -8.0, kLog2Max = 8.0;  // 1/256 .. 256 pixels
  static constexpr int kBins = 32;                          // half-octave bins
  std::vector<std::uint64_t> counts;                        // kBins entries (empty: no footprint given)
  /// Lower and upper edge of bin b, in pixels.
  [[nodiscard]] static double binLow(int b) { return std::exp2(kLog2Min + (kLog2Max - kLog2Min) * b / kBins); }
  [[nodiscard]] static double binHigh(int b) { return binLow(b + 1); }
};

struct AliasingMetrics {
  std::uint64_t covered = 0;
  double mismatch = 0.0, overDarkening = 0.0, leak = 0.0;  // fractions of covered pixels
  std::uint64_t footprintPixels = 0;                       // pixels decided by a map (footprint > 0)
  double footprintMedian = 0.0, footprintP90 = 0.0;        // pixels per texel side
  double undersampled = 0.0;                               // fraction of footprintPixels with footprint > 1
  FootprintHistogram histogram;
};

/// `v` and `exact` are visibility buffers, `covered[i]` nonzero for pixels with a
/// surface, `footprint` per pixel (0 where no map decides it; may be empty: no
/// footprint statistics). All spans hold width * height values.
AliasingMetrics computeAliasing(std::span<const float> v, std::span<const float> exact,
                                std::span<const std::uint8_t> covered, std::span<const float> footprint, int width,
                                int height);

/// Column names and values, in a fixed order (metrics.csv): mismatch, mismatch_over_dark,
/// mismatch_leak, texel_px_median, texel_px_p90, texel_undersampled.
std::vector<std::pair<std::string, double>> aliasingColumns(const AliasingMetrics& m);

}  // namespace penumbra
