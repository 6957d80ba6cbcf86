#include "penumbra/raster/footprint.h"

#include <cmath>
#include <limits>

namespace penumbra {

double texelFootprintPixels(const RasterView& camera, const RasterView& map, const ViewSample& s, std::size_t px,
                            std::size_t py) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const glm::dvec3 p(s.wsPos), n(s.wsGeomNormal);
  const double cx = static_cast<double>(px) + 0.5, cy = static_cast<double>(py) + 0.5;
  // The texel coordinates where the camera ray through screen point (x, y) meets the
  // tangent plane n . (q - p) = 0.
  bool ok = true;
  auto texel = [&](double x, double y) {
    const Ray r = camera.ray(x, y);
    const double den = glm::dot(n, r.dir);
    if (!(std::abs(den) > 1e-300)) {
      ok = false;
      return glm::dvec2(0.0);
    }
    const double t = glm::dot(n, p - r.origin) / den;
    const glm::dvec3 q = r.origin + r.dir * t;
    if (!map.inDepthRange(q)) ok = false;
    const glm::dvec3 m = map.project(q);
    return glm::dvec2(m.x, m.y);
  };
  const glm::dvec2 dx = texel(cx + 0.5, cy) - texel(cx - 0.5, cy);
  const glm::dvec2 dy = texel(cx, cy + 0.5) - texel(cx, cy - 0.5);
  if (!ok) return kInf;
  const double det = std::abs(dx.x * dy.y - dx.y * dy.x);
  if (!(det > 0.0) || !std::isfinite(det)) return kInf;
  return 1.0 / std::sqrt(det);
}

}  // namespace penumbra
