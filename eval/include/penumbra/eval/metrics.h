// Accuracy metrics of a visibility buffer against a reference (docs/metrics.md).
//
// All statistics are over *covered* pixels (pixels with a surface), per light:
//  * RMSE, MAE, max |e| and the 99th percentile of |e|, with e = V - V_ref;
//  * the same, split by the reference's region: umbra (V_ref <= 0.02), lit
//    (V_ref >= 0.98) and penumbra (in between);
//  * light leak: the fraction of covered pixels with V - V_ref > 0.1;
//  * over-darkening: the fraction with V_ref - V > 0.1 (shadow acne lands here);
//  * temporal instability (animations): the mean over pixels covered in both
//    frames of |(V_t - V_{t-1}) - (V_ref,t - V_ref,t-1)|.
// The moments (sums of |e| and e^2, the maximum) come from OpenImageIO's
// computePixelStats over one image that packs every region's |e| as a channel,
// run single-threaded so that results are bit-identical from run to run; e is
// computed in float, the sums in double. The 99th percentile is the exact order
// statistic: the smallest |e| with at least 99% of the region's pixels at or below it.
//
// Regions: every statistic can be restricted to a region of the image, a named
// pixel mask (RegionMask, e.g. "receiver": the pixels on the scene's receiver
// planes). Passing regionMask(covered, region) as `covered` restricts computeMetrics
// and temporalInstability to it; metricColumns(m, "receiver_") names the columns.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace penumbra {

struct ErrorStats {
  double rmse = 0.0, mae = 0.0, maxAbs = 0.0, p99Abs = 0.0;
  std::uint64_t pixels = 0;  // pixels in the region
};

struct MetricThresholds {
  float umbra = 0.02f;        // V_ref <= this is umbra
  float lit = 0.98f;          // V_ref >= this is lit
  float leak = 0.1f;          // V - V_ref > this is a light leak
  float overDarkening = 0.1f; // V_ref - V > this is over-darkening
};

struct VisibilityMetrics {
  ErrorStats all, umbra, lit, penumbra;
  double lightLeak = 0.0;      // fraction of covered pixels
  double overDarkening = 0.0;  // fraction of covered pixels
  std::uint64_t covered = 0;
};

/// `covered[i]` is nonzero for pixels with a surface. All spans hold width*height values.
VisibilityMetrics computeMetrics(std::span<const float> v, std::span<const float> ref,
                                 std::span<const std::uint8_t> covered, int width, int height,
                                 const MetricThresholds& t = {});

/// Temporal instability between consecutive frames (see above); 0 if no pixel is
/// covered in both.
double temporalInstability(std::span<const float> v, std::span<const float> vPrev, std::span<const float> ref,
                           std::span<const float> refPrev, std::span<const std::uint8_t> covered,
                           std::span<const std::uint8_t> coveredPrev, int width, int height);

/// Column names and values of one metrics row, in a fixed order (metrics.csv), each
/// name prefixed by `prefix` (a region's columns: "receiver_rmse", ...).
std::vector<std::pair<std::string, double>> metricColumns(const VisibilityMetrics& m, const std::string& prefix = "");

/// A named region of the image: mask[i] nonzero for the pixels inside it.
struct RegionMask {
  std::string name;
  std::vector<std::uint8_t> mask;
};

/// covered AND region, pixel by pixel (both width*height values): the `covered`
/// argument that restricts a metric to the region.
std::vector<std::uint8_t> regionMask(std::span<const std::uint8_t> covered, std::span<const std::uint8_t> region);

/// The same error statistics as computeMetrics' `all`, over the pixels where
/// `region[i]` is nonzero (e.g. where two occluders' shadows overlap).
ErrorStats regionErrorStats(std::span<const float> v, std::span<const float> ref, std::span<const std::uint8_t> region,
                            int width, int height);

/// Artifacts (the interim report's "smooth edge" criterion, counted): connected
/// regions, with 8-connectivity, of covered pixels with |V - V_ref| > threshold,
/// counting only regions of at least `minPixels` pixels (smaller ones are the
/// reference's own noise at the default sample count).
struct ArtifactCount {
  std::uint64_t regions = 0;        // regions of at least minPixels pixels
  std::uint64_t pixels = 0;         // pixels in those regions
  std::uint64_t largest = 0;        // pixels in the largest region
};
ArtifactCount countArtifacts(std::span<const float> v, std::span<const float> ref, std::span<const std::uint8_t> covered,
                             int width, int height, float threshold = 0.1f, std::uint64_t minPixels = 4);

/// Per-sample agreement of two occlusion-mask sets over the same light samples:
/// the fraction of (covered pixel, sample) pairs whose occlusion bits are equal.
/// Masks are `wordsPerPixel` 64-bit words per pixel, sample i in word i / 64 bit
/// i % 64 (shadows/algorithm.h's SampleMasks); bits beyond `samples` are ignored.
double sampleAgreement(std::span<const std::uint64_t> a, std::span<const std::uint64_t> b,
                       std::span<const std::uint8_t> covered, int samples, int wordsPerPixel);

/// The visibility of the combined image of several lights: per pixel the
/// light-weighted mean V_c = sum_l w_l V_l / sum_l w_l, with w_l the light's
/// unshadowed direct contribution there (render/shading.h, unshadowedLuminance);
/// 1 where no light reaches the pixel. The interim report's "multiple lights"
/// criterion is the error of V_c against the truth's V_c.
std::vector<float> combinedVisibility(std::span<const std::span<const float>> visibility,
                                      std::span<const std::span<const float>> weights);

}  // namespace penumbra
