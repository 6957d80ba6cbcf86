#include "row_kernels.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace penumbra::detail {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kMaxFinite = std::numeric_limits<float>::max();

// The bodies. always_inline, so that each wrapper below compiles them for its own
// target (a default-target body may be inlined into an AVX2 function, not back).

[[gnu::always_inline]] inline void finiteMinMaxBody(const float* d, std::size_t n, float& lo, float& hi) {
  // Eight independent lanes of compares, which vectorise to min/max instructions; a
  // min or max is exact, so the lane split does not change the result.
  float l[8], h[8];
  for (int j = 0; j < 8; ++j) l[j] = kInf, h[j] = -kInf;
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8)
    for (int j = 0; j < 8; ++j) {
      const float v = d[i + j];
      const bool finite = std::abs(v) <= kMaxFinite;  // false for +-inf and NaN
      const float vl = finite ? v : kInf, vh = finite ? v : -kInf;
      l[j] = vl < l[j] ? vl : l[j];
      h[j] = vh > h[j] ? vh : h[j];
    }
  for (; i < n; ++i)
    if (std::abs(d[i]) <= kMaxFinite) l[0] = std::min(l[0], d[i]), h[0] = std::max(h[0], d[i]);
  lo = kInf;
  hi = -kInf;
  for (int j = 0; j < 8; ++j) lo = std::min(lo, l[j]), hi = std::max(hi, h[j]);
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

void finiteMinMaxBase(const float* d, std::size_t n, float& lo, float& hi) { finiteMinMaxBody(d, n, lo, hi); }
void normalizeDepthBase(const float* d, int n, float lo, float inv, float* out) {
  normalizeDepthBody(d, n, lo, inv, out);
}
void momentRowBase(const float* up, const float* z, const float* down, int n, bool deriv, float* out) {
  momentRowBody(up, z, down, n, deriv, out);
}
void weightedRowsBase(const float* const* x, const float* w, int taps, float* o, std::size_t n) {
  weightedRowsBody(x, w, taps, o, n);
}

#if defined(__x86_64__) || defined(__i386__)
#define PENUMBRA_AVX2 __attribute__((target("avx2")))
PENUMBRA_AVX2 void finiteMinMaxAvx2(const float* d, std::size_t n, float& lo, float& hi) {
  finiteMinMaxBody(d, n, lo, hi);
}
PENUMBRA_AVX2 void normalizeDepthAvx2(const float* d, int n, float lo, float inv, float* out) {
  normalizeDepthBody(d, n, lo, inv, out);
}
PENUMBRA_AVX2 void momentRowAvx2(const float* up, const float* z, const float* down, int n, bool deriv, float* out) {
  momentRowBody(up, z, down, n, deriv, out);
}
PENUMBRA_AVX2 void weightedRowsAvx2(const float* const* x, const float* w, int taps, float* o, std::size_t n) {
  weightedRowsBody(x, w, taps, o, n);
}
#undef PENUMBRA_AVX2
#endif

}  // namespace

const RowKernels& rowKernels(SimdPath path) {
  static constexpr RowKernels kBase{finiteMinMaxBase, normalizeDepthBase, momentRowBase, weightedRowsBase};
#if defined(__x86_64__) || defined(__i386__)
  static constexpr RowKernels kAvx2{finiteMinMaxAvx2, normalizeDepthAvx2, momentRowAvx2, weightedRowsAvx2};
  if (path == SimdPath::Avx2) return kAvx2;
#endif
  (void)path;
  return kBase;
}

}  // namespace penumbra::detail
