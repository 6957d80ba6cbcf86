// The map builds of the filtered family (filtering.h's prefilter and depthRange,
// moments.h's payload rows) against their definitions evaluated independently in
// double, and bit for bit across SIMD paths, thread counts and band splits.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "penumbra/core/parallel.h"
#include "penumbra/core/random.h"
#include "penumbra/shadows/filtering.h"
#include "penumbra/shadows/moments.h"
#include "test_support.h"

namespace penumbra {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

MapImage randomImage(int w, int h, int c, std::uint64_t seed) {
  MapImage img;
  img.resize(w, h, c);
  for (std::size_t i = 0; i < img.data.size(); ++i) img.data[i] = 2.0f * uniformFloat(hashCombine(seed, i)) - 1.0f;
  return img;
}

/// A w x h map of depths in [2, 10], every seventh texel empty (+inf).
LightDepthMap randomMap(int w, int h, std::uint64_t seed) {
  LightDepthMap m;
  m.view.width = w;
  m.view.height = h;
  m.window = {0, 0, w, h};
  m.lsDepth.resize(static_cast<std::size_t>(w) * h);
  for (std::size_t i = 0; i < m.lsDepth.size(); ++i)
    m.lsDepth[i] = hashCombine(seed, i) % 7 == 0 ? kInf : 2.0f + 8.0f * uniformFloat(hashCombine(seed + 1, i));
  return m;
}

/// The separable filter written out in double: weights from their definition
/// (box 1 / taps; Gaussian exp(-i^2 / (2 s^2)), s = taps / 4, normalised), rows
/// first, then columns, edges clamped.
std::vector<double> referenceFilter(const MapImage& img, int taps, PrefilterKind kind) {
  const int W = img.width, H = img.height, C = img.channels, r = taps / 2;
  std::vector<double> w(taps);
  double sum = 0.0;
  for (int i = -r; i <= r; ++i) sum += w[i + r] = kind == PrefilterKind::Box ? 1.0 : std::exp(-(i * i) / (2.0 * (taps / 4.0) * (taps / 4.0)));
  for (double& v : w) v /= sum;
  auto at = [&](const std::vector<double>& v, int x, int y, int c) {
    return v[(static_cast<std::size_t>(std::clamp(y, 0, H - 1)) * W + std::clamp(x, 0, W - 1)) * C + c];
  };
  std::vector<double> src(img.data.begin(), img.data.end()), rows(src.size()), out(src.size());
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < C; ++c) {
        double s = 0.0;
        for (int k = -r; k <= r; ++k) s += w[k + r] * at(src, x + k, y, c);
        rows[(static_cast<std::size_t>(y) * W + x) * C + c] = s;
      }
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < C; ++c) {
        double s = 0.0;
        for (int k = -r; k <= r; ++k) s += w[k + r] * at(rows, x, y + k, c);
        out[(static_cast<std::size_t>(y) * W + x) * C + c] = s;
      }
  return out;
}

TEST(MapBuild, PrefilterIsTheSeparableFilterWithClampedEdges) {
  // Odd sizes (rows that are no multiple of a vector), more channels than VSM's two,
  // 150 rows (three bands of 64 rows, or of 4 taps rows for wide kernels: the rows
  // either side of a band edge are made twice), every unrolled width (3, 5, 7), the
  // generic loop (9, 15 and the Gaussian's 17, 31) and the box's running sums beyond
  // 15 taps. Values in [-1, 1] and weights summing to 1: each float pass of `taps`
  // products and sums is within taps * 2^-24 of the exact one, so two passes within
  // (2 taps + 4) 2^-24.
  const MapImage img = randomImage(37, 150, 3, 7);
  for (PrefilterKind kind : {PrefilterKind::Box, PrefilterKind::Gaussian})
    for (int taps : {1, 3, 5, 7, 9, 15, 17, 31}) {
      MapImage got = img;
      PrefilterScratch scratch;
      prefilter(got, taps, kind, scratch);
      const std::vector<double> want = referenceFilter(img, taps, kind);
      const double tol = (2.0 * taps + 4.0) * std::ldexp(1.0, -24);
      double worst = 0.0;
      for (std::size_t i = 0; i < want.size(); ++i) worst = std::max(worst, std::abs(got.data[i] - want[i]));
      EXPECT_LE(worst, tol) << (kind == PrefilterKind::Box ? "box " : "gaussian ") << taps << " taps";
    }
}

TEST(MapBuild, DepthRangeAndMomentsFollowTheirDefinitions) {
  const int W = 23, H = 11;
  const LightDepthMap map = randomMap(W, H, 3);
  double lo = 1e30, hi = -1e30;
  for (float d : map.lsDepth)
    if (std::isfinite(d)) lo = std::min(lo, double(d)), hi = std::max(hi, double(d));
  const DepthRange range = depthRange(map);
  EXPECT_EQ(range.minDepth, lo);
  EXPECT_EQ(range.maxDepth, hi);
  // z_n = (d - min) / (max - min), empty texels 1; the second moment adds a quarter of
  // the squared smaller one-sided differences in x and y (0 at the border). Float
  // evaluation: z_n within 3 ulps of 1, m2 within 1e-6.
  auto zn = [&](int x, int y) {
    const float d = map.depthAt(std::clamp(x, 0, W - 1), std::clamp(y, 0, H - 1));
    return std::isfinite(d) ? (d - lo) / (hi - lo) : 1.0;
  };
  auto smaller = [](double a, double b) { return std::abs(a) < std::abs(b) ? a : b; };
  MapImage moments;
  buildMomentImage(map, range, true, moments);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double z = zn(x, y);
      const double ddx = smaller(z - zn(x - 1, y), zn(x + 1, y) - z), ddy = smaller(z - zn(x, y - 1), zn(x, y + 1) - z);
      ASSERT_NEAR(moments.at(x, y)[0], z, 3 * std::ldexp(1.0, -24)) << x << "," << y;
      ASSERT_NEAR(moments.at(x, y)[1], z * z + 0.25 * (ddx * ddx + ddy * ddy), 1e-6) << x << "," << y;
    }
  // ESM's payload: exp(c (z_n - 1)), relative error a few float ulps (c = 80
  // multiplies z_n's rounding by 80).
  MapImage logs;
  buildExpLogImage(map, range, 80.0, logs);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) ASSERT_NEAR(*logs.at(x, y), 80.0 * (zn(x, y) - 1.0), 80.0 * 3 * std::ldexp(1.0, -24));
}

TEST(MapBuild, LinearExpRowsAreTheExponentialOfTheLogRowsWithinTwoUlp) {
  // ExpRows(linear) takes e^a of the same float argument a = c (z - 1) that
  // ExpRows(log) stores; its exponential (row_kernels.cpp) must agree with the exact
  // one, std::exp in double, to 2 ulp of the float nearest to it, for the arguments
  // of every texel of a random map (a in [-c, 0]), on every SIMD path.
  const LightDepthMap map = randomMap(301, 250, 11);
  const DepthRange range = depthRange(map);
  for (const char* path : test::supportedSimdPaths())
    for (double c : {80.0, 30.0, 1.0}) {
      test::withSimd(path, [&] {
        const ExpRows logRows(map, range, c, false), expRows(map, range, c, true);
        std::vector<float> a(map.width()), e(map.width());
        double worst = 0.0, lowest = 0.0;
        for (int y = 0; y < map.height(); ++y) {
          logRows.row(y, a.data(), {});
          expRows.row(y, e.data(), {});
          for (int x = 0; x < map.width(); ++x) {
            const double want = std::exp(static_cast<double>(a[x]));
            const float nearest = static_cast<float>(want);
            const double ulp = std::nextafter(nearest, std::numeric_limits<float>::infinity()) - nearest;
            worst = std::max(worst, std::abs(e[x] - want) / ulp);
            lowest = std::min(lowest, static_cast<double>(a[x]));
          }
        }
        EXPECT_LE(worst, 2.0) << "ulp, " << path << " c=" << c;
        EXPECT_LE(lowest, -0.99 * c) << "the map's arguments should span [-c, 0]";
        return 0;
      });
    }
}

TEST(MapBuild, EverySimdPathAndThreadCountGivesTheSameBits) {
  // 301 columns: AVX2's 8-wide and SSE2's 4-wide loops both end in a scalar tail;
  // 250 rows: the 64-row bands end in a short one, and the depth range reduces two
  // bands of 64 K texels. Each path and pool size must give the bits of the scalar
  // path on one thread.
  const LightDepthMap map = randomMap(301, 250, 11);
  struct Built {
    DepthRange range;
    MapImage box, gauss, moments, esm;
  };
  auto build = [&](int threads) {
    Built b;
    ThreadPool pool(threads);
    pool.execute([&] {
      b.range = depthRange(map);
      PrefilterScratch scratch;
      prefilterRows(MomentRows(map, b.range, true), 5, PrefilterKind::Box, b.moments, scratch);
      prefilterRows(ExpRows(map, b.range, 80.0, true), 7, PrefilterKind::Box, b.esm, scratch, false);
      b.box = randomImage(301, 250, 3, 5);
      prefilter(b.box, 3, PrefilterKind::Box, scratch);
      b.gauss = randomImage(301, 250, 2, 6);
      prefilter(b.gauss, 11, PrefilterKind::Gaussian, scratch);
    });
    return b;
  };
  auto same = [](const MapImage& a, const MapImage& b) {
    return a.data.size() == b.data.size() && std::memcmp(a.data.data(), b.data.data(), a.data.size() * 4) == 0;
  };
  const Built want = test::withSimd("scalar", [&] { return build(1); });
  for (const char* path : test::supportedSimdPaths())
    for (int threads : {1, 2, 3}) {
      const Built got = test::withSimd(path, [&] { return build(threads); });
      EXPECT_EQ(std::memcmp(&got.range, &want.range, sizeof(DepthRange)), 0) << "range " << path << " " << threads;
      EXPECT_TRUE(same(got.moments, want.moments)) << "moments " << path << " " << threads;
      EXPECT_TRUE(same(got.esm, want.esm)) << "esm " << path << " " << threads;
      EXPECT_TRUE(same(got.box, want.box)) << "box " << path << " " << threads;
      EXPECT_TRUE(same(got.gauss, want.gauss)) << "gaussian " << path << " " << threads;
    }
}

}  // namespace
}  // namespace penumbra
