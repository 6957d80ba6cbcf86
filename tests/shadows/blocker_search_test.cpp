// PCSS's blocker search (pcss.h) against the plain tap loop of its definition, and the
// min-max pyramid's query against the blocks it is defined to cover. The search culls
// taps by pyramid block minima before reading them; that cull must change no bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

#include "penumbra/core/random.h"
#include "penumbra/shadows/filtering.h"
#include "penumbra/shadows/pcss.h"

namespace penumbra {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

/// A w x h map with the depth structure of a room seen from a ceiling light: a far
/// background in [8, 12] with holes (+inf) and a few NaN texels, and rectangular
/// plates at depths in [1, 6] (many depth layers, as in Sponza).
LightDepthMap layeredMap(int w, int h, ProjectionKind kind, std::uint64_t seed) {
  LightDepthMap m;
  m.view.kind = kind;
  m.view.width = w;
  m.view.height = h;
  m.view.tanHalfX = 1.0;
  m.view.tanHalfY = 0.75;
  m.view.halfWidth = 1.5;
  m.view.halfHeight = 1.125;
  m.window = {0, 0, w, h};
  m.lsDepth.resize(static_cast<std::size_t>(w) * h);
  for (std::size_t i = 0; i < m.lsDepth.size(); ++i) {
    const std::uint64_t k = hashCombine(seed, i);
    m.lsDepth[i] = k % 23 == 0   ? kInf
                   : k % 997 == 0 ? std::numeric_limits<float>::quiet_NaN()
                                  : 8.0f + 4.0f * uniformFloat(hashCombine(seed + 1, i));
  }
  for (int p = 0; p < 12; ++p) {
    const auto u = [&](int d) { return uniformFloat(hashCombine(seed + 2, 16 * p + d)); };
    const int x0 = static_cast<int>(u(0) * w), y0 = static_cast<int>(u(1) * h);
    const int x1 = std::min(w, x0 + 4 + static_cast<int>(u(2) * w / 4)), y1 = std::min(h, y0 + 4 + static_cast<int>(u(3) * h / 4));
    const float z = 1.0f + 5.0f * u(4), slope = 0.01f * (u(5) - 0.5f);
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) m.lsDepth[static_cast<std::size_t>(y) * w + x] = z + slope * static_cast<float>(x - x0);
  }
  return m;
}

/// Steps 1's taps as pcss.h defines them, over the region the estimate reports:
/// `m` x `m` taps at (i + 1/2) / m across it, each the nearest texel; a tap counts when
/// its depth is in front of the receiver's plane at the texel ((base + g_y y) + g_x x)
/// and, with the cone test, inside the cone at its own depth on both axes.
struct PlainSearch {
  double sum = 0.0;
  int count = 0;
};
PlainSearch plainSearch(const LightDepthMap& map, const ReceiverLookup& r, const double (&wL)[2], const double (&half)[2],
                        int m, bool coneTest) {
  const RasterView& v = map.view;
  const bool persp = v.kind == ProjectionKind::Perspective;
  const double tpt[2] = {v.width / (2.0 * v.tanHalfX), v.height / (2.0 * v.tanHalfY)};
  const double tw[2] = {persp ? 2.0 * v.tanHalfX * r.z / v.width : 2.0 * v.halfWidth / v.width,
                        persp ? 2.0 * v.tanHalfY * r.z / v.height : 2.0 * v.halfHeight / v.height};
  auto reach = [&](double z, int a) {
    return persp ? 0.5 * wL[a] * (1.0 / z - 1.0 / r.z) * tpt[a] : 0.5 * wL[a] * (r.z - z) / r.z / tw[a];
  };
  PlainSearch out;
  for (int j = 0; j < m; ++j) {
    const int ty = static_cast<int>(std::floor(r.sy + ((j + 0.5) / m - 0.5) * 2.0 * half[1]));
    if (ty < 0 || ty >= map.height()) continue;
    for (int i = 0; i < m; ++i) {
      const int tx = static_cast<int>(std::floor(r.sx + ((i + 0.5) / m - 0.5) * 2.0 * half[0]));
      if (tx < 0 || tx >= map.width()) continue;
      const float d = map.depthAt(tx, ty);
      if (!(d < r.base + r.gy * ty + r.gx * tx)) continue;
      if (coneTest && (std::abs(tx + 0.5 - r.sx) > reach(d, 0) + 0.5 || std::abs(ty + 0.5 - r.sy) > reach(d, 1) + 0.5))
        continue;
      out.sum += d;
      ++out.count;
    }
  }
  return out;
}

TEST(BlockerSearch, CulledSearchIsThePlainTapLoop) {
  for (const ProjectionKind kind : {ProjectionKind::Perspective, ProjectionKind::Orthographic}) {
    const LightDepthMap map = layeredMap(509, 381, kind, kind == ProjectionKind::Perspective ? 11 : 12);
    MinMaxPyramid pyramid;
    pyramid.build(map);
    const double zMin = depthRange(map).minDepth;
    int withBlockers = 0, wide = 0, cases = 0;
    for (const int m : {1, 4, 7, 12, 64}) {
      for (const bool cone : {true, false}) {
        const BlockerSearch search(map, m, &pyramid, cone, kind == ProjectionKind::Orthographic);
        for (std::uint64_t c = 0; c < 1200; ++c) {
          const auto u = [&](int d) { return uniformFloat(hashCombine(1000 * m + 7 * cone + c, d)); };
          ReceiverLookup r;
          r.kind = ReceiverLookup::Kind::Inside;
          r.sx = -20.0 + (map.width() + 40.0) * u(0);
          r.sy = -20.0 + (map.height() + 40.0) * u(1);
          if (c % 7 == 0) r.sx = std::floor(r.sx);  // on a texel edge
          if (c % 11 == 0) r.sy = std::floor(r.sy) + 0.5;  // on a texel centre
          r.z = 3.0 + 9.0 * u(2);
          r.gx = 0.04 * (u(3) - 0.5);
          r.gy = 0.04 * (u(4) - 0.5);
          r.bias = 0.01;
          r.base = r.z - r.bias + r.gx * (0.5 - r.sx) + r.gy * (0.5 - r.sy);
          const double wL[2] = {c % 13 == 0 ? 0.0 : 0.2 + 3.0 * u(5), c % 10 == 0 ? 0.0 : 0.2 + 3.0 * u(6)};
          const PcssEstimate e = search.estimate(r, wL, zMin, 1.0);
          const PlainSearch p = plainSearch(map, r, wL, e.searchHalf, m, cone);
          ASSERT_EQ(e.blockers, p.count > 0) << "m " << m << " receiver " << c << " (" << r.sx << ", " << r.sy << ", "
                                             << r.z << "), " << p.count << " taps count";
          if (p.count > 0) {
            ASSERT_EQ(e.zBlocker, p.sum / p.count) << "m " << m << " receiver " << c;
            ++withBlockers;
          }
          wide += std::max(e.searchHalf[0], e.searchHalf[1]) > 64.0;
          ++cases;
        }
      }
    }
    // The cases exercise the cull: wide regions over many depth layers, and blockers found.
    EXPECT_GT(withBlockers, cases / 5) << (kind == ProjectionKind::Perspective ? "perspective" : "orthographic");
    EXPECT_GT(wide, cases / 4) << (kind == ProjectionKind::Perspective ? "perspective" : "orthographic");
  }
}

TEST(BlockerSearch, TapsAtTheConeBoundaryStillCount) {
  // The cull bounds the depths at which the cone can reach a tap. A 16 x 16 block at the
  // largest float depth that the exact test still counts for a tap in it (found by
  // bisection on the test's own definition), and at the floats around it, must give
  // the plain loop's result: the bound may be loose, never tight.
  const int W = 128, H = 128;
  int atBoundary = 0;
  for (const ProjectionKind kind : {ProjectionKind::Perspective, ProjectionKind::Orthographic}) {
    const bool sun = kind == ProjectionKind::Orthographic;
    for (const int m : {2, 3}) {
      for (const double size : {1.5, 2.0, 3.0}) {
        for (const double eps : {0x1p-40, 0.37}) {
          LightDepthMap map = layeredMap(W, H, kind, 1);
          map.view.tanHalfY = map.view.tanHalfX;  // square texels: the region fits on both axes
          map.view.halfHeight = map.view.halfWidth;
          ReceiverLookup r;
          r.kind = ReceiverLookup::Kind::Inside;
          r.sx = 64.0 + eps;
          r.sy = 64.3;
          r.z = 10.0;
          r.bias = 0.01;
          r.base = r.z - r.bias;
          const double wL[2] = {size, size};
          // A texel at depth 1 (= zMin) at the receiver fixes the region: the tightening
          // finds nothing nearer, and every other texel is at least as deep.
          auto fill = [&](int bx, int by, float v) {
            map.lsDepth.assign(static_cast<std::size_t>(W) * H, 20.0f);
            for (int y = by; y < by + 16; ++y)
              for (int x = bx; x < bx + 16; ++x) map.lsDepth[static_cast<std::size_t>(y) * W + x] = v;
            map.lsDepth[static_cast<std::size_t>(64) * W + 64] = 1.0f;
          };
          fill(0, 0, 20.0f);
          MinMaxPyramid pyramid;
          pyramid.build(map);
          const PcssEstimate e0 = BlockerSearch(map, m, &pyramid, true, sun).estimate(r, wL, 1.0, 1.0);
          ASSERT_GE(2.0 * e0.searchHalf[0] / m, 16.0) << "taps this far apart are culled";
          // The block of tap (0, 0).
          const int tx = static_cast<int>(std::floor(r.sx + (0.5 / m - 0.5) * 2.0 * e0.searchHalf[0]));
          const int ty = static_cast<int>(std::floor(r.sy + (0.5 / m - 0.5) * 2.0 * e0.searchHalf[1]));
          ASSERT_TRUE(tx >= 0 && tx < 64 && ty >= 0 && ty < 64) << tx << ", " << ty;
          const int bx = tx / 16 * 16, by = ty / 16 * 16;
          const int base = plainSearch(map, r, wL, e0.searchHalf, m, true).count;
          float lo = 1.0f, hi = 19.0f;  // the block's taps count at lo, not at hi
          fill(bx, by, lo);
          ASSERT_GT(plainSearch(map, r, wL, e0.searchHalf, m, true).count, base);
          while (std::nextafter(lo, hi) < hi) {
            const float mid = static_cast<float>(0.5 * (static_cast<double>(lo) + hi));
            fill(bx, by, mid);
            (plainSearch(map, r, wL, e0.searchHalf, m, true).count > base ? lo : hi) = mid;
          }
          for (int step = -2; step <= 2; ++step) {
            float v = lo;
            for (int q = 0; q < std::abs(step); ++q) v = std::nextafter(v, step < 0 ? 0.0f : 20.0f);
            fill(bx, by, v);
            pyramid.build(map);
            const PcssEstimate e = BlockerSearch(map, m, &pyramid, true, sun).estimate(r, wL, 1.0, 1.0);
            const PlainSearch p = plainSearch(map, r, wL, e.searchHalf, m, true);
            ASSERT_EQ(e.blockers, p.count > 0);
            ASSERT_EQ(e.zBlocker, p.count ? p.sum / p.count : 0.0)
                << (sun ? "orthographic" : "perspective") << ", m " << m << ", light " << size << ", depth " << v
                << " (" << step << " floats from the boundary), " << p.count << " taps count";
            atBoundary += step <= 0 && p.count > base;
          }
        }
      }
    }
  }
  EXPECT_EQ(atBoundary, 2 * 2 * 3 * 2 * 3);  // the block counted at and below its boundary every time
}

TEST(MinMaxPyramid, QueryCoversTheRectangleWithAtMostTwoByTwoBlocks) {
  // The level a query reads is the finest at which the rectangle touches at most 2
  // blocks per axis; its result is the min and max over the texels of those blocks.
  const LightDepthMap map = layeredMap(301, 203, ProjectionKind::Perspective, 3);
  MinMaxPyramid pyramid;
  pyramid.build(map);
  for (std::uint64_t c = 0; c < 3000; ++c) {
    const auto u = [&](int d) { return uniformFloat(hashCombine(c, d)); };
    const int x0 = static_cast<int>(u(0) * 301), y0 = static_cast<int>(u(1) * 203);
    const double scale = std::exp2(9.0 * u(4));  // rectangles of 1 to 512 texels
    const int x1 = std::min(300, x0 + static_cast<int>(u(2) * scale)), y1 = std::min(202, y0 + static_cast<int>(u(3) * scale));
    int L = 0;
    while (L + 1 < pyramid.levelCount() && (((x1 >> L) - (x0 >> L)) > 1 || ((y1 >> L) - (y0 >> L)) > 1)) ++L;
    float lo = kInf, hi = -kInf;
    for (int y = (y0 >> L) << L; y < std::min(203, ((y1 >> L) + 1) << L); ++y)
      for (int x = (x0 >> L) << L; x < std::min(301, ((x1 >> L) + 1) << L); ++x) {
        const float d = map.depthAt(x, y);
        if (d < lo) lo = d;
        if (d > hi) hi = d;
      }
    float qlo, qhi;
    pyramid.query(x0, y0, x1, y1, qlo, qhi);
    ASSERT_EQ(qlo, lo) << "[" << x0 << ", " << x1 << "] x [" << y0 << ", " << y1 << "] at level " << L;
    ASSERT_EQ(qhi, hi) << "[" << x0 << ", " << x1 << "] x [" << y0 << ", " << y1 << "] at level " << L;
  }
}

TEST(MinMaxPyramid, EachLevelIsTheClampedTwoByTwoMinMaxOfTheOneBelow) {
  // Level l + 1's texel (x, y) is std::min / std::max over level l's texels (2x, 2y),
  // (2x + 1, 2y), (2x, 2y + 1), (2x + 1, 2y + 1), clamped to the level, in that order
  // (which decides between +0 and -0, and ignores NaN). Bits compared, on odd sizes
  // and degenerate ones, with zeros of both signs, NaN and infinities in the map.
  for (const auto& [w, h] : {std::pair{301, 203}, std::pair{1, 7}, std::pair{5, 1}, std::pair{64, 64}}) {
    LightDepthMap map = layeredMap(w, h, ProjectionKind::Perspective, 7);
    for (std::size_t i = 0; i < map.lsDepth.size(); ++i) {
      const std::uint64_t k = hashCombine(99, i) % 11;
      if (k == 0) map.lsDepth[i] = 0.0f;
      if (k == 1) map.lsDepth[i] = -0.0f;
      if (k == 2) map.lsDepth[i] = -kInf;
    }
    MinMaxPyramid pyramid;
    pyramid.build(map);
    int lw = w, lh = h;
    for (int L = 1; L < pyramid.levelCount(); ++L) {
      const int cw = lw, ch = lh;
      lw = (lw + 1) / 2;
      lh = (lh + 1) / 2;
      for (int y = 0; y < lh; ++y)
        for (int x = 0; x < lw; ++x) {
          float lo = kInf, hi = -kInf;
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
              float clo, chi;
              pyramid.query({L - 1, std::min(2 * x + dx, cw - 1), std::min(2 * y + dy, ch - 1),
                             std::min(2 * x + dx, cw - 1), std::min(2 * y + dy, ch - 1)},
                            clo, chi);
              lo = std::min(lo, clo);
              hi = std::max(hi, chi);
            }
          float qlo, qhi;
          pyramid.query({L, x, y, x, y}, qlo, qhi);
          ASSERT_EQ(std::memcmp(&qlo, &lo, sizeof lo), 0) << w << "x" << h << " level " << L << " (" << x << ", " << y
                                                          << "): " << qlo << " vs " << lo;
          ASSERT_EQ(std::memcmp(&qhi, &hi, sizeof hi), 0) << w << "x" << h << " level " << L << " (" << x << ", " << y
                                                          << "): " << qhi << " vs " << hi;
          ASSERT_EQ(pyramid.minRow(L, y)[x], qlo);
        }
    }
    EXPECT_EQ(lw, 1);
    EXPECT_EQ(lh, 1);
  }
}

}  // namespace
}  // namespace penumbra
