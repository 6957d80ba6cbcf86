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

}  // namespace penumbra
