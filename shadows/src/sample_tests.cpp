#include "sample_tests.h"

#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"

namespace penumbra::detail {

/// The table's mask for half-plane l. Lines are normalised to L1 length 1 in the
/// light's normalised coordinates (X, Y in [-1, 1]), so that a X + b Y >= d with
/// d in [-1, 1] covers every line that crosses the light; outside that range the
/// answer is all or nothing. Indexing uses the diamond angle: no atan2 or sqrt.
LutRow lutRow(const SampleTable& S, const Line& l) {
  const double a = l.A * S.hx, b = l.B * S.hy;
  const double len = std::abs(a) + std::abs(b);
  if (!(len > 0.0)) return {l.C >= 0.0 ? S.lutFull.data() : nullptr};
  const double d = -l.C / len;  // (a/len) X + (b/len) Y >= d
  if (d > 1.0) return {};
  if (d < -1.0) return {S.lutFull.data()};
  // Both indices are finite and in range here except where the angle or d is NaN
  // (a or b infinite with the other one too, or C NaN): a NaN takes index 0, as the
  // AVX2 batch's conversion and clamp give it (a NaN cast to int would be undefined).
  // (An infinite a alone gives angle 2 or 4, b alone 1 or 3: in range.)
  const double angle = diamondAngle(a, b) * 0.25 * S.lutAngles, offset = (d + 1.0) * 0.5 * S.lutOffsets;
  int ti = std::clamp(angle == angle ? static_cast<int>(angle) : 0, 0, S.lutAngles - 1);
  int di = std::clamp(offset == offset ? static_cast<int>(offset) : 0, 0, S.lutOffsets - 1);
  std::uint64_t flip = 0;
  if (ti >= S.lutStoredAngles) {  // the opposite bin's mirrored row, complemented
    ti -= S.lutStoredAngles;
    di = S.lutOffsets - 1 - di;
    flip = ~0ull;
  }
  return {S.lut.data() + (static_cast<std::size_t>(ti) * S.lutOffsets + di) * S.words, flip};
}

void buildLut(SampleTable& S) {
  // Bin t + lutAngles / 2's centre direction is bin t's negated (diamondDirection of
  // p + 2; exactly, for a power-of-two count), and offset bin j's centre is bin
  // lutOffsets - 1 - j's negated: so with an even count, the second half's rows are
  // the first half's complemented (lutRow), and half the table is stored.
  S.lutFull.assign(static_cast<std::size_t>(S.words), ~0ull);
  S.lutFull.back() = lastWordBits(S);
  S.lutStoredAngles = lutStoredAngles(S.lutAngles);
  S.lut.assign(static_cast<std::size_t>(S.lutStoredAngles) * S.lutOffsets * S.words, 0ull);
  parallelFor(0, static_cast<std::size_t>(S.lutStoredAngles), 1, [&](std::size_t angle) {
    const int ti = static_cast<int>(angle);
    double ca, sb;
    diamondDirection((ti + 0.5) * 4.0 / S.lutAngles, ca, sb);
    for (int di = 0; di < S.lutOffsets; ++di) {
      const double d = -1.0 + (di + 0.5) * 2.0 / S.lutOffsets;
      std::uint64_t* m = S.lut.data() + (static_cast<std::size_t>(ti) * S.lutOffsets + di) * S.words;
      for (int i = 0; i < S.n; ++i)
        if (ca * (S.x[i] / S.hx) + sb * (S.y[i] / S.hy) >= d) m[i >> 6] |= 1ull << (i & 63);
    }
  });
}


void prepareSampleTable(const LightSampleSet& set, const Emitter& light, int lutAngles, int lutOffsets, SampleTable& S) {
  S.n = set.count();
  S.words = (S.n + 63) / 64;
  S.cols = set.columns();
  S.rows = set.rows();
  // Padded to a multiple of 4, and 4 more: the AVX2 rows load 8 samples from the
  // start of a group of 4, so the last group reads 4 beyond it (masked out).
  const std::size_t padded = (S.n + 3) / 4 * 4 + 4;
  S.x.assign(padded, 0.0f);
  S.y.assign(padded, 0.0f);
  S.maxX = S.maxY = 0.0;
  for (int i = 0; i < S.n; ++i) {
    const glm::dvec2 q = LightSampleSet::mapToLightPlane(light, glm::dvec2(set.uv()[i]));
    S.x[i] = static_cast<float>(q.x);
    S.y[i] = static_cast<float>(q.y);
    S.maxX = std::max(S.maxX, std::abs(static_cast<double>(S.x[i])));
    S.maxY = std::max(S.maxY, std::abs(static_cast<double>(S.y[i])));
  }
  // blockInside's early-out takes rows of a power of two of at most 64 samples, so
  // that a 64-bit word holds whole rows.
  PENUMBRA_CHECK(S.cols >= 1 && S.cols <= 64 && (S.cols & (S.cols - 1)) == 0 && S.cols * S.rows == S.n,
                 "sample grid ", S.cols, " x ", S.rows, " for N = ", S.n);
  S.rowRepeat = S.cols == 64 ? 1ull : ~0ull / ((1ull << S.cols) - 1ull);
  S.rectStrata = light.shape == EmitterShape::Rect && S.n > 1;
  S.w = light.size.x;
  S.h = light.size.y;
  S.invW = 1.0 / S.w;  // +inf for a light of no width: x * invW is then +-inf or NaN, as x / w was
  S.invH = 1.0 / S.h;
  S.hx = light.shape == EmitterShape::Rect ? 0.5 * light.size.x : light.shape == EmitterShape::Disk ? light.size.x : 1.0;
  S.hy = light.shape == EmitterShape::Rect ? 0.5 * light.size.y : light.shape == EmitterShape::Disk ? light.size.x : 1.0;
  if (!(S.hx > 0.0)) S.hx = 1.0;
  if (!(S.hy > 0.0)) S.hy = 1.0;
  S.simd = selectSimdPath();
  S.lutAngles = lutAngles;
  S.lutOffsets = lutOffsets;
  S.lutStoredAngles = 0;
  S.lut.clear();
  S.lutFull.clear();
  if (lutAngles > 0) buildLut(S);
}

namespace {

/// The lines in single precision, as every path tests them.
struct LinesF {
  float A[8], B[8], C[8];
  int n;
};

/// The number of lines a kernel tests: kLines when it is fixed at compile time (3, a
/// triangle's: the loop over lines unrolled), else L.n.
template <int kLines>
[[gnu::always_inline]] inline int lineCount(const LinesF& L) {
  return kLines > 0 ? kLines : L.n;
}

/// Samples [i0, i1] (one row, i0 a multiple of the group), one at a time.
template <int kLines>
void insideScalar(const SampleTable& S, const LinesF& L, int i0, int i1, std::span<std::uint64_t> mask) {
  const int nl = lineCount<kLines>(L);
  for (int i = i0; i <= i1; ++i) {
    bool in = true;
    for (int l = 0; l < nl && in; ++l) in = (L.A[l] * S.x[i] + L.B[l] * S.y[i]) + L.C[l] >= 0.0f;
    if (in) mask[static_cast<std::size_t>(i) >> 6] |= 1ull << (i & 63);
  }
}

#if defined(__SSE2__)
/// Samples [i0, i1], four at a time (i0 a multiple of 4, i1 + 1 - i0 too): a group
/// of four never straddles a 64-bit word.
template <int kLines>
[[gnu::always_inline]] inline void insideSse2(const SampleTable& S, const LinesF& L, int i0, int i1,
                                              std::span<std::uint64_t> mask) {
  const int nl = lineCount<kLines>(L);
  const __m128 zero = _mm_setzero_ps();
  for (int i = i0; i + 3 <= i1; i += 4) {
    const __m128 sx = _mm_loadu_ps(&S.x[i]), sy = _mm_loadu_ps(&S.y[i]);
    __m128 in = _mm_cmpge_ps(
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(L.A[0]), sx), _mm_mul_ps(_mm_set1_ps(L.B[0]), sy)), _mm_set1_ps(L.C[0])),
        zero);
    for (int l = 1; l < nl; ++l)
      in = _mm_and_ps(in, _mm_cmpge_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(L.A[l]), sx),
                                                             _mm_mul_ps(_mm_set1_ps(L.B[l]), sy)),
                                                  _mm_set1_ps(L.C[l])),
                                       zero));
    mask[static_cast<std::size_t>(i) >> 6] |= static_cast<std::uint64_t>(_mm_movemask_ps(in)) << (i & 63);
  }
}
#endif

/// Rows r0..r1 of the sample grid, samples [c0, c1] of each row (offsets within the
/// row; whole groups for the vector paths), by one path. One call per pair, so that
/// the lines are broadcast once rather than once per row.
template <void (*Inside)(const SampleTable&, const LinesF&, int, int, std::span<std::uint64_t>)>
[[gnu::always_inline]] inline void insideRows(const SampleTable& S, const LinesF& L, int r0, int r1, int c0, int c1,
                                              std::span<std::uint64_t> mask) {
  for (int r = r0; r <= r1; ++r) Inside(S, L, r * S.cols + c0, r * S.cols + c1, mask);
}
#if defined(__x86_64__) || defined(__i386__)
/// The AVX2 rows' test of eight samples against nl lines: bit k set where sample k
/// is inside all of them.
[[gnu::always_inline]] PENUMBRA_TARGET_AVX2 inline std::uint64_t insideBits(const __m256* A, const __m256* B,
                                                                           const __m256* C, int nl, __m256 sx,
                                                                           __m256 sy) {
  const __m256 zero = _mm256_setzero_ps();
  __m256 in = _mm256_cmp_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(A[0], sx), _mm256_mul_ps(B[0], sy)), C[0]), zero,
                            _CMP_GE_OQ);
  for (int l = 1; l < nl; ++l)
    in = _mm256_and_ps(in, _mm256_cmp_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(A[l], sx), _mm256_mul_ps(B[l], sy)),
                                                       C[l]),
                                         zero, _CMP_GE_OQ));
  return static_cast<std::uint64_t>(_mm256_movemask_ps(in));
}

/// insideRows on the AVX2 path: samples [c0, c1] of rows r0..r1 (c0 a multiple of 4,
/// c1 + 1 - c0 too), eight at a time from c0, the lanes beyond c1 tested and masked
/// out (S.x and S.y are padded for the last row's), the same operations per lane as
/// insideSse2 (separate multiplies and adds, an ordered >= compare: the target
/// attribute enables AVX2 only, not FMA, so nothing is fused), so the same bits.
/// The lines are broadcast once for all rows; a row's 4, 8, 12 or 16 candidates
/// (N = 256) take one or two steps and no four-wide remainder, whose branch
/// mispredicted.
template <int kLines>
PENUMBRA_TARGET_AVX2 void insideRowsAvx2(const SampleTable& S, const LinesF& L, int r0, int r1, int c0, int c1,
                                         std::span<std::uint64_t> mask) {
  const int nl = lineCount<kLines>(L);
  constexpr int kMax = kLines > 0 ? kLines : 8;
  __m256 A[kMax], B[kMax], C[kMax];
  for (int l = 0; l < nl; ++l) A[l] = _mm256_set1_ps(L.A[l]), B[l] = _mm256_set1_ps(L.B[l]), C[l] = _mm256_set1_ps(L.C[l]);
  const float* const xs = S.x.data();
  const float* const ys = S.y.data();
  std::uint64_t* const m = mask.data();
  const int len = c1 - c0 + 1, cols = S.cols;
  for (int r = r0; r <= r1; ++r)
    for (int off = 0; off < len; off += 8) {
      const int i = r * cols + c0 + off;
      const int valid = std::min(len - off, 8);
      const std::uint64_t bits = insideBits(A, B, C, nl, _mm256_loadu_ps(xs + i), _mm256_loadu_ps(ys + i)) & ((1ull << valid) - 1ull);
      // The valid lanes never cross into the next word: rows hold a power of two of at
      // most 64 samples (prepareSampleTable), so a row's candidates end in its word.
      // A step may start 4 lanes before a word's end, but its lanes beyond are masked
      // off: the next word (another receiver's mask, perhaps another thread's) is not
      // touched.
      m[static_cast<std::size_t>(i) >> 6] |= bits << (i & 63);
    }
}
#endif

/// Whether every candidate sample (columns [g0, g1] of rows [r0, r1]) is already set
/// in `mask`: then the tests have nothing to do, as they can only set candidates. In
/// Sponza (afsm, N = 256) that is so for 47% of the pairs that reach the tests, 30% on
/// the bunny: a receiver in a penumbra collects the same blocked samples from many
/// small occluders. (Over the widened groups, which the tests may set: in float, a
/// sample rounded onto a stratum's edge can test inside a polygon whose bounds exclude
/// its stratum.) Rows hold a power of two of at most 64 samples (every supported N;
/// see prepareSampleTable), so a word holds 64 / cols whole rows and its candidates
/// are the columns' bits repeated every cols bits, within the rows' span: one AND per
/// word, no branch per row (which mispredicted).
[[gnu::always_inline]] inline bool candidatesSet(const SampleTable& S, int g0, int g1, int r0, int r1,
                                                 std::span<const std::uint64_t> mask) {
  const int cols = S.cols, len = g1 - g0 + 1;
  const std::uint64_t colBits = (len == 64 ? ~0ull : (1ull << len) - 1ull) << g0;
  const std::uint64_t repeated = colBits * S.rowRepeat;
  const int b0 = r0 * cols, b1 = (r1 + 1) * cols;  // the candidate rows' bits [b0, b1)
  std::uint64_t missing = 0;
  for (int k = b0 >> 6; k <= (b1 - 1) >> 6; ++k) {
    const int lo = std::max(b0 - 64 * k, 0), hi = std::min(b1 - 64 * k, 64);
    const std::uint64_t span = (hi == 64 ? ~0ull : (1ull << hi) - 1ull) & ~((1ull << lo) - 1ull);
    missing |= repeated & span & ~mask[static_cast<std::size_t>(k)];
  }
  return missing == 0;
}

/// The tests of one path and line count.
template <int kLines>
void insideByPath(const SampleTable& S, const LinesF& L, int r0, int r1, int i0, int i1, std::span<std::uint64_t> mask) {
  switch (S.simd) {
#if defined(__x86_64__) || defined(__i386__)
    case SimdPath::Avx2: insideRowsAvx2<kLines>(S, L, r0, r1, i0, i1, mask); break;
#endif
#if defined(__SSE2__)
    case SimdPath::Sse2: insideRows<insideSse2<kLines>>(S, L, r0, r1, i0, i1, mask); break;
#endif
    default: insideRows<insideScalar<kLines>>(S, L, r0, r1, i0, i1, mask); break;
  }
}

}  // namespace

void blockInside(const SampleTable& S, const Line* lines, int nl, int c0, int c1, int r0, int r1,
                 std::span<std::uint64_t> mask) {
  LinesF L;
  L.n = nl;
  for (int l = 0; l < nl; ++l) {
    L.A[l] = static_cast<float>(lines[l].A);
    L.B[l] = static_cast<float>(lines[l].B);
    L.C[l] = static_cast<float>(lines[l].C);
  }
  // Rows of the sample grid hold a multiple of four samples for every N > 1; the
  // samples tested are the strata columns widened to whole groups of four (extra
  // samples are tested exactly too, so they add only samples that are inside), the
  // same set on every path, which keeps the paths' masks identical. Otherwise whole
  // rows are tested. (Groups of eight, which test more samples, were 2% faster in
  // Sponza and 1.5% slower on the dragon, bench_samples, before the AVX2 rows lost
  // their four-wide remainder.)
  const bool groups = S.cols % 4 == 0;
  if (!groups) {
    c0 = 0;
    c1 = S.cols - 1;
  }
  const int g0 = groups ? (c0 / 4) * 4 : c0, g1 = groups ? (c1 / 4) * 4 + 3 : c1;
  if (candidatesSet(S, g0, g1, r0, r1, mask)) return;
  if (!groups) {
    insideRows<insideScalar<0>>(S, L, r0, r1, g0, g1, mask);
    return;
  }
  if (nl == 3)  // a triangle not clipped to the receiver's slab: the lines' loop unrolled
    insideByPath<3>(S, L, r0, r1, g0, g1, mask);
  else
    insideByPath<0>(S, L, r0, r1, g0, g1, mask);
}

namespace {

/// blockInsideTriangles on one path: each lane as blockInside would test it (rows of
/// a multiple of four samples: the caller checks), without a call, a dispatch and a
/// rounding of the lines per lane.
template <void (*Rows)(const SampleTable&, const LinesF&, int, int, int, int, std::span<std::uint64_t>)>
[[gnu::always_inline]] inline void trianglesBody(const SampleTable& S, const TriangleLanes& T, int count) {
  const std::size_t words = static_cast<std::size_t>(S.words);
  for (int j = 0; j < count; ++j) {
    const TriangleLanes::Lane& t = T.lane[j];
    const std::span<std::uint64_t> mask(t.mask, words);
    const int g0 = (t.c0 / 4) * 4, g1 = (t.c1 / 4) * 4 + 3;
    if (candidatesSet(S, g0, g1, t.r0, t.r1, mask)) continue;
    LinesF L;
    L.n = 3;
    for (int l = 0; l < 3; ++l) L.A[l] = t.A[l], L.B[l] = t.B[l], L.C[l] = t.C[l];
    Rows(S, L, t.r0, t.r1, g0, g1, mask);
  }
}
void trianglesScalar(const SampleTable& S, const TriangleLanes& T, int count) {
  trianglesBody<insideRows<insideScalar<3>>>(S, T, count);
}
#if defined(__SSE2__)
void trianglesSse2(const SampleTable& S, const TriangleLanes& T, int count) {
  trianglesBody<insideRows<insideSse2<3>>>(S, T, count);
}
#endif
#if defined(__x86_64__) || defined(__i386__)
PENUMBRA_TARGET_AVX2 void trianglesAvx2(const SampleTable& S, const TriangleLanes& T, int count) {
  trianglesBody<insideRowsAvx2<3>>(S, T, count);
}
#endif

}  // namespace

void blockInsideTriangles(const SampleTable& S, const TriangleLanes& lanes, int count) {
  PENUMBRA_CHECK(S.cols % 4 == 0 && count <= TriangleLanes::kMax, "triangle lanes: ", count, " lanes, rows of ", S.cols,
                 " samples");
  switch (S.simd) {
#if defined(__x86_64__) || defined(__i386__)
    case SimdPath::Avx2: trianglesAvx2(S, lanes, count); break;
#endif
#if defined(__SSE2__)
    case SimdPath::Sse2: trianglesSse2(S, lanes, count); break;
#endif
    default: trianglesScalar(S, lanes, count); break;
  }
}

}  // namespace penumbra::detail
