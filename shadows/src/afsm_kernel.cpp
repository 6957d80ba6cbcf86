// afsm step 3: the pair kernel and the per-tile loop over (triangle, receiver)
// pairs (afsm_internal.h; the reasoning is in afsm.cpp, step 3).
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>

#if defined(__x86_64__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "afsm_internal.h"
#include "penumbra/core/error.h"

namespace penumbra::afsm {

namespace {

/// A triangle's influence box for the receiver scan, in the receivers' float image
/// coordinates (see testTiles).
struct InfluenceBox {
  float invTz, a0, a1, b0, b1, wx, wy;
};

/// flags[i] = 1 where receiver rc[i] lies in T's influence region for its own depth,
/// else 0: the region of the tile's deepest receiver narrowed to this receiver's
/// depth, widened by the light's half-extent x (1/z_t - 1/z). Slack of 1e-4 relative
/// covers the float rounding of a, b and invZ. (A receiver in front of T gets a
/// negative widening; the caller's depth test rejects it whether or not this does.)
/// One loop of float operations without branches, which the compiler vectorises
/// (the base path; AVX2 makes them by hand, influenceBitsAvx2): three quarters of the
/// receivers scanned fail it, unpredictably, and as a branch per receiver the scan
/// was a quarter of afsm's time on the dragon. The same operations per lane on every
/// path, so every path flags the same receivers.
[[gnu::always_inline]] inline void influenceFlagsBody(const Receiver* __restrict rc, std::size_t n,
                                                      const InfluenceBox& B, std::uint8_t* __restrict flags) {
  const InfluenceBox b = B;
  for (std::size_t i = 0; i < n; ++i) {
    const float ra = rc[i].a, rb = rc[i].b;
    const float kw = (b.invTz - rc[i].invZ) * 1.0001f;
    const float slackA = 1e-4f * (std::abs(ra) + 1e-6f), slackB = 1e-4f * (std::abs(rb) + 1e-6f);
    const bool out = (ra < b.a0 - b.wx * kw - slackA) | (ra > b.a1 + b.wx * kw + slackA) |
                     (rb < b.b0 - b.wy * kw - slackB) | (rb > b.b1 + b.wy * kw + slackB);
    flags[i] = static_cast<std::uint8_t>(!out);
  }
}
/// Bit j of the result is flags[j] (0 or 1), for j < n <= 64.
std::uint64_t packFlags(const std::uint8_t* flags, std::size_t n) {
  std::uint64_t m = 0;
  std::size_t j = 0;
#if defined(__SSE2__)
  const __m128i zero = _mm_setzero_si128();
  for (; j + 16 <= n; j += 16) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(flags + j));
    m |= static_cast<std::uint64_t>(static_cast<std::uint32_t>(_mm_movemask_epi8(_mm_sub_epi8(zero, v)))) << j;
  }
#endif
  for (; j < n; ++j) m |= static_cast<std::uint64_t>(flags[j]) << j;
  return m;
}

/// The scan's result as bits: bit i % 64 of words[i / 64] is influenceFlagsBody's
/// flag of receiver i < n <= kMaxScan; the bits beyond n are 0.
constexpr std::size_t kMaxScan = 256;
void influenceBitsBase(const Receiver* rc, std::size_t n, const InfluenceBox& b, std::uint64_t* words) {
  std::uint8_t flags[kMaxScan];
  influenceFlagsBody(rc, n, b, flags);
  for (std::size_t w0 = 0; w0 < n; w0 += 64) words[w0 / 64] = packFlags(flags + w0, std::min<std::size_t>(64, n - w0));
}
#if defined(__x86_64__)
/// The movemask of 8 receivers loaded as below has receiver kLaneOf[j] in bit j.
constexpr int kLaneOf[8] = {0, 2, 4, 6, 1, 3, 5, 7};
constexpr std::array<std::uint8_t, 256> kUnshuffle = [] {
  std::array<std::uint8_t, 256> t{};
  for (int m = 0; m < 256; ++m)
    for (int j = 0; j < 8; ++j) t[m] |= static_cast<std::uint8_t>(((m >> j) & 1) << kLaneOf[j]);
  return t;
}();
/// influenceFlagsBody's operations, 8 receivers at a time, straight into bits: the
/// compiler's vectorisation of the byte loop took 32 receivers a step and left rows
/// shorter than that (most of them: a row of a small triangle's box holds a few
/// cells of about four receivers) to its scalar loop. The same float operations per
/// receiver (no contraction; |x| as the sign bit cleared; a NaN compares false, as
/// there), so every path flags the same receivers.
PENUMBRA_TARGET_AVX2 void influenceBitsAvx2(const Receiver* rc, std::size_t n, const InfluenceBox& B,
                                            std::uint64_t* words) {
  static_assert(sizeof(Receiver) == 16 && offsetof(Receiver, a) == 0 && offsetof(Receiver, b) == 4 &&
                offsetof(Receiver, invZ) == 8);
  const __m256 invTz = _mm256_set1_ps(B.invTz), a0 = _mm256_set1_ps(B.a0), a1 = _mm256_set1_ps(B.a1);
  const __m256 b0 = _mm256_set1_ps(B.b0), b1 = _mm256_set1_ps(B.b1), wx = _mm256_set1_ps(B.wx),
               wy = _mm256_set1_ps(B.wy);
  const __m256 widen = _mm256_set1_ps(1.0001f), slack = _mm256_set1_ps(1e-4f), floor = _mm256_set1_ps(1e-6f);
  const __m256 magnitude = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff));
  for (std::size_t w = 0; w < (n + 63) / 64; ++w) words[w] = 0;
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    // Two receivers (a, b, 1/z, pixel) per register; unpack and shuffle give a, b
    // and 1/z of receivers 0 2 4 6 | 1 3 5 7 (kLaneOf).
    const float* p = reinterpret_cast<const float*>(rc + i);
    const __m256 r0 = _mm256_loadu_ps(p), r1 = _mm256_loadu_ps(p + 8), r2 = _mm256_loadu_ps(p + 16),
                 r3 = _mm256_loadu_ps(p + 24);
    const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);
    const __m256 t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
    const __m256 ra = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
    const __m256 rb = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
    const __m256 iz = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
    const __m256 kw = _mm256_mul_ps(_mm256_sub_ps(invTz, iz), widen);
    const __m256 slackA = _mm256_mul_ps(slack, _mm256_add_ps(_mm256_and_ps(ra, magnitude), floor));
    const __m256 slackB = _mm256_mul_ps(slack, _mm256_add_ps(_mm256_and_ps(rb, magnitude), floor));
    const __m256 ex = _mm256_mul_ps(wx, kw), ey = _mm256_mul_ps(wy, kw);
    const __m256 out = _mm256_or_ps(
        _mm256_or_ps(_mm256_cmp_ps(ra, _mm256_sub_ps(_mm256_sub_ps(a0, ex), slackA), _CMP_LT_OQ),
                     _mm256_cmp_ps(ra, _mm256_add_ps(_mm256_add_ps(a1, ex), slackA), _CMP_GT_OQ)),
        _mm256_or_ps(_mm256_cmp_ps(rb, _mm256_sub_ps(_mm256_sub_ps(b0, ey), slackB), _CMP_LT_OQ),
                     _mm256_cmp_ps(rb, _mm256_add_ps(_mm256_add_ps(b1, ey), slackB), _CMP_GT_OQ)));
    const int in = _mm256_movemask_ps(out) ^ 0xff;
    words[i / 64] |= static_cast<std::uint64_t>(kUnshuffle[static_cast<std::size_t>(in)]) << (i % 64);
  }
  if (i < n) {  // the last few, as the base path makes them
    std::uint8_t flags[16];  // (n - i < 8; 16 for the compiler, which cannot see that)
    influenceFlagsBody(rc + i, n - i, B, flags);
    words[i / 64] |= packFlags(flags, n - i) << (i % 64);
  }
}
#endif

using InfluenceBits = void (*)(const Receiver*, std::size_t, const InfluenceBox&, std::uint64_t*);
InfluenceBits influenceBitsFor(SimdPath path) {
#if defined(__x86_64__)
  if (path == SimdPath::Avx2) return influenceBitsAvx2;
#endif
  (void)path;
  return influenceBitsBase;
}

}  // namespace

namespace {

/// A pair's polygon projected from the receiver onto the light's plane z = 0, and
/// its bounds.
struct Projected {
  double qx[8], qy[8];
  int n = 0;
  double bx0, bx1, by0, by1;
};

/// mask |= the AND of the n table rows (lutRow: each word XOR its flip), limited to
/// the samples by S.lutFull's words (a complemented row's last word has bits beyond
/// them).
[[gnu::always_inline]] inline void orLutRows(const LutRow* rows, int n, const SampleTable& S,
                                             std::span<std::uint64_t> mask) {
  const int words = S.words;
  for (int k = 0; k < words; ++k) {
    std::uint64_t acc = S.lutFull[k];
    for (int l = 0; l < n; ++l) acc &= rows[l].row[k] ^ rows[l].flip;
    mask[k] |= acc;
  }
}

/// A pair's samples blocked by the polygon with edge lines `lines` (inside >= 0) and
/// light-plane bounds bx0..by1.
void blockPair(const Line* lines, int n, double bx0, double bx1, double by0, double by1, const SampleTable& S,
               TestKind kind, std::span<std::uint64_t> mask) {
  if (kind == TestKind::Lut) {
    // The AND of the edges' table rows, ORed into the mask; an edge whose half-plane
    // misses the light blocks nothing.
    LutRow rows[8];
    for (int l = 0; l < n; ++l)
      if (!(rows[l] = lutRow(S, lines[l])).row) return;
    orLutRows(rows, n, S, mask);
    return;
  }
  // Exact: candidate samples are those whose strata meet the projected bounds.
  int c0, c1, r0, r1;
  if (!strataRange(S, bx0, bx1, by0, by1, c0, c1, r0, r1)) return;
  blockInside(S, lines, n, c0, c1, r0, r1, mask);
}

/// Whether the projected bounds miss the light's samples.
[[gnu::always_inline]] inline bool missesLight(double bx0, double bx1, double by0, double by1, double maxX,
                                               double maxY) {
  return (bx1 < -maxX) | (bx0 > maxX) | (by1 < -maxY) | (by0 > maxY);
}

/// The edge lines of the projected polygon q[0..n) (inside >= 0): each edge plane
/// through o meets z = 0 in the line through the projected edge, oriented by the
/// polygon's signed area, which is returned (0: seen edge-on from o). The one formula
/// of the single pairs and the batches' lanes.
[[gnu::always_inline]] inline double edgeLines(int n, const double* qx, const double* qy, double* A, double* B,
                                               double* C) {
  double area = 0.0;
  for (int k = 0; k < n; ++k) {
    const int k1 = k + 1 == n ? 0 : k + 1;
    area += qx[k] * qy[k1] - qx[k1] * qy[k];
  }
  const double sg = area > 0.0 ? 1.0 : -1.0;
  for (int k = 0; k < n; ++k) {
    const int k1 = k + 1 == n ? 0 : k + 1;
    const double dx = qx[k1] - qx[k], dy = qy[k1] - qy[k];
    A[k] = -dy * sg;
    B[k] = dx * sg;
    C[k] = (dy * qx[k] - dx * qy[k]) * sg;
  }
  return area;
}

/// The rest of a pair's test once its polygon is projected: the light test, the edge
/// lines, and the samples inside them.
void finishPair(const Projected& P, const SampleTable& S, TestKind kind, std::span<std::uint64_t> mask) {
  if (missesLight(P.bx0, P.bx1, P.by0, P.by1, S.maxX, S.maxY)) return;
  double A[8], B[8], C[8];
  if (edgeLines(P.n, P.qx, P.qy, A, B, C) == 0.0) return;
  Line lines[8];
  for (int k = 0; k < P.n; ++k) lines[k] = {A[k], B[k], C[k]};
  blockPair(lines, P.n, P.bx0, P.bx1, P.by0, P.by1, S, kind, mask);
}

/// Projects vertex (px, py, pz) from o onto z = 0 and grows the bounds: the one
/// formula of every path (scalar pairs and the batches' lanes).
[[gnu::always_inline]] inline void projectVertex(double ox, double oy, double oz, double px, double py, double pz,
                                                 double& qx, double& qy, double& bx0, double& bx1, double& by0,
                                                 double& by1) {
  const double f = oz / (oz - pz);
  qx = ox + (px - ox) * f;
  qy = oy + (py - oy) * f;
  bx0 = std::min(bx0, qx);
  bx1 = std::max(bx1, qx);
  by0 = std::min(by0, qy);
  by1 = std::max(by1, qy);
}

}  // namespace

void testPair(const TriLS& T, const glm::dvec3& o, const SampleTable& S, TestKind kind, std::span<std::uint64_t> mask) {
  // Only the part of T between the light's plane and the receiver (0 < z < o.z) can
  // meet a segment o -> s, so T is clipped to that slab first. The blocked samples
  // are then exactly those inside every edge plane through o of the clipped polygon:
  // a half-plane per edge in the light's plane (the polygon projected from o).
  glm::dvec3 poly[8], tmp[8];
  int n = 3;
  poly[0] = T.v[0];
  poly[1] = T.v[1];
  poly[2] = T.v[2];
  const double zLo = 1e-9 * o.z, zHi = o.z * (1.0 - 1e-7);
  auto clip = [&](double bound, bool keepBelow) {
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const glm::dvec3 &a = poly[i], &b = poly[(i + 1) % n];
      const bool ina = keepBelow ? a.z <= bound : a.z >= bound, inb = keepBelow ? b.z <= bound : b.z >= bound;
      if (ina) tmp[m++] = a;
      if (ina != inb) {
        // From the inside vertex towards the outside one (shared edges give the same point).
        const glm::dvec3& in = ina ? a : b;
        const glm::dvec3& out = ina ? b : a;
        tmp[m++] = in + (out - in) * ((bound - in.z) / (out.z - in.z));
      }
    }
    std::copy(tmp, tmp + m, poly);
    n = m;
  };
  if (std::max({T.v[0].z, T.v[1].z, T.v[2].z}) > zHi) clip(zHi, true);
  // (Every vertex: the first clip may have produced a fourth, and missing one that
  // lies behind the light's plane once let a floor crossing it block whole masks.)
  if (n >= 3 && std::any_of(poly, poly + n, [&](const glm::dvec3& v) { return v.z < zLo; })) clip(zLo, false);
  if (n < 3) return;
  Projected P;
  P.n = n;
  P.bx0 = 1e300, P.bx1 = -1e300, P.by0 = 1e300, P.by1 = -1e300;
  for (int k = 0; k < n; ++k)
    projectVertex(o.x, o.y, o.z, poly[k].x, poly[k].y, poly[k].z, P.qx[k], P.qy[k], P.bx0, P.bx1, P.by0, P.by1);
  finishPair(P, S, kind, mask);
}

namespace {

/// The batch's projection, lane by lane: the same operations as testPair's on every
/// lane, vectorised by the compiler (the three divisions and the bounds' chains of
/// one pair overlap those of the others). clip[j] is set where T must be clipped to
/// the lane's slab; those lanes' other outputs are not used.
struct Batch {
  static constexpr int kSize = 16;
  /// The lanes the batch's kernels make for n used ones: whole groups of four (one
  /// AVX2 vector of doubles), so a triangle's last, partial batch costs its groups,
  /// not all 16 lanes. The lanes past n hold an earlier batch's receivers, or zeros,
  /// and their results are ignored.
  [[nodiscard]] static constexpr int groupLanes(int n) { return (n + 3) / 4 * 4; }
  double ox[kSize], oy[kSize], oz[kSize];
  double qx[3][kSize], qy[3][kSize], bx0[kSize], bx1[kSize], by0[kSize], by1[kSize];
  double lA[3][kSize], lB[3][kSize], lC[3][kSize];  // finishPair's lines
  // (8 bytes, as the doubles: one vector width for the whole loop.) skip: the
  // triangle misses the light or is seen edge-on, as in finishPair.
  std::int64_t clip[kSize], skip[kSize];
  // strataBatch's output (exact test, rect strata): strataRange of the lane's bounds,
  // and whether it found any strata.
  std::int32_t c0[kSize], c1[kSize], r0[kSize], r1[kSize], strata[kSize];
  // lutBatch's output (lut test): each edge's table row as lutRow gives it, encoded
  // as its index in the stored table, plus kFlipped if it is complemented (lutRow's
  // flip), or kNoRow (the half-plane holds none of the light: nothing blocked) or
  // kFullRow (it holds all of it).
  static constexpr std::int32_t kNoRow = -1, kFullRow = -2, kFlipped = 1 << 30;
  std::int32_t lutRow[3][kSize];
  std::int64_t lutFlip[3][kSize];  // lutRow's flip: -1 (all ones) where kFlipped is set, else 0
  // The lut test's pairs to apply (orLut, after the batch's loop): the lane and its
  // receiver's mask.
  int lutLanes = 0;
  int lutLane[kSize];
  std::uint64_t* lutMask[kSize];
  /// Queues lane j's lut test into `mask` for orLut, unless an edge's half-plane
  /// holds none of the light (then the pair blocks nothing).
  void addLutLane(int j, std::uint64_t* mask) {
    if (lutRow[0][j] == kNoRow || lutRow[1][j] == kNoRow || lutRow[2][j] == kNoRow) return;
    lutLane[lutLanes] = j;
    lutMask[lutLanes++] = mask;
  }
  // cullBatch's output (deep triangles): onLightSide and outsideLightPyramid of the
  // lane's receiver.
  std::int64_t plane[kSize], pyramid[kSize];
};
[[gnu::always_inline]] inline void projectBatchBody(const TriLS& T, double maxX, double maxY, Batch& B, int n) {
  const double v0x = T.v[0].x, v0y = T.v[0].y, v0z = T.v[0].z, v1x = T.v[1].x, v1y = T.v[1].y, v1z = T.v[1].z,
               v2x = T.v[2].x, v2y = T.v[2].y, v2z = T.v[2].z;
  const double zMax = std::max({v0z, v1z, v2z});
  // The used lanes' groups of four (Batch::groupLanes).
  const int lanes = Batch::groupLanes(n);
  for (int j = 0; j < lanes; ++j) {
    const double ox = B.ox[j], oy = B.oy[j], oz = B.oz[j];
    const double zLo = 1e-9 * oz, zHi = oz * (1.0 - 1e-7);
    // testPair's two clip conditions: the largest depth beyond zHi, any vertex in
    // front of zLo (each vertex, as testPair's any_of: a minimum would hide the others
    // behind a NaN first vertex).
    B.clip[j] = static_cast<std::int64_t>((zMax > zHi) | (v0z < zLo) | (v1z < zLo) | (v2z < zLo));
    double bx0 = 1e300, bx1 = -1e300, by0 = 1e300, by1 = -1e300, qx, qy;
    projectVertex(ox, oy, oz, v0x, v0y, v0z, qx, qy, bx0, bx1, by0, by1);
    B.qx[0][j] = qx, B.qy[0][j] = qy;
    projectVertex(ox, oy, oz, v1x, v1y, v1z, qx, qy, bx0, bx1, by0, by1);
    B.qx[1][j] = qx, B.qy[1][j] = qy;
    projectVertex(ox, oy, oz, v2x, v2y, v2z, qx, qy, bx0, bx1, by0, by1);
    B.qx[2][j] = qx, B.qy[2][j] = qy;
    B.bx0[j] = bx0, B.bx1[j] = bx1, B.by0[j] = by0, B.by1[j] = by1;
    // finishPair's steps, by the same functions.
    const double q[2][3] = {{B.qx[0][j], B.qx[1][j], B.qx[2][j]}, {B.qy[0][j], B.qy[1][j], B.qy[2][j]}};
    double A[3], Bl[3], C[3];
    const double area = edgeLines(3, q[0], q[1], A, Bl, C);
    B.skip[j] = static_cast<std::int64_t>(missesLight(bx0, bx1, by0, by1, maxX, maxY) | (area == 0.0));
    for (int k = 0; k < 3; ++k) B.lA[k][j] = A[k], B.lB[k][j] = Bl[k], B.lC[k][j] = C[k];
  }
}
void projectBatchBase(const TriLS& T, double maxX, double maxY, Batch& B, int n) {
  projectBatchBody(T, maxX, maxY, B, n);
}

/// A deep triangle's per-receiver culls (afsm_triangles.cpp: onLightSide for one
/// point, outsideLightPyramid), lane by lane: the same operations on every lane, as
/// those functions make them (glm::dot's order, the maxima, the tolerances), without
/// their early exits, which change no result. Vectorised by the compiler: as a branch
/// per receiver they were 4% of Sponza's samples.
[[gnu::always_inline]] inline void cullBatchBody(const TriLS& T, double X, double Y, Batch& B, int n) {
  const double nx = T.n.x, ny = T.n.y, nz = T.n.z, d = T.d, side = T.lightSide, tol = T.tol(), scale = T.scale;
  const bool sided = T.lightSide != 0;
  const double px[3] = {T.v[0].x, T.v[1].x, T.v[2].x}, py[3] = {T.v[0].y, T.v[1].y, T.v[2].y};
  const double pz[3] = {T.v[0].z, T.v[1].z, T.v[2].z};
  const int lanes = Batch::groupLanes(n);
  for (int j = 0; j < lanes; ++j) {
    const double ox = B.ox[j], oy = B.oy[j], oz = B.oz[j];
    const double oScale = std::max(std::max(std::abs(ox), std::abs(oy)), std::abs(oz));
    const double s = ((nx * ox + ny * oy) + nz * oz - d) * side;
    B.plane[j] = static_cast<std::int64_t>(sided & (s > tol + 1e-7 * oScale));
    const double eps = 1e-9 * (oScale + X + Y) * scale;
    bool outXp = true, outXm = true, outYp = true, outYm = true;
    for (int k = 0; k < 3; ++k) {
      outXp &= oz * (px[k] - X) - (ox - X) * pz[k] > eps;
      outXm &= oz * (px[k] + X) - (ox + X) * pz[k] < -eps;
      outYp &= oz * (py[k] - Y) - (oy - Y) * pz[k] > eps;
      outYm &= oz * (py[k] + Y) - (oy + Y) * pz[k] < -eps;
    }
    B.pyramid[j] = static_cast<std::int64_t>(outXp | outXm | outYp | outYm);
  }
}
void cullBatchBase(const TriLS& T, double X, double Y, Batch& B, int n) { cullBatchBody(T, X, Y, B, n); }
#if defined(__x86_64__)
PENUMBRA_TARGET_AVX2 void projectBatchAvx2(const TriLS& T, double maxX, double maxY, Batch& B, int n) {
  projectBatchBody(T, maxX, maxY, B, n);
}
PENUMBRA_TARGET_AVX2 void cullBatchAvx2(const TriLS& T, double X, double Y, Batch& B, int n) {
  cullBatchBody(T, X, Y, B, n);
}
#endif

/// lutRow of each lane's three edges (lanes not used, clipped or skipped get values
/// that are not used). The base path calls it; the AVX2 path makes the same operations
/// four lanes at a time, with lutRow's and diamondAngle's branches (on the quadrant
/// and the offset's range, unpredictable from edge to edge) as selects.
void lutBatchBase(const SampleTable& S, Batch& B, int n) {
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < n; ++j) {
      const LutRow r = lutRow(S, {B.lA[k][j], B.lB[k][j], B.lC[k][j]});
      B.lutRow[k][j] = !r.row                      ? Batch::kNoRow
                       : r.row == S.lutFull.data() ? Batch::kFullRow
                                                   : static_cast<std::int32_t>((r.row - S.lut.data()) / S.words) +
                                                         (r.flip ? Batch::kFlipped : 0);
      B.lutFlip[k][j] = r.row && r.flip ? -1 : 0;
    }
}
#if defined(__x86_64__)
/// A 4-lane double mask (each lane all ones or all zeros) as 4 int32 lanes.
PENUMBRA_TARGET_AVX2 inline __m128i narrow(__m256d m) {
  return _mm256_castsi256_si128(
      _mm256_permutevar8x32_epi32(_mm256_castpd_si256(m), _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6)));
}
PENUMBRA_TARGET_AVX2 void lutBatchAvx2(const SampleTable& S, Batch& B, int n) {
  const int lanes = Batch::groupLanes(n);
  const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0), signBit = _mm256_set1_pd(-0.0);
  const __m256d hx = _mm256_set1_pd(S.hx), hy = _mm256_set1_pd(S.hy);
  const __m256d angles = _mm256_set1_pd(static_cast<double>(S.lutAngles));
  const __m256d offsets = _mm256_set1_pd(static_cast<double>(S.lutOffsets));
  const __m128i noRow = _mm_set1_epi32(Batch::kNoRow), fullRow = _mm_set1_epi32(Batch::kFullRow);
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < lanes; j += 4) {
      const __m256d A = _mm256_loadu_pd(B.lA[k] + j), Bl = _mm256_loadu_pd(B.lB[k] + j);
      const __m256d C = _mm256_loadu_pd(B.lC[k] + j);
      // lutRow: a = A hx, b = B hy, len = |a| + |b|, d = -C / len.
      const __m256d a = _mm256_mul_pd(A, hx), b = _mm256_mul_pd(Bl, hy);
      const __m256d len = _mm256_add_pd(_mm256_andnot_pd(signBit, a), _mm256_andnot_pd(signBit, b));
      const __m256d d = _mm256_div_pd(_mm256_xor_pd(C, signBit), len);
      // diamondAngle(a, b): t = b / (|a| + |b|), then t, 4 + t or 2 - t by quadrant.
      const __m256d t = _mm256_div_pd(b, len);
      const __m256d aNonNeg = _mm256_cmp_pd(a, zero, _CMP_GE_OQ), bNonNeg = _mm256_cmp_pd(b, zero, _CMP_GE_OQ);
      const __m256d right = _mm256_blendv_pd(_mm256_add_pd(_mm256_set1_pd(4.0), t), t, bNonNeg);
      const __m256d angle = _mm256_blendv_pd(_mm256_sub_pd(_mm256_set1_pd(2.0), t), right, aNonNeg);
      __m128i ti = _mm256_cvttpd_epi32(_mm256_mul_pd(_mm256_mul_pd(angle, _mm256_set1_pd(0.25)), angles));
      __m128i di = _mm256_cvttpd_epi32(_mm256_mul_pd(_mm256_mul_pd(_mm256_add_pd(d, one), _mm256_set1_pd(0.5)), offsets));
      ti = _mm_min_epi32(_mm_max_epi32(ti, _mm_setzero_si128()), _mm_set1_epi32(S.lutAngles - 1));
      di = _mm_min_epi32(_mm_max_epi32(di, _mm_setzero_si128()), _mm_set1_epi32(S.lutOffsets - 1));
      // The second half of the angles: bin ti - stored, offset bin offsets - 1 - di, flipped.
      const __m128i flipped = _mm_cmpgt_epi32(ti, _mm_set1_epi32(S.lutStoredAngles - 1));
      ti = _mm_sub_epi32(ti, _mm_and_si128(flipped, _mm_set1_epi32(S.lutStoredAngles)));
      di = _mm_blendv_epi8(di, _mm_sub_epi32(_mm_set1_epi32(S.lutOffsets - 1), di), flipped);
      __m128i row = _mm_add_epi32(_mm_mullo_epi32(ti, _mm_set1_epi32(S.lutOffsets)), di);
      row = _mm_or_si128(row, _mm_and_si128(flipped, _mm_set1_epi32(Batch::kFlipped)));
      // (where the row becomes none or the full one below, the flip is not read)
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(B.lutFlip[k] + j), _mm256_cvtepi32_epi64(flipped));
      // Then, in lutRow's order of precedence (last applied here, first there): d < -1
      // the whole light, d > 1 none of it, and len not positive (or NaN) by C's sign.
      row = _mm_blendv_epi8(row, fullRow, narrow(_mm256_cmp_pd(d, _mm256_set1_pd(-1.0), _CMP_LT_OQ)));
      row = _mm_blendv_epi8(row, noRow, narrow(_mm256_cmp_pd(d, one, _CMP_GT_OQ)));
      const __m128i byC = _mm_blendv_epi8(noRow, fullRow, narrow(_mm256_cmp_pd(C, zero, _CMP_GE_OQ)));
      row = _mm_blendv_epi8(byC, row, narrow(_mm256_cmp_pd(len, zero, _CMP_GT_OQ)));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(B.lutRow[k] + j), row);
    }
}
#endif

/// strataRange for every lane of the batch (lanes not used, clipped or skipped get
/// values that are not used). The base path calls it per lane; the AVX2 path makes
/// the same operations four lanes at a time: strataRange's floors, as a branch per
/// bound on the rounding and the clamps, were the costliest part of the pair loop on
/// the dragon. Only for rect strata (S.rectStrata), where strataRange computes.
void strataBatchBase(const SampleTable& S, Batch& B, int n) {
  for (int j = 0; j < n; ++j) {
    int c0, c1, r0, r1;
    B.strata[j] = strataRange(S, B.bx0[j], B.bx1[j], B.by0[j], B.by1[j], c0, c1, r0, r1);
    B.c0[j] = c0, B.c1[j] = c1, B.r0[j] = r0, B.r1[j] = r1;
  }
}
#if defined(__x86_64__)
/// strataRange's cell(t, n, ifNaN) then its max/min with the full range, four lanes:
/// t = bound * inv -+ 1e-9 (each rounded, as there), floor(clamp(t + 1/2, -1, 2) n)
/// (exact: |v| <= 2n; clamp as max and min is std::clamp for every non-NaN t, and
/// -1 and 2 have no signed zero). A NaN t is replaced by -10 (low bounds: cell 0 after
/// the clamp, as ifNaN = 0) or 10 (high bounds: 2n, which the min with n - 1 turns into
/// ifNaN = n - 1), so the result is strataRange's.
PENUMBRA_TARGET_AVX2 inline __m128i strataCells(__m256d bound, double inv, double eps, int n, bool high) {
  const __m256d t = _mm256_add_pd(_mm256_mul_pd(bound, _mm256_set1_pd(inv)), _mm256_set1_pd(eps));
  const __m256d tSafe = _mm256_blendv_pd(t, _mm256_set1_pd(high ? 10.0 : -10.0), _mm256_cmp_pd(t, t, _CMP_UNORD_Q));
  const __m256d c = _mm256_min_pd(_mm256_max_pd(_mm256_add_pd(tSafe, _mm256_set1_pd(0.5)), _mm256_set1_pd(-1.0)),
                                  _mm256_set1_pd(2.0));
  const __m256d v = _mm256_mul_pd(c, _mm256_set1_pd(static_cast<double>(n)));
  const __m128i cell = _mm256_cvttpd_epi32(_mm256_round_pd(v, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC));
  return high ? _mm_min_epi32(cell, _mm_set1_epi32(n - 1)) : _mm_max_epi32(cell, _mm_setzero_si128());
}
PENUMBRA_TARGET_AVX2 void strataBatchAvx2(const SampleTable& S, Batch& B, int n) {
  const int lanes = Batch::groupLanes(n);
  for (int j = 0; j < lanes; j += 4) {
    // strataRange's "- 1e-9" is a subtraction; adding -1e-9 rounds the same.
    const __m128i c0 = strataCells(_mm256_loadu_pd(B.bx0 + j), S.invW, -1e-9, S.cols, false);
    const __m128i c1 = strataCells(_mm256_loadu_pd(B.bx1 + j), S.invW, 1e-9, S.cols, true);
    const __m128i r0 = strataCells(_mm256_loadu_pd(B.by0 + j), S.invH, -1e-9, S.rows, false);
    const __m128i r1 = strataCells(_mm256_loadu_pd(B.by1 + j), S.invH, 1e-9, S.rows, true);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(B.c0 + j), c0);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(B.c1 + j), c1);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(B.r0 + j), r0);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(B.r1 + j), r1);
    // c0 <= c1 && r0 <= r1 as 1 / 0.
    const __m128i none = _mm_or_si128(_mm_cmpgt_epi32(c0, c1), _mm_cmpgt_epi32(r0, r1));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(B.strata + j), _mm_add_epi32(none, _mm_set1_epi32(1)));
  }
}
#endif

/// Edge l's table row of lane j (Batch::lutRow and lutFlip decoded; not kNoRow).
[[gnu::always_inline]] inline LutRow lutRowOf(const SampleTable& S, const Batch& B, int l, int j) {
  const std::int32_t r = B.lutRow[l][j];
  if (r == Batch::kFullRow) return {S.lutFull.data()};
  return {S.lut.data() + static_cast<std::size_t>(r & ~Batch::kFlipped) * S.words,
          static_cast<std::uint64_t>(B.lutFlip[l][j])};
}

/// blockPair's lut test for the batch's lut lanes: each one's mask |= the AND of its
/// three edges' rows (orLutRows).
void orLutBase(const SampleTable& S, Batch& B) {
  for (int q = 0; q < B.lutLanes; ++q) {
    const int j = B.lutLane[q];
    const LutRow rows[3] = {lutRowOf(S, B, 0, j), lutRowOf(S, B, 1, j), lutRowOf(S, B, 2, j)};
    orLutRows(rows, 3, S, std::span<std::uint64_t>(B.lutMask[q], static_cast<std::size_t>(S.words)));
  }
}
#if defined(__x86_64__)
/// The same, 256 samples a step, for masks of whole 256-bit vectors (else the base
/// path's loop). The same bits: the same ANDs, XORs and OR, wider.
PENUMBRA_TARGET_AVX2 void orLutAvx2(const SampleTable& S, Batch& B) {
  if (S.n % 256 != 0) return orLutBase(S, B);  // (then the full row's words are all ones)
  const int words = S.words;
  for (int q = 0; q < B.lutLanes; ++q) {
    const int j = B.lutLane[q];
    const LutRow r0 = lutRowOf(S, B, 0, j), r1 = lutRowOf(S, B, 1, j), r2 = lutRowOf(S, B, 2, j);
    // (the full row's flip is 0: the lane's lutFlip, not read, may not be)
    const __m256i f0 = _mm256_set1_epi64x(static_cast<long long>(r0.flip));
    const __m256i f1 = _mm256_set1_epi64x(static_cast<long long>(r1.flip));
    const __m256i f2 = _mm256_set1_epi64x(static_cast<long long>(r2.flip));
    std::uint64_t* m = B.lutMask[q];
    for (int k = 0; k < words; k += 4) {
      const __m256i a0 = _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(r0.row + k)), f0);
      const __m256i a1 = _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(r1.row + k)), f1);
      const __m256i a2 = _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(r2.row + k)), f2);
      __m256i* out = reinterpret_cast<__m256i*>(m + k);
      _mm256_storeu_si256(out, _mm256_or_si256(_mm256_loadu_si256(out), _mm256_and_si256(_mm256_and_si256(a0, a1), a2)));
    }
  }
}
#endif

/// The batch's steps on one path: the AVX2 builds on the AVX2 path, the baseline
/// builds (or, for strataBatch and lutBatch, the scalar functions per lane) otherwise.
struct BatchKernels {
  // (n: the lanes used, from 0.)
  void (*project)(const TriLS&, double, double, Batch&, int n);
  void (*strata)(const SampleTable&, Batch&, int n);
  void (*lut)(const SampleTable&, Batch&, int n);
  void (*cull)(const TriLS&, double, double, Batch&, int n);
  void (*orLut)(const SampleTable&, Batch&);
};
BatchKernels batchKernelsFor(SimdPath path) {
#if defined(__x86_64__)
  if (path == SimdPath::Avx2) return {projectBatchAvx2, strataBatchAvx2, lutBatchAvx2, cullBatchAvx2, orLutAvx2};
#endif
  (void)path;
  return {projectBatchBase, strataBatchBase, lutBatchBase, cullBatchBase, orLutBase};
}

}  // namespace

void batchStrataRanges(const SampleTable& S, SimdPath path, const double* x0, const double* x1, const double* y0,
                       const double* y1, int n, std::int32_t (*out)[5]) {
  PENUMBRA_CHECK(n >= 0 && n <= Batch::kSize && S.rectStrata, "n ", n, ", rect strata ", S.rectStrata);
  Batch B{};
  std::copy_n(x0, n, B.bx0), std::copy_n(x1, n, B.bx1), std::copy_n(y0, n, B.by0), std::copy_n(y1, n, B.by1);
  batchKernelsFor(path).strata(S, B, n);
  for (int j = 0; j < n; ++j) {
    out[j][0] = B.c0[j], out[j][1] = B.c1[j], out[j][2] = B.r0[j], out[j][3] = B.r1[j];
    out[j][4] = B.strata[j];
  }
}

void batchCulls(const TriLS& T, const SampleTable& S, SimdPath path, const glm::dvec3* os, int n,
                std::int32_t (*out)[2]) {
  PENUMBRA_CHECK(n >= 0 && n <= Batch::kSize, "n ", n);
  Batch B{};
  for (int j = 0; j < n; ++j) B.ox[j] = os[j].x, B.oy[j] = os[j].y, B.oz[j] = os[j].z;
  batchKernelsFor(path).cull(T, S.maxX, S.maxY, B, n);
  for (int j = 0; j < n; ++j) out[j][0] = static_cast<std::int32_t>(B.plane[j]), out[j][1] = static_cast<std::int32_t>(B.pyramid[j]);
}

void batchLutMasks(const SampleTable& S, SimdPath path, const Line (*lines)[3], int n, std::uint64_t* masks) {
  PENUMBRA_CHECK(n >= 0 && n <= Batch::kSize && !S.lut.empty(), "n ", n, ", table rows ", S.lut.size());
  Batch B{};
  for (int j = 0; j < n; ++j)
    for (int k = 0; k < 3; ++k) B.lA[k][j] = lines[j][k].A, B.lB[k][j] = lines[j][k].B, B.lC[k][j] = lines[j][k].C;
  const BatchKernels kernels = batchKernelsFor(path);
  kernels.lut(S, B, n);
  for (int j = 0; j < n; ++j) B.addLutLane(j, masks + static_cast<std::size_t>(j) * S.words);  // as testTiles
  kernels.orLut(S, B);
}

void batchLutRows(const SampleTable& S, SimdPath path, const Line (*lines)[3], int n, std::int32_t (*out)[16]) {
  PENUMBRA_CHECK(n >= 0 && n <= Batch::kSize && !S.lut.empty(), "n ", n, ", table rows ", S.lut.size());
  Batch B{};
  for (int j = 0; j < n; ++j)
    for (int k = 0; k < 3; ++k) B.lA[k][j] = lines[j][k].A, B.lB[k][j] = lines[j][k].B, B.lC[k][j] = lines[j][k].C;
  batchKernelsFor(path).lut(S, B, n);
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < n; ++j) {
      out[k][j] = B.lutRow[k][j];
      // orLut reads the flip from lutFlip, for the rows in the table.
      PENUMBRA_CHECK(out[k][j] < 0 || B.lutFlip[k][j] == ((out[k][j] & Batch::kFlipped) ? -1 : 0), "lane ", j,
                     " edge ", k, ": row ", out[k][j], ", flip ", B.lutFlip[k][j]);
    }
}

void influenceBits(SimdPath path, const Receiver* rc, std::size_t n, const float (&box)[7], std::uint64_t* words) {
  PENUMBRA_CHECK(n <= kMaxScan, "n ", n);
  influenceBitsFor(path)(rc, n, InfluenceBox{box[0], box[1], box[2], box[3], box[4], box[5], box[6]}, words);
}

void testTiles(const std::vector<TriLS>& tris, const ReceiverGrid& grid, const OrderedBins<std::uint32_t>& bins,
               const ViewSampleBuffer& view, const LightFrame& frame, const SampleTable& S, TestKind kind, double wx,
               double wy, std::span<std::uint64_t> masks, int wordsPerMask, PairCounts& counts,
               std::vector<float>* testsPerPixel) {
  const std::span<const Receiver> receivers = grid.cells.entries();
  const float wxf = static_cast<float>(wx), wyf = static_cast<float>(wy);
  const int G = grid.G;
  const SimdPath simd = selectSimdPath();
  const InfluenceBits influenceBits = influenceBitsFor(simd);
  const BatchKernels batch = batchKernelsFor(simd);
  // The exact test's strata ranges for a whole batch at once (rect strata only: for
  // other lights strataRange takes every stratum, which blockPair does itself).
  const bool batchStrata = kind == TestKind::Exact && S.rectStrata;
  // ... and their sample tests by one call per batch (blockInsideTriangles: rows of a
  // multiple of four samples, every N > 1 of a rect light).
  const bool laneTests = batchStrata && S.cols % 4 == 0;
  static_assert(detail::TriangleLanes::kMax >= Batch::kSize);
  constexpr std::size_t kScanBlock = kMaxScan;
  PerThread<PairCounts> tally;
  struct Origins {
    std::vector<glm::dvec3> o;
    std::vector<std::uint8_t> made;
    // 1 once the receiver's mask was found full: later triangles skip it in the scan
    // itself, without reading its mask (in Sponza 41 M of the 96 M flagged pairs
    // found a full mask, each after the depth test and, for deep triangles, the culls).
    std::vector<std::uint8_t> full;
  };
  PerThread<Origins> originsOf([&] { return Origins{std::vector<glm::dvec3>(grid.largestTile), {}}; });
  tally.prepare();
  originsOf.prepare();
  auto maskOf = [&](std::size_t entry) {
    return std::span<std::uint64_t>(masks.data() + entry * wordsPerMask, static_cast<std::size_t>(wordsPerMask));
  };
  // One task per tile: each receiver belongs to one tile, so each mask is written
  // by one task.
  // The tiles with work, the most first (bin entries times receivers, ties in tile
  // order): the tasks' sizes vary by orders of magnitude, and a large one started
  // last leaves the other workers idle at the chunk's end. Each tile owns its
  // receivers' masks, so the order changes no result.
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order;
  for (std::size_t t = 0; t < grid.tiles.size(); ++t) {
    if (!grid.tiles[t].used() || bins.bin(t).empty()) continue;
    const int tx = static_cast<int>(t % grid.tilesX), ty = static_cast<int>(t / grid.tilesX);
    const int cx0 = tx * kTileCells, cx1 = std::min(G, cx0 + kTileCells);
    std::size_t held = 0;
    for (int cy = ty * kTileCells; cy < std::min(G, (ty + 1) * kTileCells); ++cy)
      held += grid.cells.binStart(static_cast<std::size_t>(cy) * G + cx1) -
              grid.cells.binStart(static_cast<std::size_t>(cy) * G + cx0);
    order.emplace_back(static_cast<std::uint64_t>(bins.bin(t).size()) * held, static_cast<std::uint32_t>(t));
  }
  std::sort(order.begin(), order.end(), [](const auto& l, const auto& r) {
    return l.first != r.first ? l.first > r.first : l.second < r.second;
  });
  parallelFor(0, order.size(), 1, [&](std::size_t task) {
    const std::size_t t = order[task].second;
    PairCounts& k = tally.local();
    std::uint64_t flagWords[kScanBlock / 64];
    const int tx = static_cast<int>(t % grid.tilesX), ty = static_cast<int>(t / grid.tilesX);
    const int cx0 = tx * kTileCells, cy0 = ty * kTileCells;
    const int cx1 = std::min(G, cx0 + kTileCells), cy1 = std::min(G, cy0 + kTileCells);
    // The tile's ray origins, made when a receiver first passes an influence box
    // (most never do: three quarters of the dragon's are outside it) and kept for the
    // tile's other triangles of this chunk (a later chunk makes them again). Receiver
    // e of cell row cy has slot e - rowShift[cy - cy0] (each row's receivers are
    // contiguous in the grid).
    Origins& origins = originsOf.local();
    std::ptrdiff_t rowShift[kTileCells];
    std::size_t filled = 0;
    for (int cy = cy0; cy < cy1; ++cy) {
      const std::size_t e0 = grid.cells.binStart(static_cast<std::size_t>(cy) * G + cx0);
      const std::size_t e1 = grid.cells.binStart(static_cast<std::size_t>(cy) * G + cx1);
      rowShift[cy - cy0] = static_cast<std::ptrdiff_t>(e0) - static_cast<std::ptrdiff_t>(filled);
      filled += e1 - e0;
    }
    PENUMBRA_CHECK(filled <= origins.o.size(), "tile ", t, " holds ", filled, " receivers, more than the ",
                   origins.o.size(), " of the largest tile");
    origins.made.assign(filled, 0);
    origins.full.assign(filled, 0);
    auto slotOf = [&](std::size_t e, int cy) {
      return static_cast<std::size_t>(static_cast<std::ptrdiff_t>(e) - rowShift[cy - cy0]);
    };
    auto originOf = [&](std::size_t e, int cy) -> const glm::dvec3& {
      const std::size_t slot = slotOf(e, cy);
      if (!origins.made[slot]) {
        origins.o[slot] = receiverOrigin(view, frame, receivers[e].pixel);
        origins.made[slot] = 1;
      }
      return origins.o[slot];
    };
    // The pairs of a triangle go through testPair's steps in batches of receivers:
    // the projections lane by lane (projectBatch), the strata ranges (strataBatch,
    // exact) or the edges' table rows (lutBatch, lut) lane by lane, then each pair's
    // samples on their own.
    Batch B{};
    std::size_t batchEntry[Batch::kSize];
    int batched = 0;
    detail::TriangleLanes lanes;
    auto flush = [&](const TriLS& T) {
      if (batched == 0) return;
      int tested = 0;  // lanes of the exact test
      if (T.deep) batch.cull(T, S.maxX, S.maxY, B, batched);
      batch.project(T, S.maxX, S.maxY, B, batched);
      if (batchStrata) batch.strata(S, B, batched);
      if (kind == TestKind::Lut) batch.lut(S, B, batched);
      for (int j = 0; j < batched; ++j) {
        if (T.deep) {  // the tile's culls again, for this receiver alone
          if (B.plane[j]) {
            ++k.planeSkips;
            continue;
          }
          if (B.pyramid[j]) {
            ++k.pyramidSkips;
            continue;
          }
        }
        ++k.tests;
        if (testsPerPixel) (*testsPerPixel)[receivers[batchEntry[j]].pixel] += 1.0f;
        const std::span<std::uint64_t> mask = maskOf(batchEntry[j]);
        if (B.clip[j]) {
          testPair(T, glm::dvec3(B.ox[j], B.oy[j], B.oz[j]), S, kind, mask);
          continue;
        }
        if (B.skip[j] || (batchStrata && !B.strata[j])) continue;
        if (kind == TestKind::Lut) {  // blockPair's lut test from the batch's rows, after the loop (orLut)
          B.addLutLane(j, mask.data());
          continue;
        }
        if (laneTests) {  // blockPair's exact test, after the loop, for all such lanes at once
          detail::TriangleLanes::Lane& lane = lanes.lane[tested++];
          for (int l = 0; l < 3; ++l) {
            lane.A[l] = static_cast<float>(B.lA[l][j]);
            lane.B[l] = static_cast<float>(B.lB[l][j]);
            lane.C[l] = static_cast<float>(B.lC[l][j]);
          }
          lane.c0 = B.c0[j], lane.c1 = B.c1[j], lane.r0 = B.r0[j], lane.r1 = B.r1[j];
          lane.mask = mask.data();
          continue;
        }
        const Line lines[3] = {{B.lA[0][j], B.lB[0][j], B.lC[0][j]},
                               {B.lA[1][j], B.lB[1][j], B.lC[1][j]},
                               {B.lA[2][j], B.lB[2][j], B.lC[2][j]}};
        if (batchStrata)
          blockInside(S, lines, 3, B.c0[j], B.c1[j], B.r0[j], B.r1[j], mask);  // blockPair's exact test
        else
          blockPair(lines, 3, B.bx0[j], B.bx1[j], B.by0[j], B.by1[j], S, kind, mask);
      }
      // (Each lane is another receiver, so no lane's test reads another's mask.)
      if (tested > 0) blockInsideTriangles(S, lanes, tested);
      if (B.lutLanes > 0) batch.orLut(S, B);
      B.lutLanes = 0;
      batched = 0;
    };
    for (const std::uint32_t i : bins.bin(t)) {
      const TriLS& T = tris[i];
      double ta0, ta1, tb0, tb1;
      influenceRange(T, grid.tiles[t].zmax(), wx, wy, ta0, ta1, tb0, tb1);
      // Clamped to the grid first (see binInfluenceRegions), then to the tile.
      const int x0 = std::max(cx0, grid.cellX(ta0)), x1 = std::min(cx1 - 1, grid.cellX(ta1));
      const int y0 = std::max(cy0, grid.cellY(tb0)), y1 = std::min(cy1 - 1, grid.cellY(tb1));
      const InfluenceBox box{1.0f / T.zmin, T.a0, T.a1, T.b0, T.b1, wxf, wyf};
      // A row of cells holds its receivers contiguously: one scan per row, in blocks,
      // then the flagged receivers in order, 64 at a time as the set bits of a word.
      for (int cy = y0; cy <= y1; ++cy) {
        const std::size_t r0 = grid.cells.binStart(static_cast<std::size_t>(cy) * G + x0);
        const std::size_t r1 = grid.cells.binStart(static_cast<std::size_t>(cy) * G + x1 + 1);
        for (std::size_t b0 = r0; b0 < r1; b0 += kScanBlock) {
          const std::size_t nb = std::min(kScanBlock, r1 - b0);
          influenceBits(receivers.data() + b0, nb, box, flagWords);
          const std::uint8_t* fullOf = origins.full.data() + slotOf(b0, cy);
          for (std::size_t w0 = 0; w0 < nb; w0 += 64) {
            const std::size_t nw = std::min<std::size_t>(64, nb - w0);
            const std::uint64_t flagged = flagWords[w0 / 64], known = packFlags(fullOf + w0, nw);
            k.fullSkips += static_cast<std::uint64_t>(std::popcount(flagged & known));
            for (std::uint64_t bits = flagged & ~known; bits; bits &= bits - 1) {
              const std::size_t e = b0 + w0 + static_cast<std::size_t>(std::countr_zero(bits));
              // A full mask first: no test can change it (see Origins::full).
              const std::span<std::uint64_t> mask = maskOf(e);
              if (allSamplesSet(S, mask)) {
                ++k.fullSkips;
                origins.full[slotOf(e, cy)] = 1;
                continue;
              }
              const glm::dvec3& o = originOf(e, cy);
              if (o.z <= T.zmin) continue;  // in front of the whole triangle
              // (A deep triangle's per-receiver culls, and the tests' count, are the
              // batch's: flush.)
              B.ox[batched] = o.x, B.oy[batched] = o.y, B.oz[batched] = o.z;
              batchEntry[batched] = e;
              if (++batched == Batch::kSize) flush(T);
            }
          }
        }
      }
      flush(T);  // before the next triangle's full-mask checks read these masks
    }
  });
  tally.forEach([&](const PairCounts& k) {
    counts.tests += k.tests;
    counts.fullSkips += k.fullSkips;
    counts.planeSkips += k.planeSkips;
    counts.pyramidSkips += k.pyramidSkips;
  });
}

}  // namespace penumbra::afsm
