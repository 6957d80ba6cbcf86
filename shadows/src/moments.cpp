#include "penumbra/shadows/moments.h"

#include <cmath>
#include <numbers>

#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"
#include "moment_family.h"

namespace penumbra {

using detail::normalizedDepth;

void buildMomentImage(const LightDepthMap& map, const DepthRange& range, bool derivativeBias, MapImage& out) {
  const int W = map.width(), H = map.height();
  out.resize(W, H, 2);
  // First moments everywhere, then second moments (which may need neighbours).
  parallelForRange(0, H, 1, [&](std::size_t rowsLo, std::size_t rowsHi) {
    for (int y = static_cast<int>(rowsLo); y != static_cast<int>(rowsHi); ++y)
      for (int x = 0; x < W; ++x) out.at(x, y)[0] = normalizedDepth(map, range, x, y);
  });
  parallelForRange(0, H, 1, [&](std::size_t rowsLo, std::size_t rowsHi) {
    for (int y = static_cast<int>(rowsLo); y != static_cast<int>(rowsHi); ++y)
      for (int x = 0; x < W; ++x) {
        float* o = out.at(x, y);
        const float z = o[0];
        float m2 = z * z;
        if (derivativeBias) {
          auto oneSided = [&](int dx, int dy) {
            const float a = z - out.at(std::clamp(x - dx, 0, W - 1), std::clamp(y - dy, 0, H - 1))[0];
            const float b = out.at(std::clamp(x + dx, 0, W - 1), std::clamp(y + dy, 0, H - 1))[0] - z;
            return std::abs(a) < std::abs(b) ? a : b;
          };
          const float ddx = oneSided(1, 0), ddy = oneSided(0, 1);
          m2 += 0.25f * (ddx * ddx + ddy * ddy);
        }
        o[1] = m2;
      }
  });
}

void buildExpLogImage(const LightDepthMap& map, const DepthRange& range, double c, MapImage& out) {
  const int W = map.width(), H = map.height();
  out.resize(W, H, 1);
  parallelForRange(0, H, 1, [&](std::size_t rowsLo, std::size_t rowsHi) {
    for (int y = static_cast<int>(rowsLo); y != static_cast<int>(rowsHi); ++y)
      for (int x = 0; x < W; ++x) *out.at(x, y) = static_cast<float>(c * (normalizedDepth(map, range, x, y) - 1.0));
  });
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
  const int W = map.width(), H = map.height(), M = b.terms;
  out.resize(W, H, 2 * M);
  parallelFor(0, static_cast<std::size_t>(H), 1, [&](std::size_t yy) {
    const int y = static_cast<int>(yy);
    for (int x = 0; x < W; ++x) {
      const double d = b.toCsmDepth(normalizedDepth(map, range, x, y));
      float* o = out.at(x, y);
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
  });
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
