#include "row_kernels.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#if defined(__x86_64__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace penumbra::detail {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kMaxFinite = std::numeric_limits<float>::max();

// The bodies. always_inline, so that each wrapper below compiles them for its own
// target (a default-target body may be inlined into an AVX2 function, not back).

/// The scalar tail of the min/max (and the whole of it without SSE2).
[[gnu::always_inline]] inline void finiteMinMaxTail(const float* d, std::size_t i, std::size_t n, float& lo, float& hi) {
  for (; i < n; ++i)
    if (std::abs(d[i]) <= kMaxFinite) lo = std::min(lo, d[i]), hi = std::max(hi, d[i]);
}

[[gnu::always_inline]] inline void normalizeDepthBody(const float* d, int n, float lo, float inv,
                                                      float* __restrict out) {
  for (int x = 0; x < n; ++x) {
    float t = (d[x] - lo) * inv;
    t = t > 0.0f ? t : 0.0f;
    t = t < 1.0f ? t : 1.0f;
    out[x] = std::abs(d[x]) <= kMaxFinite ? t : 1.0f;
  }
}

[[gnu::always_inline]] inline void momentRowBody(const float* up, const float* z, const float* down, int n,
                                                 bool derivativeBias, float* __restrict out) {
  if (!derivativeBias) {
    for (int x = 0; x < n; ++x) {
      out[2 * x] = z[x];
      out[2 * x + 1] = z[x] * z[x];
    }
    return;
  }
  for (int x = 0; x < n; ++x) {
    const float c = z[x];
    const float ax = c - z[x - 1], bx = z[x + 1] - c, ay = c - up[x], by = down[x] - c;
    const float ddx = std::abs(ax) < std::abs(bx) ? ax : bx, ddy = std::abs(ay) < std::abs(by) ? ay : by;
    out[2 * x] = c;
    out[2 * x + 1] = c * c + 0.25f * (ddx * ddx + ddy * ddy);
  }
}

[[gnu::always_inline]] inline void expRowBody(const float* v, int n, float* out) {  // out may be v
  // Branch-free so that it vectorises: selects of existing values or of integers only
  // (with -ftrapping-math, GCC will not if-convert a select of float arithmetic, nor,
  // here, float clamps of the argument; k is clamped as an integer instead).
  for (int x = 0; x < n; ++x) {
    const float a = v[x];
    // k = round(a / ln 2) = floor(t), t = a / ln 2 + 1/2, from truncation.
    const float t = a * 1.44269504088896341f + 0.5f;
    int k = static_cast<int>(t);
    k -= static_cast<int>(static_cast<float>(k) > t);
    k = k > -126 ? k : -126;  // 2^k stays a normal float
    k = k < 127 ? k : 127;
    const float kf = static_cast<float>(k);
    // r = a - k ln 2, ln 2 split in two (C1 has 9 significant bits: k C1 is exact).
    float r = a - kf * 0.693359375f;
    r = r - kf * -2.12194440e-4f;
    float p = 1.9875691500e-4f;
    p = p * r + 1.3981999507e-3f;
    p = p * r + 8.3334519073e-3f;
    p = p * r + 4.1665795894e-2f;
    p = p * r + 1.6666665459e-1f;
    p = p * r + 5.0000001201e-1f;
    const float y = p * (r * r) + r + 1.0f;
    out[x] = y * std::bit_cast<float>((k + 127) << 23);
  }
}

template <int T>
[[gnu::always_inline]] inline void weightedRowsFixed(const float* const* x, const float* w, float* __restrict o,
                                                     std::size_t n) {
  const float* xs[T];
  float ws[T];
  for (int k = 0; k < T; ++k) xs[k] = x[k], ws[k] = w[k];
  for (std::size_t i = 0; i < n; ++i) {
    float acc = ws[0] * xs[0][i];
    for (int k = 1; k < T; ++k) acc += ws[k] * xs[k][i];
    o[i] = acc;
  }
}

[[gnu::always_inline]] inline void weightedRowsBody(const float* const* x, const float* w, int taps,
                                                    float* __restrict o, std::size_t n) {
  // Unrolled for the common widths; the generic loop does the same operations in the
  // same order per element (one tap row at a time).
  switch (taps) {
    case 1: for (std::size_t i = 0; i < n; ++i) o[i] = w[0] * x[0][i]; return;
    case 3: weightedRowsFixed<3>(x, w, o, n); return;
    case 5: weightedRowsFixed<5>(x, w, o, n); return;
    case 7: weightedRowsFixed<7>(x, w, o, n); return;
    default: break;
  }
  for (std::size_t i = 0; i < n; ++i) o[i] = w[0] * x[0][i];
  for (int k = 1; k < taps; ++k) {
    const float* xk = x[k];
    const float wk = w[k];
    for (std::size_t i = 0; i < n; ++i) o[i] += wk * xk[i];
  }
}

// The min/max with intrinsics (the compiler does not vectorise a float min
// reduction without -ffast-math). A min or max is exact, so the lane split does not
// change the value; of two equal zeros of opposite sign the paths may keep either,
// which depthRange canonicalises. x - x is 0 for a finite x and NaN for +-inf or
// NaN, so (x - x == 0) picks the finite texels.
void finiteMinMaxBase(const float* d, std::size_t n, float& lo, float& hi) {
  lo = kInf;
  hi = -kInf;
  std::size_t i = 0;
#if defined(__SSE2__)
  __m128 l = _mm_set1_ps(kInf), h = _mm_set1_ps(-kInf);
  const __m128 inf = l, ninf = h, zero = _mm_setzero_ps();
  for (; i + 4 <= n; i += 4) {
    const __m128 v = _mm_loadu_ps(d + i), finite = _mm_cmpeq_ps(_mm_sub_ps(v, v), zero);
    l = _mm_min_ps(l, _mm_or_ps(_mm_and_ps(finite, v), _mm_andnot_ps(finite, inf)));
    h = _mm_max_ps(h, _mm_or_ps(_mm_and_ps(finite, v), _mm_andnot_ps(finite, ninf)));
  }
  float ls[4], hs[4];
  _mm_storeu_ps(ls, l);
  _mm_storeu_ps(hs, h);
  for (int j = 0; j < 4; ++j) lo = std::min(lo, ls[j]), hi = std::max(hi, hs[j]);
#endif
  finiteMinMaxTail(d, i, n, lo, hi);
}
void normalizeDepthBase(const float* d, int n, float lo, float inv, float* out) {
  normalizeDepthBody(d, n, lo, inv, out);
}
void momentRowBase(const float* up, const float* z, const float* down, int n, bool deriv, float* out) {
  momentRowBody(up, z, down, n, deriv, out);
}
void weightedRowsBase(const float* const* x, const float* w, int taps, float* o, std::size_t n) {
  weightedRowsBody(x, w, taps, o, n);
}
void expRowBase(const float* v, int n, float* out) { expRowBody(v, n, out); }

#if defined(__x86_64__)
PENUMBRA_TARGET_AVX2 void finiteMinMaxAvx2(const float* d, std::size_t n, float& lo, float& hi) {
  __m256 l = _mm256_set1_ps(kInf), h = _mm256_set1_ps(-kInf);
  const __m256 inf = l, ninf = h, zero = _mm256_setzero_ps();
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256 v = _mm256_loadu_ps(d + i), finite = _mm256_cmp_ps(_mm256_sub_ps(v, v), zero, _CMP_EQ_OQ);
    l = _mm256_min_ps(l, _mm256_blendv_ps(inf, v, finite));
    h = _mm256_max_ps(h, _mm256_blendv_ps(ninf, v, finite));
  }
  float ls[8], hs[8];
  _mm256_storeu_ps(ls, l);
  _mm256_storeu_ps(hs, h);
  lo = kInf;
  hi = -kInf;
  for (int j = 0; j < 8; ++j) lo = std::min(lo, ls[j]), hi = std::max(hi, hs[j]);
  finiteMinMaxTail(d, i, n, lo, hi);
}
PENUMBRA_TARGET_AVX2 void normalizeDepthAvx2(const float* d, int n, float lo, float inv, float* out) {
  normalizeDepthBody(d, n, lo, inv, out);
}
PENUMBRA_TARGET_AVX2 void momentRowAvx2(const float* up, const float* z, const float* down, int n, bool deriv, float* out) {
  momentRowBody(up, z, down, n, deriv, out);
}
PENUMBRA_TARGET_AVX2 void weightedRowsAvx2(const float* const* x, const float* w, int taps, float* o, std::size_t n) {
  weightedRowsBody(x, w, taps, o, n);
}
PENUMBRA_TARGET_AVX2 void expRowAvx2(const float* v, int n, float* out) { expRowBody(v, n, out); }
#endif

}  // namespace

const RowKernels& rowKernels(SimdPath path) {
  static constexpr RowKernels kBase{finiteMinMaxBase, normalizeDepthBase, momentRowBase, weightedRowsBase, expRowBase};
#if defined(__x86_64__)  // (i386's baseline is x87, whose bits would differ from AVX2's)
  static constexpr RowKernels kAvx2{finiteMinMaxAvx2, normalizeDepthAvx2, momentRowAvx2, weightedRowsAvx2,
                                    expRowAvx2};
  if (path == SimdPath::Avx2) return kAvx2;
#endif
  (void)path;
  return kBase;
}

}  // namespace penumbra::detail
