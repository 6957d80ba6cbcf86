#include "penumbra/raster/rasterizer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#if defined(__x86_64__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"
#include "penumbra/core/simd.h"
#include "penumbra/core/timer.h"

namespace penumbra {

namespace {

constexpr int kSubBits = 8;
constexpr std::int64_t kSub = 1 << kSubBits;  // sub-pixel units per pixel
constexpr std::int64_t kHalf = kSub / 2;
constexpr double kGuardPixels = 32768.0;       // guard band beyond each image edge
constexpr int kSetupChunk = 2048;              // triangles per setup/binning chunk
constexpr std::int64_t kNarrowSpan = 8;        // candidate rectangles with xe - xs below this are tested per pixel
constexpr std::int64_t kNarrowSpanAvx2 = 32;   // ... on the AVX2 path (up to four groups of eight a row)
constexpr int kClipRowsMin = 24;               // candidate rectangles of more rows (ye - ys >= this) clip their rows
constexpr std::size_t kTilePad = 8;            // tile buffer elements past w * h that masked vector lanes may touch

// Clip-plane bits. The first six are the view volume; the last four the guard band.
enum : unsigned {
  kLeft = 1, kRight = 2, kBottom = 4, kTop = 8, kNear = 16, kFar = 32,
  kGuardLeft = 64, kGuardRight = 128, kGuardBottom = 256, kGuardTop = 512,
};
constexpr unsigned kRejectMask = kLeft | kRight | kBottom | kTop | kNear | kFar;
constexpr unsigned kClipMask = kNear | kFar | kGuardLeft | kGuardRight | kGuardBottom | kGuardTop;

struct ClipPlanes {
  double gx, gy;  // guard band half-extent in NDC
  // Signed distance of clip-space point c to plane `bit` (inside >= 0).
  [[nodiscard]] double dist(const glm::dvec4& c, unsigned bit) const {
    switch (bit) {
      case kLeft: return c.w + c.x;
      case kRight: return c.w - c.x;
      case kBottom: return c.w + c.y;
      case kTop: return c.w - c.y;
      case kNear: return c.w - c.z;
      case kFar: return c.z;
      case kGuardLeft: return gx * c.w + c.x;
      case kGuardRight: return gx * c.w - c.x;
      case kGuardBottom: return gy * c.w + c.y;
      case kGuardTop: return gy * c.w - c.y;
      default: return 0.0;
    }
  }
  /// The planes c is outside of: the bits whose dist() is negative. Written out
  /// plane by plane (the same expressions as dist), branch-free, for the vertex loop.
  [[nodiscard]] unsigned outcode(const glm::dvec4& c) const {
    return (c.w + c.x < 0.0 ? kLeft : 0u) | (c.w - c.x < 0.0 ? kRight : 0u) | (c.w + c.y < 0.0 ? kBottom : 0u) |
           (c.w - c.y < 0.0 ? kTop : 0u) | (c.w - c.z < 0.0 ? kNear : 0u) | (c.z < 0.0 ? kFar : 0u) |
           (gx * c.w + c.x < 0.0 ? kGuardLeft : 0u) | (gx * c.w - c.x < 0.0 ? kGuardRight : 0u) |
           (gy * c.w + c.y < 0.0 ? kGuardBottom : 0u) | (gy * c.w - c.y < 0.0 ? kGuardTop : 0u);
  }
};

/// A vertex projected to the screen: 24.8 fixed point position and reversed depth.
struct ScreenVert {
  std::int32_t X, Y;
  double d;
};

/// The nearest integer, ties to even: static_cast<int32_t>(std::nearbyint(v)) in
/// the default rounding mode, for |v| < 2^31. SSE2's conversion rounds in the
/// current (default, nearest-even) mode itself; nearbyint was a libm call that
/// saves and restores the floating-point environment, twice per vertex.
inline std::int32_t roundToInt32(double v) {
#if defined(__SSE2__)
  return _mm_cvtsd_si32(_mm_set_sd(v));
#else
  return static_cast<std::int32_t>(std::nearbyint(v));
#endif
}

ScreenVert snapVertex(const glm::dvec4& c, const RasterView& view) {
  const double iw = 1.0 / c.w;
  const double sx = (c.x * iw * 0.5 + 0.5) * view.width;
  const double sy = (0.5 - c.y * iw * 0.5) * view.height;
  // Clipped vertices lie inside the guard band (|s| < 2^17 pixels, 2^25 in fixed
  // point; checked), so the conversion to int32 is defined and so are the set-up's
  // int32 vertex differences; a non-finite vertex can only come from a non-finite
  // world, which checkWorldExtent rejects before rasterization.
  PENUMBRA_CHECK(std::abs(sx) < 131072.0 && std::abs(sy) < 131072.0, "snapped vertex (", sx, ", ", sy, ") from clip (", c.x, ", ",
                 c.y, ", ", c.z, ", ", c.w, ")");
  return {roundToInt32(sx * kSub), roundToInt32(sy * kSub), c.z * iw};
}

/// A triangle ready for rasterization: snapped, oriented so its doubled area is
/// positive, with a per-pixel depth plane. Kept small (68 bytes): binning and the
/// tile loops stream through these.
struct SetupTri {
  std::int32_t X[3], Y[3];                  // 24.8 fixed point screen coordinates
  std::int16_t minPx, minPy, maxPx, maxPy;  // inclusive candidate pixel range, inside the viewport
  float d0, x0, y0, dzdx, dzdy, dmin, dmax;
  std::uint32_t prim;
  std::uint32_t topLeft;  // bit k set: edge k (vertex k -> k+1) is a top or left edge
};

/// The depth plane at the centres of row y, before the column term: every loop starts
/// a row from this one float expression, so the bits are the same in every path.
inline float rowDepth(const SetupTri& t, int y) { return t.d0 + t.dzdy * ((static_cast<float>(y) + 0.5f) - t.y0); }

std::int64_t floorDiv(std::int64_t a, std::int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

struct ChunkOut {
  std::vector<SetupTri> tris;
  RasterStats stats;
};

struct Scratch {
  std::vector<float> depth, depth2;
  std::vector<std::uint32_t> prim;
  double msRaster = 0.0, msResolve = 0.0;
  bool ranTiles = false;
};

/// Exact per-tile work counts, owned by the tile's task.
struct FragmentCounts {
  std::uint64_t tested = 0, written = 0;
};


/// Writes depth/prim for pixels [lo, hi] of one row where the triangle wins the
/// depth test; drow and prow point at the row's pixel `base` (the tile's first
/// column), so pixel x is element x - base. The expression for d is the same in
/// every code path and tile:
///   d = clamp(rowD + dzdx * ((float(x) + 0.5f) - x0), dmin, dmax)
/// (SSE2 computes it with the same IEEE operations in the same order).
/// The depth test of one fragment. Two layers: the nearest (d1, prim) and the
/// second-nearest d2; a fragment that loses to d1 may still become d2.
/// Returns whether the fragment became the nearest (a nearest-layer write).
template <bool kTwoLayers, bool kPrim>
inline bool depthTest(float d, std::uint32_t prim, float& d1, std::uint32_t* p1, float* d2) {
  if (d > d1) {
    if constexpr (kTwoLayers) *d2 = d1;
    d1 = d;
    if constexpr (kPrim) *p1 = prim;
    return true;
  } else if constexpr (kTwoLayers) {
    if (d > *d2) *d2 = d;
  }
  return false;
}

#if defined(__SSE2__)
/// A triangle's depth plane and primitive id in four lanes.
struct PlaneSse2 {
  __m128 slope, x0, half, dmin, dmax;
  __m128i prim;
  explicit PlaneSse2(const SetupTri& t)
      : slope(_mm_set1_ps(t.dzdx)), x0(_mm_set1_ps(t.x0)), half(_mm_set1_ps(0.5f)), dmin(_mm_set1_ps(t.dmin)),
        dmax(_mm_set1_ps(t.dmax)), prim(_mm_set1_epi32(static_cast<int>(t.prim))) {}
};

/// The depth test of four pixels xi of a row whose plane depth is vRow at x0,
/// for the lanes set in `live`: d as the scalar loop computes it, clamped with
/// max(dmin, d) then min(dmax, .); where d beats the stored depth, d and the
/// primitive are stored, and elsewhere what was loaded is stored back. Returns
/// the winning lanes (-1) as an integer mask. Without kPrim, pp is unused (a
/// depth-only pass keeps no primitive ids).
template <bool kPrim>
inline __m128i depthGroupSse2(const PlaneSse2& p, __m128 vRow, __m128i xi, __m128 live, float* dp,
                              std::uint32_t* pp) {
  __m128 d = _mm_add_ps(vRow, _mm_mul_ps(p.slope, _mm_sub_ps(_mm_add_ps(_mm_cvtepi32_ps(xi), p.half), p.x0)));
  d = _mm_min_ps(p.dmax, _mm_max_ps(p.dmin, d));
  const __m128 old = _mm_loadu_ps(dp);
  const __m128 win = _mm_and_ps(_mm_cmpgt_ps(d, old), live);
  _mm_storeu_ps(dp, _mm_or_ps(_mm_and_ps(win, d), _mm_andnot_ps(win, old)));
  const __m128i m = _mm_castps_si128(win);
  if constexpr (kPrim) {
    const __m128i oldP = _mm_loadu_si128(reinterpret_cast<const __m128i*>(pp));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(pp), _mm_or_si128(_mm_and_si128(m, p.prim), _mm_andnot_si128(m, oldP)));
  }
  return m;
}

/// The total of four per-lane counters. (Counts are kept per lane, a counted
/// lane's mask of -1 subtracted, and summed once per span or triangle: baseline
/// x86-64 has no POPCNT, and __builtin_popcount per group was a libgcc call.)
inline std::uint64_t laneSum(__m128i counts) {
  alignas(16) std::uint32_t lanes[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(lanes), counts);
  return static_cast<std::uint64_t>(lanes[0]) + lanes[1] + lanes[2] + lanes[3];
}
#endif

#if defined(__x86_64__)
/// PlaneSse2 in eight lanes, for the AVX2 loops (built and used only inside them).
struct PlaneAvx2 {
  __m256 slope, x0, half, dmin, dmax, prim;
};
PENUMBRA_TARGET_AVX2 inline PlaneAvx2 planeAvx2(const SetupTri& t) {
  return {_mm256_set1_ps(t.dzdx), _mm256_set1_ps(t.x0), _mm256_set1_ps(0.5f), _mm256_set1_ps(t.dmin),
          _mm256_set1_ps(t.dmax), _mm256_castsi256_ps(_mm256_set1_epi32(static_cast<int>(t.prim)))};
}

/// depthGroupSse2 for eight pixels xi: the same IEEE operations per lane (no FMA:
/// the target is avx2, not fma), so the same bits. Returns the winning lanes (-1).
template <bool kPrim>
PENUMBRA_TARGET_AVX2 inline __m256i depthGroupAvx2(const PlaneAvx2& p, __m256 vRow, __m256i xi, __m256 live, float* dp,
                                                   std::uint32_t* pp) {
  __m256 d = _mm256_add_ps(vRow, _mm256_mul_ps(p.slope, _mm256_sub_ps(_mm256_add_ps(_mm256_cvtepi32_ps(xi), p.half), p.x0)));
  d = _mm256_min_ps(p.dmax, _mm256_max_ps(p.dmin, d));
  const __m256 old = _mm256_loadu_ps(dp);
  const __m256 win = _mm256_and_ps(_mm256_cmp_ps(d, old, _CMP_GT_OQ), live);
  _mm256_storeu_ps(dp, _mm256_blendv_ps(old, d, win));
  if constexpr (kPrim) {
    float* pf = reinterpret_cast<float*>(pp);
    _mm256_storeu_ps(pf, _mm256_blendv_ps(_mm256_loadu_ps(pf), p.prim, win));
  }
  return _mm256_castps_si256(win);
}

/// laneSum for eight per-lane counters.
PENUMBRA_TARGET_AVX2 inline std::uint64_t laneSum(__m256i counts) {
  alignas(32) std::uint32_t lanes[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), counts);
  std::uint64_t sum = 0;
  for (std::uint32_t n : lanes) sum += n;
  return sum;
}
#endif

/// The covered pixels [lo, hi] (offsets from the candidate rectangle's first column,
/// within [0, width]) of a row whose edge values at that column are e_k = row[k] and
/// step by stepX[k] per pixel: exactly the x with every e_k + stepX[k] x >= 0, found
/// by division. lo > hi when the row covers nothing.
inline void spanEnds(const std::int64_t (&row)[3], const std::int64_t (&stepX)[3], std::int64_t width,
                     std::int64_t& lo, std::int64_t& hi) {
  lo = 0;
  hi = width;
  for (int k = 0; k < 3 && lo <= hi; ++k) {
    const std::int64_t e = row[k], s = stepX[k];
    if (s == 0) {
      if (e < 0) hi = -1;
    } else if (s > 0) {
      if (e < 0) lo = std::max(lo, (-e + s - 1) / s);  // first x with e + s x >= 0
    } else {
      if (e < 0) hi = -1;
      else if (e + s * width < 0) hi = std::min(hi, e / -s);  // last x with e + s x >= 0
    }
  }
}

#if defined(__x86_64__)
/// The span loop of rasterizeInTile (one depth layer) on the AVX2 path: every row's
/// ends by spanEnds, then its pixels eight at a time, the last group's lanes past
/// the span's end masked out (their loads and stores reach up to 7 elements past
/// the span: the rest of the row, the next row, or the tile buffers' padding,
/// kTilePad; they store back what they loaded). The same IEEE operations per lane
/// as the SSE2 and the scalar loops (no FMA: the target is avx2, not fma), so the
/// same bits. The whole triangle is one call, with the plane's broadcasts and the
/// per-lane write counts kept across its rows: a call per row, which broadcast six
/// constants and summed eight lanes each time, cost more than its pixels on
/// Sponza's short rows. Without kPrim, prim is unused.
template <bool kPrim>
PENUMBRA_TARGET_AVX2 void spansAvx2(const SetupTri& t, int xs, int ys, int ye, int x0, int y0, int stride,
                                    std::int64_t width, std::int64_t (&row)[3], const std::int64_t (&stepX)[3],
                                    const std::int64_t (&stepY)[3], float* depth, std::uint32_t* prim,
                                    FragmentCounts& fc) {
  const PlaneAvx2 plane = planeAvx2(t);
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  __m256i wins = _mm256_setzero_si256();  // per lane, summed once
  std::uint64_t tested = 0;
  for (int y = ys; y <= ye; ++y) {
    std::int64_t lo, hi;
    spanEnds(row, stepX, width, lo, hi);
    for (int k = 0; k < 3; ++k) row[k] += stepY[k];
    if (lo > hi) continue;
    const int xLo = xs + static_cast<int>(lo), xHi = xs + static_cast<int>(hi);
    tested += static_cast<std::uint64_t>(xHi - xLo + 1);
    const __m256 vRow = _mm256_set1_ps(rowDepth(t, y));
    const __m256i vEnd = _mm256_set1_epi32(xHi + 1);
    const std::size_t off = static_cast<std::size_t>(y - y0) * stride;
    for (int x = xLo; x <= xHi; x += 8) {
      const __m256i xi = _mm256_add_epi32(_mm256_set1_epi32(x), lane);
      wins = _mm256_sub_epi32(wins, depthGroupAvx2<kPrim>(plane, vRow, xi, _mm256_castsi256_ps(_mm256_cmpgt_epi32(vEnd, xi)),
                                                          depth + off + (x - x0), kPrim ? prim + off + (x - x0) : nullptr));
    }
  }
  fc.tested += tested;
  fc.written += laneSum(wins);
}
#endif

/// The depth test of pixels [lo, hi] of one row (see the contract above). d2row
/// (two layers only) is indexed like drow. `simd` picks the loop (core/simd.h);
/// every loop computes each pixel's d as the scalar one does, clamping with
/// max(dmin, d) then min(dmax, .) operand for operand as std::max(d, dmin) and
/// std::min(., dmax) do (signed zeros and NaN included), so every path gives the
/// same bits. Without kPrim (a depth-only pass) prow is null and no primitive id is
/// written; depth and the counts are those of the same pass with ids.
template <bool kTwoLayers, bool kPrim>
inline void depthSpan(const SetupTri& t, float rowD, int lo, int hi, int base, float* drow, std::uint32_t* prow,
                      float* d2row, SimdPath simd, FragmentCounts& fc) {
  int x = lo;
  fc.tested += static_cast<std::uint64_t>(hi - lo + 1);
#if defined(__SSE2__)
  if constexpr (!kTwoLayers) {
    if (simd != SimdPath::Scalar) {
      const PlaneSse2 plane(t);
      const __m128 vRow = _mm_set1_ps(rowD);
      const __m128i lane = _mm_setr_epi32(0, 1, 2, 3), vEnd = _mm_set1_epi32(hi + 1);
      __m128i wins = _mm_setzero_si128();
      // The last group's lanes past hi are masked out, as in spansAvx2.
      for (; x <= hi; x += 4) {
        const __m128i xi = _mm_add_epi32(_mm_set1_epi32(x), lane);
        wins = _mm_sub_epi32(wins, depthGroupSse2<kPrim>(plane, vRow, xi, _mm_castsi128_ps(_mm_cmpgt_epi32(vEnd, xi)),
                                                         drow + (x - base), kPrim ? prow + (x - base) : nullptr));
      }
      fc.written += laneSum(wins);
      return;
    }
  }
#endif
  for (; x <= hi; ++x) {
    float d = rowD + t.dzdx * ((static_cast<float>(x) + 0.5f) - t.x0);
    d = std::min(std::max(d, t.dmin), t.dmax);
    fc.written += depthTest<kTwoLayers, kPrim>(d, t.prim, drow[x - base], kPrim ? prow + (x - base) : nullptr,
                                               kTwoLayers ? d2row + (x - base) : nullptr);
  }
}

#if defined(__SSE2__)
/// Whether every edge value of a narrow triangle's candidate rectangle, including
/// the lanes of a row's last group past xe, fits in int32:
/// E(x, y) = row + stepX (x - xs) + stepY (y - ys) with x - xs <= span - 1 (7 for
/// the SSE2 loop's two groups of four, 31 for the AVX2 loop's four groups of eight)
/// and y - ys <= rows + 1 (the row values are stepped once past the last row). True
/// for every triangle a few pixels across (|stepX|, |stepY| are 256 times the edge's
/// extent in sub-pixels); large triangles clipped to a thin tile column may fail it
/// and take the int64 loop.
inline bool narrowFitsInt32(const std::int64_t (&row)[3], const std::int64_t (&stepX)[3],
                            const std::int64_t (&stepY)[3], std::int64_t rows, std::int64_t span) {
  constexpr std::int64_t kLimit = std::int64_t(1) << 31;
  for (int k = 0; k < 3; ++k)
    if (std::abs(row[k]) + std::abs(stepX[k]) * (span - 1) + std::abs(stepY[k]) * (rows + 1) >= kLimit) return false;
  return true;
}

/// The narrow loop of rasterizeInTile (one depth layer) four pixels of a row at a
/// time, without a branch per pixel: the scalar loop branches per pixel on
/// coverage and on the depth test, which on a dense mesh depend on the data, and
/// dropping those branches took the bunny's raster stage from 4.8 to 3.1 ms (the
/// VMs expose no branch-miss counter to confirm mispredictions as the cause).
/// Same integer edge values (as
/// int32, checked by narrowFitsInt32), same depth expression: _mm_max_ps(vMin, d)
/// and _mm_min_ps(vMax, ...) are std::max(d, dmin) and std::min(..., dmax) operand
/// for operand, signed zeros and NaN included, so the bits equal the scalar loop's.
/// Lanes past xe are masked out; their loads and stores may reach up to three
/// elements past the row (the next row, or the tile buffers' padding, see
/// kTilePad) and store back what they loaded. Without kPrim, prim is unused.
template <bool kPrim>
inline void narrowSse2(const SetupTri& t, int xs, int xe, int ys, int ye, int x0, int y0, int stride,
                       const std::int64_t (&row)[3], const std::int64_t (&stepX)[3], const std::int64_t (&stepY)[3],
                       float* depth, std::uint32_t* prim, FragmentCounts& fc) {
  const __m128i lane = _mm_setr_epi32(0, 1, 2, 3);
  __m128i laneStep[3], groupStep[3];
  std::int32_t rowE[3], dy[3];
  for (int k = 0; k < 3; ++k) {
    const auto s = static_cast<std::int32_t>(stepX[k]);
    laneStep[k] = _mm_setr_epi32(0, s, 2 * s, 3 * s);
    groupStep[k] = _mm_set1_epi32(4 * s);
    rowE[k] = static_cast<std::int32_t>(row[k]);
    dy[k] = static_cast<std::int32_t>(stepY[k]);
  }
  const PlaneSse2 plane(t);
  const __m128i vEnd = _mm_set1_epi32(xe + 1), allSet = _mm_set1_epi32(-1);
  __m128i tested = _mm_setzero_si128(), written = _mm_setzero_si128();  // per lane, see laneSum
  for (int y = ys; y <= ye; ++y) {
    const __m128 vRow = _mm_set1_ps(rowDepth(t, y));
    const std::size_t off = static_cast<std::size_t>(y - y0) * stride;
    __m128i e0 = _mm_add_epi32(_mm_set1_epi32(rowE[0]), laneStep[0]);
    __m128i e1 = _mm_add_epi32(_mm_set1_epi32(rowE[1]), laneStep[1]);
    __m128i e2 = _mm_add_epi32(_mm_set1_epi32(rowE[2]), laneStep[2]);
    for (int x = xs; x <= xe; x += 4) {
      const __m128i xi = _mm_add_epi32(_mm_set1_epi32(x), lane);
      const __m128i cover = _mm_and_si128(_mm_cmpgt_epi32(_mm_or_si128(_mm_or_si128(e0, e1), e2), allSet),
                                          _mm_cmpgt_epi32(vEnd, xi));
      tested = _mm_sub_epi32(tested, cover);
      written = _mm_sub_epi32(written,
                              depthGroupSse2<kPrim>(plane, vRow, xi, _mm_castsi128_ps(cover), depth + off + (x - x0),
                                                    kPrim ? prim + off + (x - x0) : nullptr));
      e0 = _mm_add_epi32(e0, groupStep[0]);
      e1 = _mm_add_epi32(e1, groupStep[1]);
      e2 = _mm_add_epi32(e2, groupStep[2]);
    }
    for (int k = 0; k < 3; ++k) rowE[k] += dy[k];
  }
  fc.tested += laneSum(tested);
  fc.written += laneSum(written);
}
#endif

#if defined(__x86_64__)
/// narrowSse2 eight pixels at a time on the AVX2 path, for candidate rectangles at
/// most 32 pixels wide (xe - xs < kNarrowSpanAvx2): one group a row up to 8 pixels,
/// where the SSE2 loop took two, and up to four from 9 to 32, where the span loop
/// found each row's ends by division and then drew the row with a call of its own. The same int32 edge
/// values (narrowFitsInt32 with span 32) and the same per-lane depth expression as
/// narrowSse2 and spansAvx2 (no FMA), so the same bits. Lanes past xe are
/// masked out; their loads and stores reach at most seven elements past the row
/// (kTilePad) and store back what they loaded. The width limit was measured with
/// a call per span row: 16, 24, 32, 48 and 64 took the dragon's one-thread raster
/// stage (2048², tile 128) to 6.7, 6.5, 6.4, 6.4 and 6.4 ms and Sponza's to 20.0,
/// 19.7, 19.5, 19.7 and 20.1 ms, from 8.5 and 21.8 with the SSE2 narrow loop alone;
/// with spansAvx2, 16, 24 and 32 were within noise of each other.
template <bool kPrim>
PENUMBRA_TARGET_AVX2 void narrowAvx2(const SetupTri& t, int xs, int xe, int ys, int ye, int x0, int y0, int stride,
                                     const std::int64_t (&row)[3], const std::int64_t (&stepX)[3],
                                     const std::int64_t (&stepY)[3], float* depth, std::uint32_t* prim,
                                     FragmentCounts& fc) {
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  __m256i laneStep[3], groupStep[3];
  std::int32_t rowE[3], dy[3];
  for (int k = 0; k < 3; ++k) {
    const auto s = static_cast<std::int32_t>(stepX[k]);
    laneStep[k] = _mm256_mullo_epi32(_mm256_set1_epi32(s), lane);
    groupStep[k] = _mm256_set1_epi32(8 * s);
    rowE[k] = static_cast<std::int32_t>(row[k]);
    dy[k] = static_cast<std::int32_t>(stepY[k]);
  }
  const PlaneAvx2 plane = planeAvx2(t);
  const __m256i vEnd = _mm256_set1_epi32(xe + 1), allSet = _mm256_set1_epi32(-1);
  __m256i tested = _mm256_setzero_si256(), written = _mm256_setzero_si256();  // per lane
  for (int y = ys; y <= ye; ++y) {
    const __m256 vRow = _mm256_set1_ps(rowDepth(t, y));
    const std::size_t off = static_cast<std::size_t>(y - y0) * stride;
    __m256i e0 = _mm256_add_epi32(_mm256_set1_epi32(rowE[0]), laneStep[0]);
    __m256i e1 = _mm256_add_epi32(_mm256_set1_epi32(rowE[1]), laneStep[1]);
    __m256i e2 = _mm256_add_epi32(_mm256_set1_epi32(rowE[2]), laneStep[2]);
    for (int x = xs; x <= xe; x += 8) {
      const __m256i xi = _mm256_add_epi32(_mm256_set1_epi32(x), lane);
      const __m256i cover = _mm256_and_si256(
          _mm256_cmpgt_epi32(_mm256_or_si256(_mm256_or_si256(e0, e1), e2), allSet), _mm256_cmpgt_epi32(vEnd, xi));
      tested = _mm256_sub_epi32(tested, cover);
      written = _mm256_sub_epi32(written,
                                 depthGroupAvx2<kPrim>(plane, vRow, xi, _mm256_castsi256_ps(cover), depth + off + (x - x0),
                                                       kPrim ? prim + off + (x - x0) : nullptr));
      e0 = _mm256_add_epi32(e0, groupStep[0]);
      e1 = _mm256_add_epi32(e1, groupStep[1]);
      e2 = _mm256_add_epi32(e2, groupStep[2]);
    }
    for (int k = 0; k < 3; ++k) rowE[k] += dy[k];
  }
  fc.tested += laneSum(tested);
  fc.written += laneSum(written);
}
#endif

/// Narrows the rows [ys, ye] of a triangle's candidate rectangle in a tile to those
/// that can hold a covered pixel in the columns [xs, xe]: the rows meeting the
/// triangle clipped to that strip (of pixel centres; of whole pixels in conservative
/// mode). The kept rows are those of the clip's y-range rounded outwards to a whole
/// row beyond it (floor below, ceil above), a tolerance of at least one pixel: a
/// row is lost only if the computed range is off by a pixel or more, and the double-
/// precision clip of exact vertices (multiples of 1/256 below 2^17) is off by about
/// 1e-10. Coverage itself stays the exact edge test of every kept row. A large
/// triangle crossing a tile diagonally has most of its rectangle outside it: in
/// Sponza's 2048² light pass, before this clip, 64% of the wide triangles' rows in
/// their tiles were empty (1.86 M of 2.89 M).
inline void clipRowsToStrip(const SetupTri& t, bool conservative, int xs, int xe, int& ys, int& ye) {
  constexpr double kInvSub = 1.0 / static_cast<double>(kSub);
  const double xl = conservative ? xs : xs + 0.5, xr = conservative ? xe + 1.0 : xe + 0.5;
  double yMin = std::numeric_limits<double>::infinity(), yMax = -yMin;
  for (int k = 0; k < 3; ++k) {
    const int nb = k == 2 ? 0 : k + 1;
    const double px = t.X[k] * kInvSub, py = t.Y[k] * kInvSub, qx = t.X[nb] * kInvSub, qy = t.Y[nb] * kInvSub;
    double t0 = 0.0, t1 = 1.0;  // the part of the edge P + u (Q - P) with x in [xl, xr]
    if (px == qx) {
      if (px < xl || px > xr) continue;
    } else {
      const double inv = 1.0 / (qx - px);
      double ua = (xl - px) * inv, ub = (xr - px) * inv;
      if (ua > ub) std::swap(ua, ub);
      t0 = std::max(t0, ua);
      t1 = std::min(t1, ub);
      if (t0 > t1) continue;
    }
    const double ya = py + t0 * (qy - py), yb = py + t1 * (qy - py);
    yMin = std::min({yMin, ya, yb});
    yMax = std::max({yMax, ya, yb});
  }
  // No edge meets the strip: not expected, as the strip lies within the triangle's
  // candidate columns; keep the rows and let the edge tests decide.
  if (!(yMin <= yMax)) return;
  // A centre y + 0.5 in [yMin, yMax] (a pixel [y, y + 1] meeting it, conservative),
  // rounded outwards by a row.
  const double lo = conservative ? std::floor(yMin) - 1.0 : std::floor(yMin - 0.5);
  const double hi = conservative ? std::floor(yMax) + 1.0 : std::ceil(yMax - 0.5);
  if (lo > ys) ys = static_cast<int>(std::min<double>(lo, ye + 1));
  if (hi < ye) ye = static_cast<int>(std::max<double>(hi, ys - 1));
}

/// Rasterizes one set-up triangle into the tile-local buffers. For every row the
/// covered pixels form one span; its ends come exactly from the integer edge
/// functions E_k(x) = row_k + S_k (x - xs) >= 0, S_k = A_k * 256, so the span
/// method covers precisely the pixels a per-pixel edge test would. Without kPrim
/// (a depth-only pass) `prim` is null.
template <bool kTwoLayers, bool kPrim>
inline void rasterizeInTile(const SetupTri& t, bool conservative, int x0, int y0, int x1, int y1, int stride,
                            float* depth, std::uint32_t* prim, float* depth2, SimdPath simd, FragmentCounts& fc) {
  const int xs = std::max<int>(t.minPx, x0), xe = std::min<int>(t.maxPx, x1 - 1);
  int ys = std::max<int>(t.minPy, y0), ye = std::min<int>(t.maxPy, y1 - 1);
  if (xs > xe || ys > ye) return;
  if (xe - xs >= kNarrowSpan && ye - ys >= kClipRowsMin) {
    clipRowsToStrip(t, conservative, xs, xe, ys, ye);
    if (ys > ye) return;
  }
  const std::int64_t pxs = static_cast<std::int64_t>(xs) * kSub + kHalf;
  const std::int64_t pys = static_cast<std::int64_t>(ys) * kSub + kHalf;
  std::int64_t row[3], stepX[3], stepY[3];
  for (int k = 0; k < 3; ++k) {
    const int nb = (k + 1) % 3;
    const std::int64_t A = static_cast<std::int64_t>(t.Y[k]) - t.Y[nb];
    const std::int64_t B = static_cast<std::int64_t>(t.X[nb]) - t.X[k];
    // Added before the >= 0 test: conservative mode shifts each edge outwards by
    // half the pixel's extent along its normal; otherwise the top-left rule.
    const std::int64_t bias = conservative ? kHalf * (std::abs(A) + std::abs(B)) : ((t.topLeft >> k) & 1u) ? 0 : -1;
    row[k] = A * (pxs - t.X[k]) + B * (pys - t.Y[k]) + bias;
    stepX[k] = A * kSub;
    stepY[k] = B * kSub;
  }
  const std::int64_t width = xe - xs;
#if defined(__x86_64__)
  if constexpr (!kTwoLayers) {
    if (simd == SimdPath::Avx2 && width < kNarrowSpanAvx2 && narrowFitsInt32(row, stepX, stepY, ye - ys, kNarrowSpanAvx2)) {
      narrowAvx2<kPrim>(t, xs, xe, ys, ye, x0, y0, stride, row, stepX, stepY, depth, prim, fc);
      return;
    }
  }
#endif
  if (width < kNarrowSpan) {
    // Narrow triangles (the common case for dense meshes): testing every pixel is
    // cheaper than finding span ends by division. Same coverage, same depth.
#if defined(__SSE2__)
    if constexpr (!kTwoLayers) {
      if (simd != SimdPath::Scalar && narrowFitsInt32(row, stepX, stepY, ye - ys, kNarrowSpan)) {
        narrowSse2<kPrim>(t, xs, xe, ys, ye, x0, y0, stride, row, stepX, stepY, depth, prim, fc);
        return;
      }
    }
#endif
    for (int y = ys; y <= ye; ++y) {
      std::int64_t e0 = row[0], e1 = row[1], e2 = row[2];
      const float rowD = rowDepth(t, y);
      // (Row pointers at the tile's first column, indexed by x - x0: a pointer
      // moved before the buffer's start is undefined behaviour even if never read.)
      const std::size_t off = static_cast<std::size_t>(y - y0) * stride;
      float* drow = depth + off;
      std::uint32_t* prow = kPrim ? prim + off : nullptr;
      float* d2row = kTwoLayers ? depth2 + off : nullptr;
      for (int x = xs; x <= xe; ++x) {
        if ((e0 | e1 | e2) >= 0) {
          float d = rowD + t.dzdx * ((static_cast<float>(x) + 0.5f) - t.x0);
          d = std::min(std::max(d, t.dmin), t.dmax);
          ++fc.tested;
          fc.written += depthTest<kTwoLayers, kPrim>(d, t.prim, drow[x - x0], kPrim ? prow + (x - x0) : nullptr,
                                                     kTwoLayers ? d2row + (x - x0) : nullptr);
        }
        e0 += stepX[0];
        e1 += stepX[1];
        e2 += stepX[2];
      }
      row[0] += stepY[0];
      row[1] += stepY[1];
      row[2] += stepY[2];
    }
    return;
  }
#if defined(__x86_64__)
  if constexpr (!kTwoLayers) {
    if (simd == SimdPath::Avx2) {
      spansAvx2<kPrim>(t, xs, ys, ye, x0, y0, stride, width, row, stepX, stepY, depth, prim, fc);
      return;
    }
  }
#endif
  for (int y = ys; y <= ye; ++y) {
    std::int64_t lo, hi;
    spanEnds(row, stepX, width, lo, hi);
    if (lo <= hi) {
      const float rowD = rowDepth(t, y);
      const std::size_t off = static_cast<std::size_t>(y - y0) * stride;
      depthSpan<kTwoLayers, kPrim>(t, rowD, xs + static_cast<int>(lo), xs + static_cast<int>(hi), x0, depth + off,
                                   kPrim ? prim + off : nullptr, kTwoLayers ? depth2 + off : nullptr, simd, fc);
    }
    row[0] += stepY[0];
    row[1] += stepY[1];
    row[2] += stepY[2];
  }
}
}  // namespace

struct TileRasterizer::Impl {
  std::vector<unsigned> outcodes;
  std::vector<ScreenVert> screen;  // valid for vertices with no clip-plane bits
  std::vector<ChunkOut> chunks;
  std::vector<std::size_t> chunkBase;
  OrderedBins<const SetupTri*> bins;  // per tile, in submission order; point into chunks[].tris
  PerThread<Scratch> scratch;
  std::vector<FragmentCounts> tileCounts;  // per drawn tile, written by that tile's task

  // Appends the setup of one snapped triangle, or counts why it was dropped.
  // `area` is the pixel rectangle drawn into: the image, or the scissor within it.
  static void setupTriangle(const ScreenVert (&v)[3], std::uint32_t prim, const PixelRect& area,
                            const RasterConfig& cfg, ChunkOut& out) {
    // Scalars rather than small arrays, written once into the output element: built
    // on the stack and copied out, the triangle's fields were stored as 4- and 8-byte
    // pieces and read back as 16-byte moves, and the failed store-to-load forwarding
    // of those reads was a third of this function's time.
    const std::int32_t X0 = v[0].X, Y0 = v[0].Y;
    std::int32_t X1 = v[1].X, Y1 = v[1].Y, X2 = v[2].X, Y2 = v[2].Y;
    double d0 = v[0].d, d1 = v[1].d, d2 = v[2].d;
    const std::int64_t area2 = static_cast<std::int64_t>(X1 - X0) * (Y2 - Y0) -
                               static_cast<std::int64_t>(Y1 - Y0) * (X2 - X0);
    if (area2 == 0) {
      ++out.stats.degenerate;
      return;
    }
    // In y-down screen space a counter-clockwise (front) triangle has area2 < 0.
    const bool front = area2 < 0;
    if ((cfg.cull == CullMode::Back && !front) || (cfg.cull == CullMode::Front && front)) {
      ++out.stats.culledFace;
      return;
    }
    if (area2 < 0) {
      std::swap(X1, X2);
      std::swap(Y1, Y2);
      std::swap(d1, d2);
    }
    const std::int64_t minX = std::min({X0, X1, X2}), maxX = std::max({X0, X1, X2});
    const std::int64_t minY = std::min({Y0, Y1, Y2}), maxY = std::max({Y0, Y1, Y2});
    std::int64_t px0, px1, py0, py1;
    if (cfg.conservative) {
      // Pixels whose closed square meets the closed bounding box.
      px0 = floorDiv(minX + kSub - 1, kSub) - 1;
      px1 = floorDiv(maxX, kSub);
      py0 = floorDiv(minY + kSub - 1, kSub) - 1;
      py1 = floorDiv(maxY, kSub);
    } else {
      // Pixels whose centre lies in the bounding box.
      px0 = floorDiv(minX - kHalf + kSub - 1, kSub);
      px1 = floorDiv(maxX - kHalf, kSub);
      py0 = floorDiv(minY - kHalf + kSub - 1, kSub);
      py1 = floorDiv(maxY - kHalf, kSub);
    }
    px0 = std::max<std::int64_t>(px0, area.x0);
    py0 = std::max<std::int64_t>(py0, area.y0);
    px1 = std::min<std::int64_t>(px1, area.x1 - 1);
    py1 = std::min<std::int64_t>(py1, area.y1 - 1);
    if (px0 > px1 || py0 > py1) {  // covers no pixel (centre) of the image (or scissor)
      ++out.stats.culledNoPixel;
      return;
    }
    SetupTri& t = out.tris.emplace_back();
    t.X[0] = X0;
    t.X[1] = X1;
    t.X[2] = X2;
    t.Y[0] = Y0;
    t.Y[1] = Y1;
    t.Y[2] = Y2;
    t.prim = prim;
    t.minPx = static_cast<std::int16_t>(px0);
    t.maxPx = static_cast<std::int16_t>(px1);
    t.minPy = static_cast<std::int16_t>(py0);
    t.maxPy = static_cast<std::int16_t>(py1);
    // Bit k: edge k (vertex k -> k+1) is a top or left edge.
    const auto topOrLeft = [](std::int32_t xa, std::int32_t ya, std::int32_t xb, std::int32_t yb) {
      const std::int64_t dy = static_cast<std::int64_t>(yb) - ya, dx = static_cast<std::int64_t>(xb) - xa;
      return (dy == 0 && dx > 0) || dy < 0 ? 1u : 0u;
    };
    t.topLeft = topOrLeft(X0, Y0, X1, Y1) | topOrLeft(X1, Y1, X2, Y2) << 1 | topOrLeft(X2, Y2, X0, Y0) << 2;

    // Depth plane d(x, y) = d0 + dzdx (x - x0) + dzdy (y - y0) through the snapped vertices.
    const double x0 = X0 / double(kSub), y0 = Y0 / double(kSub);
    const double x1 = X1 / double(kSub) - x0, y1 = Y1 / double(kSub) - y0;
    const double x2 = X2 / double(kSub) - x0, y2 = Y2 / double(kSub) - y0;
    const double den = x1 * y2 - y1 * x2;
    const double e1 = d1 - d0, e2 = d2 - d0;
    t.d0 = static_cast<float>(d0);
    t.x0 = static_cast<float>(x0);
    t.y0 = static_cast<float>(y0);
    t.dzdx = static_cast<float>((e1 * y2 - e2 * y1) / den);
    t.dzdy = static_cast<float>((e2 * x1 - e1 * x2) / den);
    t.dmin = static_cast<float>(std::min({d0, d1, d2}));
    t.dmax = static_cast<float>(std::max({d0, d1, d2}));
  }

  // Sutherland-Hodgman against every plane in `planes`. Intersections are always
  // computed from the inside vertex towards the outside one, so the two triangles
  // sharing a clipped edge produce the identical point.
  static int clipPolygon(const ClipPlanes& cp, unsigned planes, glm::dvec4* poly, int n) {
    glm::dvec4 tmp[16];
    for (unsigned bit = 1; bit <= kGuardTop && n > 0; bit <<= 1) {
      if (!(planes & bit)) continue;
      int m = 0;
      for (int i = 0; i < n; ++i) {
        const glm::dvec4& a = poly[i];
        const glm::dvec4& b = poly[(i + 1) % n];
        const double da = cp.dist(a, bit), db = cp.dist(b, bit);
        if (da >= 0.0) tmp[m++] = a;
        if ((da >= 0.0) != (db >= 0.0)) {
          const glm::dvec4& in = da >= 0.0 ? a : b;
          const glm::dvec4& outv = da >= 0.0 ? b : a;
          const double din = da >= 0.0 ? da : db, dout = da >= 0.0 ? db : da;
          const double t = din / (din - dout);
          tmp[m++] = in + (outv - in) * t;
        }
      }
      std::copy(tmp, tmp + m, poly);
      n = m;
    }
    return n;
  }
};

TileRasterizer::TileRasterizer() : impl_(std::make_unique<Impl>()) {}
TileRasterizer::~TileRasterizer() = default;

void TileRasterizer::draw(const RasterView& view, std::span<const glm::vec3> wsPositions,
                          std::span<const glm::uvec3> triangles, const RasterConfig& cfg, TileResolver& resolver) {
  if (cfg.tileSize < 4 || cfg.tileSize > 256)
    inputError("tile size must be in [4, 256], got ", cfg.tileSize);
  if (cfg.tileHeight != 0 && (cfg.tileHeight < 4 || cfg.tileHeight > 256))
    inputError("tile height must be in [4, 256] (0 = the tile size), got ", cfg.tileHeight);
  PENUMBRA_CHECK(view.width >= 1 && view.height >= 1 && view.width <= 16384 && view.height <= 16384,
                 "view ", view.width, "x", view.height);
  Impl& im = *impl_;
  RasterStats st;
  st.trianglesIn = triangles.size();
  PixelRect area{0, 0, view.width, view.height};
  if (cfg.scissor) {
    area.x0 = std::clamp(cfg.scissor->x0, 0, view.width);
    area.x1 = std::clamp(cfg.scissor->x1, area.x0, view.width);
    area.y0 = std::clamp(cfg.scissor->y0, 0, view.height);
    area.y1 = std::clamp(cfg.scissor->y1, area.y0, view.height);
  }

  // ---- 1+2. Transform, clip, set up -------------------------------------------------
  Stopwatch watch;
  const std::size_t nv = wsPositions.size();
  im.outcodes.resize(nv);
  im.screen.resize(nv);
  ClipPlanes cp{1.0 + 2.0 * kGuardPixels / view.width, 1.0 + 2.0 * kGuardPixels / view.height};
  // Every buffer this stage writes was read by the other core in the previous pass
  // (vertices by every set-up chunk, set-up triangles by every tile), so each first
  // store to a line waited for that core's copy to be invalidated. With two threads
  // on vCPUs that share no cache the bunny's triangle set-up (2048^2) took 1.7 ms,
  // where the same work repeated at once, on lines already owned, took 1.0. Lines
  // are therefore claimed for writing ahead of the stores (prefetchForWrite: one
  // per line, 64 vertices ahead; 15 set-up triangles ahead), and each chunk fetches
  // the vertices of the triangle eight ahead: the bunny's whole set-up stage with two
  // threads went from 2.03 to 1.28-1.31 ms (bench/README.md, *set-up lines claimed
  // before they are written*). Hints only: the bits do not depend on them.
  const bool claimLines = canPrefetchForWrite();
  constexpr std::size_t kVertexAhead = 64, kTriAhead = 8, kSetupAhead = 15;
  static_assert(kCacheLineBytes % sizeof(unsigned) == 0 && kCacheLineBytes % sizeof(ScreenVert) == 0);
  constexpr std::size_t kOutcodesPerLine = kCacheLineBytes / sizeof(unsigned);
  constexpr std::size_t kScreenPerLine = kCacheLineBytes / sizeof(ScreenVert);
  parallelForRange(0, nv, 4096, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t i = lo; i < hi; ++i) {
      if (claimLines && i + kVertexAhead < hi) {
        // Every ...PerLine-th element, so each line is claimed once.
        if (i % kOutcodesPerLine == 0) prefetchForWrite(&im.outcodes[i + kVertexAhead]);
        if (i % kScreenPerLine == 0) prefetchForWrite(&im.screen[i + kVertexAhead]);
      }
      const glm::dvec4 clip = view.toClip(glm::dvec3(wsPositions[i]));
      im.outcodes[i] = cp.outcode(clip);
      if (!(im.outcodes[i] & kClipMask)) im.screen[i] = snapVertex(clip, view);
    }
  });
  const std::size_t nt = triangles.size();
  const std::size_t numChunks = (nt + kSetupChunk - 1) / kSetupChunk;
  if (im.chunks.size() < numChunks) im.chunks.resize(numChunks);
  parallelFor(0, numChunks, 1, [&](std::size_t c) {
    ChunkOut& out = im.chunks[c];
    out.tris.clear();
    out.stats = RasterStats{};
    const std::size_t end = std::min(nt, (c + 1) * kSetupChunk);
    for (std::size_t i = c * kSetupChunk; i < end; ++i) {
      if (i + kTriAhead < end) {
        // Indices are checked below, when the triangle is reached; a prefetch of a
        // bad address is harmless, but its index must not read past the arrays.
        const glm::uvec3 next = triangles[i + kTriAhead];
        if (next.x < nv && next.y < nv && next.z < nv) {
          for (const unsigned v : {next.x, next.y, next.z}) {
            __builtin_prefetch(&im.outcodes[v]);
            __builtin_prefetch(&im.screen[v]);
          }
        }
      }
      // Within the chunk's capacity (kept across frames): past it the lines belong
      // to other allocations.
      if (claimLines && out.tris.capacity() - out.tris.size() > kSetupAhead)
        prefetchForWrite(out.tris.data() + out.tris.size() + kSetupAhead);
      const glm::uvec3 tri = triangles[i];
      PENUMBRA_CHECK(tri.x < nv && tri.y < nv && tri.z < nv, "triangle ", i, " indices ", tri.x, ",", tri.y, ",",
                     tri.z, " vertices ", nv);
      const unsigned o0 = im.outcodes[tri.x], o1 = im.outcodes[tri.y], o2 = im.outcodes[tri.z];
      if (o0 & o1 & o2 & kRejectMask) {
        ++out.stats.culledFrustum;
        continue;
      }
      const auto prim = static_cast<std::uint32_t>(i);
      const unsigned need = (o0 | o1 | o2) & kClipMask;
      if (!need) {
        const ScreenVert v[3] = {im.screen[tri.x], im.screen[tri.y], im.screen[tri.z]};
        Impl::setupTriangle(v, prim, area, cfg, out);
        continue;
      }
      ++out.stats.clipped;
      // The clip-space vertices again (the same function of the same input, so the
      // same bits as the outcodes came from): only clipped triangles need them, and
      // keeping 32 bytes per vertex for all of them cost a write of every vertex.
      glm::dvec4 poly[16] = {view.toClip(glm::dvec3(wsPositions[tri.x])), view.toClip(glm::dvec3(wsPositions[tri.y])),
                             view.toClip(glm::dvec3(wsPositions[tri.z]))};
      const int n = Impl::clipPolygon(cp, need, poly, 3);
      ScreenVert sv[16];
      for (int k = 0; k < n; ++k) sv[k] = snapVertex(poly[k], view);
      for (int k = 1; k + 1 < n; ++k) {
        const ScreenVert v[3] = {sv[0], sv[k], sv[k + 1]};
        Impl::setupTriangle(v, prim, area, cfg, out);
      }
    }
  });
  im.chunkBase.assign(numChunks + 1, 0);
  for (std::size_t c = 0; c < numChunks; ++c) {
    im.chunkBase[c + 1] = im.chunkBase[c] + im.chunks[c].tris.size();
    const RasterStats& s = im.chunks[c].stats;
    st.culledFace += s.culledFace;
    st.culledFrustum += s.culledFrustum;
    st.clipped += s.clipped;
    st.degenerate += s.degenerate;
    st.culledNoPixel += s.culledNoPixel;
  }
  const std::size_t numSetup = im.chunkBase[numChunks];
  st.trianglesBinned = numSetup;
  st.msTransformSetup = watch.ms();

  // ---- 3. Binning, in submission order ------------------------------------------------
  watch.restart();
  const int TW = cfg.tileWidth(), TH = cfg.tileRows();
  const int tilesX = (view.width + TW - 1) / TW, tilesY = (view.height + TH - 1) / TH;
  const std::size_t numTiles = static_cast<std::size_t>(tilesX) * tilesY;
  st.width = view.width;
  st.height = view.height;
  st.tilesX = tilesX;
  st.tilesY = tilesY;
  st.tileWidth = TW;
  st.tileHeight = TH;
  // Pixel to tile index by multiplication: floor(n / d) = (n * ceil(2^32 / d)) >> 32
  // exactly for 0 <= n < 2^16 and d < 2^16 (the error n (m d - 2^32) / (d 2^32) is
  // below 2^-16 < 1/d); pixel coordinates are below 16384 and tiles at most 256.
  // (Four integer divisions per triangle, in each of the two binning passes, were
  // half of the binning time.) minPx, minPy >= 0: they are clamped to the area.
  const std::uint64_t invTW = ((std::uint64_t(1) << 32) + TW - 1) / TW, invTH = ((std::uint64_t(1) << 32) + TH - 1) / TH;
  const auto tileX = [invTW](std::int16_t px) { return static_cast<int>((static_cast<std::uint64_t>(px) * invTW) >> 32); };
  const auto tileY = [invTH](std::int16_t py) { return static_cast<int>((static_cast<std::uint64_t>(py) * invTH) >> 32); };
  im.bins.build(numTiles, numChunks, [&](std::size_t c, auto&& sink) {
    for (const SetupTri& t : im.chunks[c].tris) {
      const int tx0 = tileX(t.minPx), tx1 = tileX(t.maxPx), ty0 = tileY(t.minPy), ty1 = tileY(t.maxPy);
      for (int ty = ty0; ty <= ty1; ++ty)
        for (int tx = tx0; tx <= tx1; ++tx) sink(static_cast<std::size_t>(ty) * tilesX + tx, &t);
    }
  });
  st.binEntries = im.bins.size();
  st.maxTrisPerTile = static_cast<std::uint32_t>(im.bins.largestBin());
  st.meanTrisPerTile = numTiles ? static_cast<double>(st.binEntries) / numTiles : 0.0;
  st.overlapFactor = numSetup ? static_cast<double>(st.binEntries) / static_cast<double>(numSetup) : 0.0;
  st.binBytes = im.bins.bytes();
  const std::size_t tilePixels = static_cast<std::size_t>(TW) * TH;
  // A resolver that reads no primitive ids (a shadow map's depth) gets a pass that
  // keeps none: 4 bytes a pixel less tile buffer (8 -> 4, 12 -> 8 with a second
  // layer), and on the SIMD paths one load and one store fewer per group of pixels.
  const bool keepPrim = resolver.needsPrimitiveIds();
  st.tileBufferBytes = tilePixels * (sizeof(float) + (keepPrim ? sizeof(std::uint32_t) : 0) +
                                     (cfg.secondDepth ? sizeof(float) : 0));
  st.msBinning = watch.ms();

  // ---- 4. Per-tile rasterization and resolve ----------------------------------------
  watch.restart();
  im.scratch.prepare();
  im.scratch.forEach([](Scratch& s) {
    s.msRaster = s.msResolve = 0.0;
    s.ranTiles = false;
  });
  const bool conservative = cfg.conservative, twoLayers = cfg.secondDepth;
  const SimdPath simd = selectSimdPath();  // the span loops' instruction set; the bits do not depend on it
  // The tiles meeting `area` (all of them without a scissor), on the image's grid.
  const int atx0 = area.x0 / TW, aty0 = area.y0 / TH;
  const int atx1 = area.empty() ? atx0 : (area.x1 + TW - 1) / TW, aty1 = area.empty() ? aty0 : (area.y1 + TH - 1) / TH;
  const int areaTilesX = atx1 - atx0;
  const std::size_t areaTiles = static_cast<std::size_t>(areaTilesX) * static_cast<std::size_t>(aty1 - aty0);
  im.tileCounts.assign(areaTiles, FragmentCounts{});
  parallelFor(0, areaTiles, 1, [&](std::size_t areaTile) {
    const std::size_t tile = static_cast<std::size_t>(aty0 + static_cast<int>(areaTile / areaTilesX)) * tilesX +
                             static_cast<std::size_t>(atx0 + static_cast<int>(areaTile % areaTilesX));
    Scratch& s = im.scratch.local();
    if (s.depth.size() < tilePixels + kTilePad) s.depth.resize(tilePixels + kTilePad);
    if (keepPrim && s.prim.size() < tilePixels + kTilePad) s.prim.resize(tilePixels + kTilePad);
    if (twoLayers && s.depth2.size() < tilePixels) s.depth2.resize(tilePixels);
    s.ranTiles = true;
    FragmentCounts& fc = im.tileCounts[areaTile];
    const Stopwatch tileWatch;
    const int tx = static_cast<int>(tile % tilesX), ty = static_cast<int>(tile / tilesX);
    const int x0 = tx * TW, y0 = ty * TH;
    const int x1 = std::min(x0 + TW, view.width), y1 = std::min(y0 + TH, view.height);
    const int w = x1 - x0, h = y1 - y0;
    float* depth = s.depth.data();
    std::uint32_t* prim = keepPrim ? s.prim.data() : nullptr;
    std::fill_n(depth, static_cast<std::size_t>(w) * h, 0.0f);
    if (keepPrim) std::fill_n(prim, static_cast<std::size_t>(w) * h, kNoPrim);
    float* depth2 = nullptr;
    if (twoLayers) {
      depth2 = s.depth2.data();
      std::fill_n(depth2, static_cast<std::size_t>(w) * h, 0.0f);
    }
    // The set-up triangles a tile lists are scattered over every chunk's output
    // (several MB for a dense mesh), and the first load of each missed the cache:
    // fetch a few entries ahead.
    const std::span<const SetupTri* const> bin = im.bins.bin(tile);
    const auto drawBin = [&]<bool kTwo, bool kPrim>() {
      constexpr std::size_t kAhead = 8;
      for (std::size_t i = 0; i < bin.size(); ++i) {
        if (i + kAhead < bin.size()) {
          const char* ahead = reinterpret_cast<const char*>(bin[i + kAhead]);
          __builtin_prefetch(ahead);
          __builtin_prefetch(ahead + sizeof(SetupTri) - 1);
        }
        rasterizeInTile<kTwo, kPrim>(*bin[i], conservative, x0, y0, x1, y1, w, depth, prim, depth2, simd, fc);
      }
    };
    if (twoLayers && keepPrim)
      drawBin.template operator()<true, true>();
    else if (twoLayers)
      drawBin.template operator()<true, false>();
    else if (keepPrim)
      drawBin.template operator()<false, true>();
    else
      drawBin.template operator()<false, false>();
    const double msRaster = tileWatch.ms();
    if (!cfg.scissor) {
      resolver.resolveTile(TileView{x0, y0, w, h, w, depth, prim, depth2});
    } else {
      const int cx0 = std::max(x0, area.x0), cy0 = std::max(y0, area.y0);
      const int cx1 = std::min(x1, area.x1), cy1 = std::min(y1, area.y1);
      const std::size_t off = static_cast<std::size_t>(cy0 - y0) * w + static_cast<std::size_t>(cx0 - x0);
      resolver.resolveTile(TileView{cx0, cy0, cx1 - cx0, cy1 - cy0, w, depth + off, prim ? prim + off : nullptr,
                                    depth2 ? depth2 + off : nullptr});
    }
    const double msTotal = tileWatch.ms();
    s.msRaster += msRaster;
    s.msResolve += msTotal - msRaster;
  });
  const double wall = watch.ms();
  double cpuRaster = 0.0, cpuResolve = 0.0;
  im.scratch.forEach([&](const Scratch& s) {
    cpuRaster += s.msRaster;
    cpuResolve += s.msResolve;
  });
  const double cpu = cpuRaster + cpuResolve;
  st.msRaster = cpu > 0.0 ? wall * cpuRaster / cpu : wall;
  st.msResolve = cpu > 0.0 ? wall * cpuResolve / cpu : 0.0;
  im.scratch.forEach([&](const Scratch& s) {
    if (s.ranTiles) st.threadBusyMs.push_back(s.msRaster + s.msResolve);
  });
  st.msTileWall = wall;
  // Exact counters, summed in tile order.
  st.tilesDrawn = areaTiles;
  for (std::size_t a = 0; a < areaTiles; ++a) {
    const std::size_t tile = static_cast<std::size_t>(aty0 + static_cast<int>(a / areaTilesX)) * tilesX +
                             static_cast<std::size_t>(atx0 + static_cast<int>(a % areaTilesX));
    const FragmentCounts& fc = im.tileCounts[a];
    st.fragmentsTested += fc.tested;
    st.fragmentsWritten += fc.written;
    st.maxTileFragments = std::max(st.maxTileFragments, fc.tested);
    const std::uint64_t n = im.bins.bin(tile).size();
    int b = 0;
    while (b + 1 < kTileHistogramBins && (std::uint64_t(1) << b) <= n) ++b;  // n in [2^(b-1), 2^b - 1]
    ++st.trisPerTileHistogram[b];
  }
  st.tileImbalance = st.fragmentsTested && areaTiles
                         ? static_cast<double>(st.maxTileFragments) * static_cast<double>(areaTiles) /
                               static_cast<double>(st.fragmentsTested)
                         : 0.0;
  stats_ = st;
}

}  // namespace penumbra
