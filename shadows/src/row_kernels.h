// Internal: the row kernels of the map builds (vsm, esm, csm payloads and their
// prefilter; not a public header). Pure functions over one row of floats, with no
// threads in them: prefilterRows (filtering.cpp) owns the parallel loop over bands
// of rows and calls these per row.
//
// Each kernel is one body of plain loops that the compiler vectorises, compiled
// twice: for the baseline ISA (SSE2 on x86-64) and with AVX2. The target attribute
// enables AVX2 only, not FMA, and the build's -ffp-contract=off forbids contraction,
// so each lane does the same IEEE single-precision operations in the same order on
// both paths: the path (core/simd.h, PENUMBRA_SIMD) changes only speed. scalar and
// sse2 select the baseline build (which on x86-64 is SSE2).
#pragma once

#include <cstddef>

#include "penumbra/core/simd.h"

namespace penumbra::detail {

struct RowKernels {
  /// Lowest and highest finite value of d[0, n) (+inf / -inf when there is none).
  void (*finiteMinMax)(const float* d, std::size_t n, float& lo, float& hi);
  /// out[x] = clamp((d[x] - lo) * inv, 0, 1) in float, or 1 where d[x] is not
  /// finite (empty texels).
  void (*normalizeDepth)(const float* d, int n, float lo, float inv, float* out);
  /// VSM moments of a row: out[2x] = z[x], out[2x + 1] = z[x]^2 [+ derivative term]
  /// from the smaller one-sided differences to z[x -+ 1], up[x] and down[x]. z must be
  /// readable at -1 and n (the edge texel repeated: differences of 0 at the border).
  void (*momentRow)(const float* up, const float* z, const float* down, int n, bool derivativeBias, float* out);
  /// o[i] = w[0] x[0][i] + w[1] x[1][i] + ... + w[taps - 1] x[taps - 1][i], left to
  /// right, each product and sum rounded.
  void (*weightedRows)(const float* const* x, const float* w, int taps, float* o, std::size_t n);
  /// out[x] = e^v[x], within 2 ulp of the exact value, for v[x] in [-87, 88] (the
  /// caller's guarantee: outside it the result is not e^v, and for NaN, infinities or
  /// |v| > 1e9 the float-to-int conversion is undefined; ESM's callers pass c (z - 1)
  /// with z in [0, 1] and c <= 80): Cody-Waite
  /// reduction v = k ln 2 + r, |r| <= ln 2 / 2, Cephes' expf polynomial, and 2^k from
  /// the exponent bits. One body on every path, vectorised (libm's expf is a call per
  /// texel, and not the same on every system). out may be v.
  void (*expRow)(const float* v, int n, float* out);
};

/// The kernels of a path (Avx2 needs a CPU that has it: see selectSimdPath).
const RowKernels& rowKernels(SimdPath path);

}  // namespace penumbra::detail
