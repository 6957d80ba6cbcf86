#include "penumbra/shadows/moments.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"
#include "moment_family.h"
#include "row_kernels.h"

namespace penumbra {

using detail::RowKernels;
using detail::rowKernels;

namespace {

/// The payload sources' preconditions, checked once on the caller's thread: the
/// map stores its whole image (no scissor window), and the range is non-empty, as
/// depthRange() makes it.
void checkPayloadInputs(const LightDepthMap& map, const DepthRange& range) {
  PENUMBRA_CHECK(map.window.x0 == 0 && map.window.y0 == 0 && map.window.width() == map.width() &&
                     map.window.height() == map.height(),
                 "a moment payload needs the whole map, got window ", map.window.x0, ",", map.window.y0, " ",
                 map.window.width(), "x", map.window.height(), " of ", map.width(), "x", map.height());
  PENUMBRA_CHECK(range.maxDepth - range.minDepth >= 1e-30 && std::isfinite(range.maxDepth - range.minDepth),
                 "depth range [", range.minDepth, ", ", range.maxDepth, "] is empty or not finite");
}

/// z_n of the texels of row y (RowKernels::normalizeDepth over the map's range).
void normalizedDepthRow(const RowKernels& k, const LightDepthMap& map, const DepthRange& range, int y, float* out) {
  k.normalizeDepth(map.lsDepth.data() + static_cast<std::size_t>(y) * map.width(), map.width(),
                   static_cast<float>(range.minDepth), static_cast<float>(1.0 / (range.maxDepth - range.minDepth)),
                   out);
}

}  // namespace

MomentRows::MomentRows(const LightDepthMap& map, const DepthRange& range, bool derivativeBias)
    : map_(map), range_(range), derivativeBias_(derivativeBias), simd_(selectSimdPath()) {
  checkPayloadInputs(map, range);
}

void MomentRows::row(int y, float* out, std::span<float> scratch) const {
  const int W = width(), H = height();
  PENUMBRA_CHECK(scratch.size() >= scratchFloats(), "scratch ", scratch.size(), " < ", scratchFloats());
  // z_n of rows y - 1, y, y + 1 (clamped), each padded with its edge texel so that
  // the one-sided differences at the border are 0, as with clamped neighbours. Row
  // r lives in slot r mod 3, tagged r + 1 in the scratch's last 3 floats (0: empty;
  // the scratch is zeroed per band), so consecutive rows normalise each row once.
  const RowKernels& kernels = rowKernels(simd_);
  const std::size_t stride = static_cast<std::size_t>(W) + 2;
  float* tags = scratch.data() + 3 * stride;
  const float* rows[3];
  for (int k = 0; k < 3; ++k) {
    const int ry = std::clamp(y - 1 + k, 0, H - 1), slot = ry % 3;
    float* r = scratch.data() + static_cast<std::size_t>(slot) * stride;
    if (tags[slot] != static_cast<float>(ry + 1)) {
      normalizedDepthRow(kernels, map_, range_, ry, r + 1);
      r[0] = r[1];
      r[W + 1] = r[W];
      tags[slot] = static_cast<float>(ry + 1);
    }
    rows[k] = r + 1;
  }
  kernels.momentRow(rows[0], rows[1], rows[2], W, derivativeBias_, out);
}

ExpRows::ExpRows(const LightDepthMap& map, const DepthRange& range, double exponent, bool linear)
    : map_(map), range_(range), c_(exponent), linear_(linear), simd_(selectSimdPath()) {
  checkPayloadInputs(map, range);
}

void ExpRows::row(int y, float* out, std::span<float>) const {
  normalizedDepthRow(rowKernels(simd_), map_, range_, y, out);
  const int W = width();
  for (int x = 0; x < W; ++x) out[x] = static_cast<float>(c_ * (static_cast<double>(out[x]) - 1.0));
  if (linear_) rowKernels(simd_).expRow(out, W, out);  // arguments in [-c, 0], c <= 80
}

ConvolutionRows::ConvolutionRows(const LightDepthMap& map, const DepthRange& range, const ConvolutionBasis& basis)
    : map_(map), range_(range), basis_(basis), simd_(selectSimdPath()) {
  checkPayloadInputs(map, range);
}

void ConvolutionRows::row(int y, float* out, std::span<float> scratch) const {
  const int W = width(), M = basis_.terms, C = channels();
  PENUMBRA_CHECK(scratch.size() >= scratchFloats(), "scratch ", scratch.size(), " < ", scratchFloats());
  normalizedDepthRow(rowKernels(simd_), map_, range_, y, scratch.data());
  for (int x = 0; x < W; ++x) {
    const double d = basis_.toCsmDepth(scratch[x]);
    float* o = out + static_cast<std::size_t>(x) * C;
    // cos and sin of (2k - 1) pi d by angle addition: one sincos per texel, then a
    // rotation by 2 pi d per term (in double; the error after 16 terms is ~1e-15).
    const double c1 = std::cos(std::numbers::pi * d), s1 = std::sin(std::numbers::pi * d);
    const double c2 = c1 * c1 - s1 * s1, s2 = 2.0 * s1 * c1;
    double ck = c1, sk = s1;
    for (int k = 1; k <= M; ++k) {
      o[2 * (k - 1)] = static_cast<float>(ck);
      o[2 * (k - 1) + 1] = static_cast<float>(sk);
      const double nc = ck * c2 - sk * s2, ns = sk * c2 + ck * s2;
      ck = nc;
      sk = ns;
    }
  }
}

void buildPayloadImage(const PayloadRows& source, MapImage& out) {
  PrefilterScratch scratch;
  prefilterRows(source, 1, PrefilterKind::Box, out, scratch);
}

void buildMomentImage(const LightDepthMap& map, const DepthRange& range, bool derivativeBias, MapImage& out) {
  buildPayloadImage(MomentRows(map, range, derivativeBias), out);
}

void buildExpLogImage(const LightDepthMap& map, const DepthRange& range, double c, MapImage& out) {
  buildPayloadImage(ExpRows(map, range, c, false), out);
}

double chebyshevVisibility(double z, double m1, double m2, double minVariance, double bleed) {
  if (z <= m1) return 1.0;
  const double var = std::max(m2 - m1 * m1, minVariance);
  const double d = z - m1;
  double p = var / (var + d * d);
  if (bleed > 0.0) p = std::clamp((p - bleed) / (1.0 - bleed), 0.0, 1.0);
  return p;
}

double esmVisibility(double z, double logMean, double c, bool studyClamp) {
  // logMean = log(mean of exp(c (z_i - 1))); V = exp(c (mu - z)) = exp(logMean - c (z - 1)).
  double v = std::min(1.0, std::exp(logMean - c * (z - 1.0)));
  if (studyClamp) v = 2.0 * std::clamp(v, 0.5, 1.0) - 1.0;
  return v;
}

void buildConvolutionImage(const LightDepthMap& map, const DepthRange& range, const ConvolutionBasis& b, MapImage& out) {
  buildPayloadImage(ConvolutionRows(map, range, b), out);
}

double convolutionVisibility(double z, const float* basis, const ConvolutionBasis& b) {
  const double zr = b.toCsmDepth(z) - b.offset;  // in [0, 1 - 2 offset]: d - zr stays in (-1, 1)
  double v = 0.5;
  for (int k = 1; k <= b.terms; ++k) {
    const double ck = std::numbers::pi * (2 * k - 1);
    const double damp = std::exp(-b.alpha * (static_cast<double>(k) / b.terms) * (static_cast<double>(k) / b.terms));
    // sin(c_k (d - z)) = sin(c_k d) cos(c_k z) - cos(c_k d) sin(c_k z), with filtered basis values.
    v += 2.0 / ck * damp * (basis[2 * (k - 1) + 1] * std::cos(ck * zr) - basis[2 * (k - 1)] * std::sin(ck * zr));
  }
  return std::clamp(b.scale * (v - 0.5) + 0.5, 0.0, 1.0);
}

}  // namespace penumbra
