// Metrics against values computed by hand on small synthetic buffers.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "penumbra/eval/metrics.h"

namespace penumbra {
namespace {

TEST(Metrics, HandComputedRegionsLeakAndDarkening) {
  // 4x2 image, 7 covered pixels (pixel 7 is background and must be ignored).
  //   ref: 0 (umbra), 0.01 (umbra), 0.5, 0.5 (penumbra), 1, 1, 0.99 (lit), bg
  //   v:   0.2, 0.01, 0.3, 0.65, 1, 0.8, 0.99, 123
  const std::vector<float> ref = {0.0f, 0.01f, 0.5f, 0.5f, 1.0f, 1.0f, 0.99f, 0.0f};
  const std::vector<float> v = {0.2f, 0.01f, 0.3f, 0.65f, 1.0f, 0.8f, 0.99f, 123.0f};
  const std::vector<std::uint8_t> cov = {1, 1, 1, 1, 1, 1, 1, 0};
  const VisibilityMetrics m = computeMetrics(v, ref, cov, 4, 2);
  // Errors e = v - ref: +0.2, 0, -0.2, +0.15, 0, -0.2, 0.
  EXPECT_EQ(m.covered, 7u);
  EXPECT_NEAR(m.all.mae, (0.2 + 0.2 + 0.15 + 0.2) / 7.0, 1e-6);
  EXPECT_NEAR(m.all.rmse, std::sqrt((0.04 + 0.04 + 0.0225 + 0.04) / 7.0), 1e-6);
  EXPECT_NEAR(m.all.maxAbs, 0.2, 1e-6);
  EXPECT_EQ(m.umbra.pixels, 2u);
  EXPECT_NEAR(m.umbra.mae, 0.1, 1e-6);
  EXPECT_EQ(m.penumbra.pixels, 2u);
  EXPECT_NEAR(m.penumbra.mae, 0.175, 1e-6);
  EXPECT_NEAR(m.penumbra.maxAbs, 0.2, 1e-6);
  EXPECT_EQ(m.lit.pixels, 3u);
  EXPECT_NEAR(m.lit.mae, 0.2 / 3.0, 1e-6);
  // Leak: v - ref > 0.1 at pixels 0 and 3; over-darkening at pixels 2 and 5.
  EXPECT_NEAR(m.lightLeak, 2.0 / 7.0, 1e-9);
  EXPECT_NEAR(m.overDarkening, 2.0 / 7.0, 1e-9);
  // p99 of |e| over 7 pixels: ceil(0.99 * 7) = 7 values at or below it, the largest.
  EXPECT_FLOAT_EQ(m.all.p99Abs, 0.2f);
}

TEST(Metrics, P99IsTheExactOrderStatistic) {
  // 200 covered pixels with |e| = k / 1000 for k = 1..200 in a scrambled order (and
  // alternating sign): 99% of 200 is 198 pixels, so p99 is the 198th smallest, 0.198,
  // and not the 199th (0.199) nor a histogram bin's edge.
  const int w = 20, h = 10;
  std::vector<float> ref(200, 0.5f), v(200);
  for (int i = 0; i < 200; ++i) {
    const int k = (i * 7) % 200 + 1;  // 7 is coprime to 200: a permutation of 1..200
    v[static_cast<std::size_t>(i)] = 0.5f + (i % 2 ? 1.0f : -1.0f) * static_cast<float>(k) / 1000.0f;
  }
  const std::vector<std::uint8_t> cov(200, 1);
  const VisibilityMetrics m = computeMetrics(v, ref, cov, w, h);
  EXPECT_NEAR(m.penumbra.p99Abs, 0.198, 1e-6);
  EXPECT_NEAR(m.all.p99Abs, 0.198, 1e-6);
  EXPECT_NEAR(m.all.maxAbs, 0.200, 1e-6);
  EXPECT_NEAR(m.all.mae, 0.1005, 1e-6);  // (1 + ... + 200) / 200 / 1000
  // With one pixel, p99 is that pixel's |e|.
  const std::vector<float> r1 = {0.5f}, v1 = {0.25f};
  const std::vector<std::uint8_t> c1 = {1};
  EXPECT_FLOAT_EQ(computeMetrics(v1, r1, c1, 1, 1).all.p99Abs, 0.25f);
}

TEST(Metrics, RegionMaskRestrictsEveryStatisticToTheRegion) {
  // The same 4x2 buffers; the region is pixels 2, 3 and 7 (7 is background, so the
  // region holds two covered pixels, both penumbra, with errors -0.2 and +0.15).
  const std::vector<float> ref = {0.0f, 0.01f, 0.5f, 0.5f, 1.0f, 1.0f, 0.99f, 0.0f};
  const std::vector<float> v = {0.2f, 0.01f, 0.3f, 0.65f, 1.0f, 0.8f, 0.99f, 123.0f};
  const std::vector<std::uint8_t> cov = {1, 1, 1, 1, 1, 1, 1, 0}, region = {0, 0, 1, 1, 0, 0, 0, 1};
  const std::vector<std::uint8_t> mask = regionMask(cov, region);
  EXPECT_EQ(mask, (std::vector<std::uint8_t>{0, 0, 1, 1, 0, 0, 0, 0}));
  const VisibilityMetrics m = computeMetrics(v, ref, mask, 4, 2);
  EXPECT_EQ(m.covered, 2u);
  EXPECT_NEAR(m.all.mae, (0.2 + 0.15) / 2.0, 1e-6);
  EXPECT_NEAR(m.all.rmse, std::sqrt((0.04 + 0.0225) / 2.0), 1e-6);
  EXPECT_EQ(m.penumbra.pixels, 2u);
  EXPECT_EQ(m.umbra.pixels + m.lit.pixels, 0u);
  EXPECT_NEAR(m.lightLeak, 0.5, 1e-9);
  EXPECT_NEAR(m.overDarkening, 0.5, 1e-9);
  const auto cols = metricColumns(m, "receiver_");
  EXPECT_EQ(cols.front().first, "receiver_rmse");
  EXPECT_EQ(cols.back().first, "receiver_over_darkening");
  EXPECT_EQ(cols.size(), metricColumns(m).size());
}

TEST(Metrics, PerfectMatchIsZeroEverywhere) {
  const std::vector<float> ref = {0.0f, 0.3f, 1.0f, 0.7f};
  const std::vector<std::uint8_t> cov = {1, 1, 1, 1};
  const VisibilityMetrics m = computeMetrics(ref, ref, cov, 2, 2);
  EXPECT_EQ(m.all.rmse, 0.0);
  EXPECT_EQ(m.all.maxAbs, 0.0);
  EXPECT_EQ(m.all.p99Abs, 0.0);
  EXPECT_EQ(m.lightLeak, 0.0);
}

TEST(Metrics, TemporalInstabilityMeasuresChangeThatTheReferenceDoesNotHave) {
  // The reference is static; the algorithm flickers by 0.1 at two of four pixels.
  const std::vector<float> ref = {0.5f, 0.5f, 1.0f, 0.0f};
  const std::vector<float> v0 = {0.5f, 0.5f, 1.0f, 0.0f}, v1 = {0.6f, 0.5f, 0.9f, 0.0f};
  const std::vector<std::uint8_t> cov = {1, 1, 1, 1};
  EXPECT_NEAR(temporalInstability(v1, v0, ref, ref, cov, cov, 2, 2), 0.2 / 4.0, 1e-7);
  // If the reference moves the same way, the change is correct and costs nothing.
  EXPECT_NEAR(temporalInstability(v1, v0, v1, v0, cov, cov, 2, 2), 0.0, 1e-9);
}

}  // namespace
}  // namespace penumbra

#include "penumbra/eval/aliasing.h"

namespace penumbra {
namespace {

TEST(Aliasing, HandCountedMismatchAndFootprints) {
  // 4 x 2: pixel 7 is background. exact: lit, lit, shadow, shadow, lit, shadow, lit.
  //   v:  lit (ok), shadow (over-dark), shadow (ok), lit (leak), lit (ok), 0.4 (ok),
  //       0.5 (ok: V >= 1/2 is lit).
  const std::vector<float> exact = {1, 1, 0, 0, 1, 0, 1, 0};
  const std::vector<float> v = {1, 0, 0, 1, 1, 0.4f, 0.5f, 0};
  const std::vector<std::uint8_t> cov = {1, 1, 1, 1, 1, 1, 1, 0};
  // Footprints: 6 pixels decided by a map, one (pixel 6) by none; log2 = -3, -1, 0.25,
  // 1.25, 3, inf (-> the top bin, 256).
  const std::vector<float> fp = {0.125f, 0.5f, std::exp2(0.25f), std::exp2(1.25f), 8.0f,
                                 std::numeric_limits<float>::infinity(), 0.0f, 5.0f};
  const AliasingMetrics m = computeAliasing(v, exact, cov, fp, 4, 2);
  EXPECT_EQ(m.covered, 7u);
  EXPECT_DOUBLE_EQ(m.overDarkening, 1.0 / 7.0);
  EXPECT_DOUBLE_EQ(m.leak, 1.0 / 7.0);
  EXPECT_DOUBLE_EQ(m.mismatch, 2.0 / 7.0);
  EXPECT_EQ(m.footprintPixels, 6u);
  EXPECT_DOUBLE_EQ(m.undersampled, 4.0 / 6.0);  // 2^0.25, 2^1.25, 8, inf
  // Median of {-3, -1, 0.25, 1.25, 3, 8} (log2): the 3rd value's 1/100-octave bin.
  EXPECT_NEAR(std::log2(m.footprintMedian), 0.25, 0.01);
  EXPECT_NEAR(std::log2(m.footprintP90), 8.0, 0.01);  // 0.9 * 6 = 5.4: the 6th value
  ASSERT_EQ(m.histogram.counts.size(), 32u);
  // Half-octave bins from log2 = -8: -3 -> bin 10, -1 -> 14, 0.25 -> 16, 1.25 -> 18,
  // 3 -> 22, 8 -> 31 (the top edge counts into the last bin).
  std::vector<std::uint64_t> expected(32, 0);
  for (int b : {10, 14, 16, 18, 22, 31}) expected[b] = 1;
  EXPECT_EQ(m.histogram.counts, expected);
  EXPECT_DOUBLE_EQ(FootprintHistogram::binLow(16), 1.0);
  EXPECT_DOUBLE_EQ(FootprintHistogram::binHigh(16), std::sqrt(2.0));
  // Without footprints only the mismatch is computed.
  const AliasingMetrics n = computeAliasing(v, exact, cov, {}, 4, 2);
  EXPECT_EQ(n.footprintPixels, 0u);
  EXPECT_TRUE(n.histogram.counts.empty());
}

}  // namespace
}  // namespace penumbra
