// `vsm`, `esm` and `csm`: shadow maps whose payload can be filtered linearly.
//
// All three work on depth normalised to [0, 1] over the map's finite depth range
// (DepthRange: nearest to farthest non-empty texel); empty texels count as depth 1.
// z_n = (d - min) * (1 / (max - min)) is evaluated in float (within 2 ulps; the
// farthest texel may be 0.99999994 rather than 1), the receivers' in double.
// Their payload is a post-process of the light's depth map, built in buildMaps (timed
// as map_build), then prefiltered with a separable box or Gaussian kernel, or turned
// into a summed-area table for box filters of any size.
//
// vsm: Donnelly & Lauritzen, "Variance Shadow Maps", I3D 2006. Moments (z, z^2); the
//   Chebyshev upper bound p = var / (var + (z_r - mu)^2) for z_r > mu; minimum
//   variance clamping; light-bleeding reduction p' = clamp((p - t) / (1 - t), 0, 1)
//   (Lauritzen, GPU Gems 3 ch. 8) with threshold t; optional derivative term
//   z^2 + (dz/dx^2 + dz/dy^2) / 4 per texel (from the paper's section 4.3; the smaller
//   one-sided difference is used so silhouettes do not inflate it).
// esm: Annen et al., "Exponential Shadow Maps", GI 2008. V = exp(c (mu_e - z_r)) with
//   mu_e the filtered exp(c z). Stored as exp(c (z - 1)) in (0, 1], which cannot
//   overflow; for c <= 80 it stays a normal float and is filtered linearly, for larger
//   c it is stored and filtered as logarithms L = c (z - 1) (log-sum-exp), so any
//   exponent is safe. Box filters sum each window directly and summed-area tables
//   hold the values exactly (ExactSummedAreaTable): a running sum or a double table
//   cancels once a 1 has passed through a window of e^-80s, and lit surfaces nearer
//   the light than their surroundings went black (V = 0). sat=true needs c <= 80. `clamp=study` reproduces the
//   mobile study's clamp(exp(...), 0.5, 1) of a shading factor in which 0.5 was full
//   shadow, i.e. V = 2 clamp(V, 0.5, 1) - 1.
// csm: Annen et al., "Convolution Shadow Maps", EGSR 2007. The step H(d - z) is
//   expanded as 1/2 + 2 sum_k (1/c_k) sin(c_k (d - z)), c_k = pi (2k - 1), k = 1..M;
//   the map stores cos(c_k d) and sin(c_k d) (2M channels), which filter linearly;
//   term k is damped by exp(-alpha (k/M)^2) against ringing. Two departures from a
//   pure convolution, both parameters: a receiver offset (normalised depth) moves the
//   reconstructed step so that lit surfaces are not half-shadowed by themselves
//   (f(d = z) = 1/2 otherwise), and a sharpening V = clamp(s (f - 1/2) + 1/2) with
//   s = 2 by default, because the truncated series ripples between about 0.98 and 0.02
//   for M = 8 (s = 1 gives the raw reconstruction). Depth is mapped into
//   [offset, 1 - offset] rather than [0, 1], so that d - z stays inside (-1, 1) at
//   both ends: the series has period 2 and equals 1/2 at d - z = +-1, where a
//   receiver at the nearest depth would be half-shadowed by the farthest texels and
//   by empty ones (found by the conformance test: a lone floor under a wide light
//   darkened to 0.89 near the map's empty border), and the offset receiver never
//   goes below 0.
#pragma once

#include "penumbra/core/simd.h"
#include "penumbra/shadows/algorithm.h"
#include "penumbra/shadows/filtering.h"

namespace penumbra {

/// The moments (z_n, z_n^2 [+ derivative term]) row by row.
class MomentRows final : public PayloadRows {
 public:
  MomentRows(const LightDepthMap& map, const DepthRange& range, bool derivativeBias);
  [[nodiscard]] int width() const override { return map_.width(); }
  [[nodiscard]] int height() const override { return map_.height(); }
  [[nodiscard]] int channels() const override { return 2; }
  [[nodiscard]] std::size_t scratchFloats() const override { return 3 * (static_cast<std::size_t>(width()) + 2) + 3; }
  void row(int y, float* out, std::span<float> scratch) const override;

 private:
  const LightDepthMap& map_;
  DepthRange range_;
  bool derivativeBias_;
  SimdPath simd_;  // of the row kernels (core/simd.h; every path gives the same bits)
};

/// ESM's payload row by row: exp(c (z_n - 1)) (`linear`), or its logarithm c (z_n - 1).
class ExpRows final : public PayloadRows {
 public:
  ExpRows(const LightDepthMap& map, const DepthRange& range, double exponent, bool linear);
  [[nodiscard]] int width() const override { return map_.width(); }
  [[nodiscard]] int height() const override { return map_.height(); }
  [[nodiscard]] int channels() const override { return 1; }
  void row(int y, float* out, std::span<float> scratch) const override;

 private:
  const LightDepthMap& map_;
  DepthRange range_;
  double c_;
  bool linear_;
  SimdPath simd_;
};

/// Moments (z_n, z_n^2 [+ derivative term]) of every texel.
void buildMomentImage(const LightDepthMap& map, const DepthRange& range, bool derivativeBias, MapImage& out);
/// log of exp(c (z_n - 1)) per texel.
void buildExpLogImage(const LightDepthMap& map, const DepthRange& range, double exponent, MapImage& out);
/// Every row of `source`, unfiltered.
void buildPayloadImage(const PayloadRows& source, MapImage& out);

/// Chebyshev upper bound for normalised receiver depth z and moments (m1, m2).
double chebyshevVisibility(double z, double m1, double m2, double minVariance, double bleedThreshold);
/// ESM visibility from the log of the filtered exponentials.
double esmVisibility(double z, double logMean, double exponent, bool studyClamp);

/// CSM's settings (the `convolution` and `mipcsm` parameters).
struct ConvolutionBasis {
  int terms = 8;         // M
  double alpha = 1.0;    // damping exp(-alpha (k/M)^2)
  double offset = 0.05;  // depth margin and receiver offset, normalised depth
  double scale = 2.0;    // sharpening
  /// Normalised depth mapped into [offset, 1 - offset].
  [[nodiscard]] double toCsmDepth(double zn) const { return offset + (1.0 - 2.0 * offset) * zn; }
};
/// CSM's basis row by row: cos and sin of (2k - 1) pi d (2M channels, interleaved per term).
class ConvolutionRows final : public PayloadRows {
 public:
  ConvolutionRows(const LightDepthMap& map, const DepthRange& range, const ConvolutionBasis& basis);
  [[nodiscard]] int width() const override { return map_.width(); }
  [[nodiscard]] int height() const override { return map_.height(); }
  [[nodiscard]] int channels() const override { return 2 * basis_.terms; }
  [[nodiscard]] std::size_t scratchFloats() const override { return static_cast<std::size_t>(width()); }
  void row(int y, float* out, std::span<float> scratch) const override;

 private:
  const LightDepthMap& map_;
  DepthRange range_;
  ConvolutionBasis basis_;
  SimdPath simd_;
};
/// cos and sin of (2k - 1) pi d of every texel (2M channels, interleaved per term).
void buildConvolutionImage(const LightDepthMap& map, const DepthRange& range, const ConvolutionBasis& b, MapImage& out);
/// The reconstructed, damped, offset and sharpened step for normalised receiver depth
/// z from filtered basis values (2M floats).
double convolutionVisibility(double z, const float* basis, const ConvolutionBasis& b);

}  // namespace penumbra
