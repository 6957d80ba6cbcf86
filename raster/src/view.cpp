#include "penumbra/raster/view.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "penumbra/core/error.h"

namespace penumbra {

glm::dvec4 RasterView::toClip(const glm::dvec3& wsPos) const {
  if (kind == ProjectionKind::General) return clipFromWorld * glm::dvec4(wsPos, 1.0);
  const glm::dvec3 v = wsPos - wsEye;
  const double xv = glm::dot(v, basis.right), yv = glm::dot(v, basis.up), zv = glm::dot(v, basis.forward);
  if (kind == ProjectionKind::Perspective) return {xv / tanHalfX, yv / tanHalfY, nearPlane, zv};
  return {xv / halfWidth, yv / halfHeight, (farPlane - zv) / (farPlane - nearPlane), 1.0};
}

glm::dvec3 RasterView::project(const glm::dvec3& wsPos) const {
  const glm::dvec4 c = toClip(wsPos);
  const double depth = viewDepth(wsPos);
  const double iw = 1.0 / c.w;
  return {(c.x * iw * 0.5 + 0.5) * width, (0.5 - c.y * iw * 0.5) * height, depth};
}

glm::dvec3 RasterView::unproject(double ssX, double ssY, double d) const {
  const double nx = 2.0 * ssX / width - 1.0, ny = 1.0 - 2.0 * ssY / height;
  if (kind == ProjectionKind::General) {
    const glm::dvec4 w = worldFromClip * glm::dvec4(nx, ny, d, 1.0);
    return glm::dvec3(w) / w.w;
  }
  const Ray r = ray(ssX, ssY);
  const double depth = viewDepthFromD(d);
  return r.origin + r.dir * depth;  // dot(dir, forward) = 1 in both kinds
}

Ray RasterView::ray(double ssX, double ssY) const {
  const double nx = 2.0 * ssX / width - 1.0, ny = 1.0 - 2.0 * ssY / height;
  if (kind == ProjectionKind::General) {
    // Two points of the texel's line (d = 1 and d = 1/2: finite for every General
    // view, including cropped perspective ones whose d = 0 is at infinity).
    const glm::dvec3 a = unproject(ssX, ssY, 1.0), b = unproject(ssX, ssY, 0.5);
    const glm::dvec3 dir = b - a;
    return {a, dir / glm::dot(dir, basis.forward)};
  }
  if (kind == ProjectionKind::Perspective)
    return {wsEye, basis.forward + basis.right * (nx * tanHalfX) + basis.up * (ny * tanHalfY)};
  return {wsEye + basis.right * (nx * halfWidth) + basis.up * (ny * halfHeight), basis.forward};
}

double RasterView::texelWorldSize(const glm::dvec3& wsPos) const {
  if (kind != ProjectionKind::General) return texelFootprint(viewDepth(wsPos));
  // d(ss)/d(wsPos) of ss = (W/2 (1 + cx/cw), H/2 (1 - cy/cw)), c = M (p, 1).
  const glm::dvec4 c = toClip(wsPos);
  const glm::dmat4& M = clipFromWorld;
  glm::dvec3 gx, gy;
  for (int a = 0; a < 3; ++a) {
    // Column a of M's linear part: the change of c per unit of world axis a.
    const glm::dvec4 dc = M[a];
    gx[a] = 0.5 * width * (dc.x * c.w - c.x * dc.w) / (c.w * c.w);
    gy[a] = -0.5 * height * (dc.y * c.w - c.y * dc.w) / (c.w * c.w);
  }
  // The texel's ray is the direction ss does not change along; measure on the plane
  // perpendicular to it.
  glm::dvec3 r = glm::cross(gx, gy);
  const double rl = glm::length(r);
  if (!(rl > 0.0)) return std::numeric_limits<double>::infinity();
  r /= rl;
  const glm::dvec3 e1 = glm::normalize(glm::cross(r, std::abs(r.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0)));
  const glm::dvec3 e2 = glm::cross(r, e1);
  const double a = glm::dot(gx, e1), b = glm::dot(gx, e2), cc = glm::dot(gy, e1), dd = glm::dot(gy, e2);
  // Singular values of [[a, b], [cc, dd]]: sigma_max = (|(a + d, b - c)| + |(a - d, b + c)|) / 2,
  // sigma_min = |det| / sigma_max (no cancellation for nearly equal values).
  const double sigmaMax = 0.5 * (std::hypot(a + dd, b - cc) + std::hypot(a - dd, b + cc));
  const double det = std::abs(a * dd - b * cc);
  if (!(det > 0.0) || !(sigmaMax > 0.0)) return std::numeric_limits<double>::infinity();
  return sigmaMax / det;  // 1 / sigma_min
}

bool RasterView::inDepthRange(const glm::dvec3& wsPos) const {
  if (kind != ProjectionKind::General) return viewDepth(wsPos) > nearPlane;
  const glm::dvec4 c = toClip(wsPos);
  return c.w > 0.0 && c.z >= 0.0 && c.z <= c.w;
}

RasterView makeGeneralView(const glm::dmat4& clipFromWorld, const glm::dvec3& wsEye, const Basis& basis, int width,
                           int height) {
  RasterView v;
  v.kind = ProjectionKind::General;
  v.wsEye = wsEye;
  v.basis = basis;
  v.width = width;
  v.height = height;
  v.clipFromWorld = clipFromWorld;
  v.worldFromClip = glm::inverse(clipFromWorld);
  return v;
}

RasterView cropView(const RasterView& base, double x0, double y0, double x1, double y1, int width, int height) {
  PENUMBRA_CHECK(x1 > x0 && y1 > y0 && width >= 1 && height >= 1, "crop ", x0, ",", y0, " - ", x1, ",", y1);
  // NDC of the crop rectangle (y up).
  const double nx0 = 2.0 * x0 / base.width - 1.0, nx1 = 2.0 * x1 / base.width - 1.0;
  const double ny0 = 1.0 - 2.0 * y1 / base.height, ny1 = 1.0 - 2.0 * y0 / base.height;
  if (base.kind == ProjectionKind::Orthographic) {
    RasterView v = base;
    v.width = width;
    v.height = height;
    const double cx = 0.5 * (nx0 + nx1) * base.halfWidth, cy = 0.5 * (ny0 + ny1) * base.halfHeight;
    v.wsEye = base.wsEye + base.basis.right * cx + base.basis.up * cy;
    v.halfWidth = 0.5 * (nx1 - nx0) * base.halfWidth;
    v.halfHeight = 0.5 * (ny1 - ny0) * base.halfHeight;
    return v;
  }
  // x' = (x - cx w) / hx, y' = (y - cy w) / hy: the crop as a matrix on clip space.
  const double hx = 0.5 * (nx1 - nx0), hy = 0.5 * (ny1 - ny0), cx = 0.5 * (nx0 + nx1), cy = 0.5 * (ny0 + ny1);
  glm::dmat4 crop(1.0);  // column-major: crop[col][row]
  crop[0][0] = 1.0 / hx;
  crop[3][0] = -cx / hx;
  crop[1][1] = 1.0 / hy;
  crop[3][1] = -cy / hy;
  glm::dmat4 baseMatrix = base.clipFromWorld;
  if (base.kind == ProjectionKind::Perspective) {
    // toClip of a perspective view: (xv / tanX, yv / tanY, near, zv), v = p - eye in the basis.
    const Basis& b = base.basis;
    const glm::dvec3 e = base.wsEye;
    glm::dmat4 m(0.0);
    for (int a = 0; a < 3; ++a) {
      m[a][0] = b.right[a] / base.tanHalfX;
      m[a][1] = b.up[a] / base.tanHalfY;
      m[a][3] = b.forward[a];
    }
    m[3][0] = -glm::dot(b.right, e) / base.tanHalfX;
    m[3][1] = -glm::dot(b.up, e) / base.tanHalfY;
    m[3][2] = base.nearPlane;
    m[3][3] = -glm::dot(b.forward, e);
    baseMatrix = m;
  }
  RasterView v = makeGeneralView(crop * baseMatrix, base.wsEye, base.basis, width, height);
  v.nearPlane = base.nearPlane;
  return v;
}

namespace {
double autoNear(const WorldGeometry& world) { return std::max(1e-4 * world.diameter(), 1e-6); }
}  // namespace

RasterView makeCameraView(const Camera& camera, const WorldGeometry& world) {
  RasterView v;
  v.kind = ProjectionKind::Perspective;
  v.wsEye = glm::dvec3(camera.wsPosition);
  v.basis = makeBasis(glm::dvec3(camera.wsLookAt) - glm::dvec3(camera.wsPosition), glm::dvec3(camera.wsUp));
  v.width = camera.width;
  v.height = camera.height;
  v.tanHalfY = std::tan(glm::radians(static_cast<double>(camera.fovYDeg)) * 0.5);
  v.tanHalfX = v.tanHalfY * camera.width / camera.height;
  v.nearPlane = camera.nearPlane > 0.0f ? camera.nearPlane : autoNear(world);
  return v;
}

RasterView makeLightView(const Light& light, const WorldGeometry& world) {
  if (light.directional()) return makeDirectionalView(light, world, {}, light.map.width, light.map.height);
  RasterView v;
  const LightMapSettings& m = light.map;
  v.kind = m.projection;
  v.wsEye = glm::dvec3(light.wsPosition);
  v.basis = light.basis();
  v.width = m.width;
  v.height = m.height;
  v.nearPlane = m.nearPlane > 0.0f ? m.nearPlane : autoNear(world);
  if (v.kind == ProjectionKind::Perspective) {
    PENUMBRA_CHECK(m.fovDeg > 0.0f && m.fovDeg < 180.0f, "map fov=", m.fovDeg);
    v.tanHalfY = std::tan(glm::radians(static_cast<double>(m.fovDeg)) * 0.5);
    v.tanHalfX = v.tanHalfY * m.width / m.height;
    return v;
  }
  // Orthographic: fit the scene's bounds unless extent/far are given.
  double maxX = 0.0, maxY = 0.0, maxZ = 0.0;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 p((c & 1) ? world.boundsMax.x : world.boundsMin.x, (c & 2) ? world.boundsMax.y : world.boundsMin.y,
                       (c & 4) ? world.boundsMax.z : world.boundsMin.z);
    const glm::dvec3 d = p - v.wsEye;
    maxX = std::max(maxX, std::abs(glm::dot(d, v.basis.right)));
    maxY = std::max(maxY, std::abs(glm::dot(d, v.basis.up)));
    maxZ = std::max(maxZ, glm::dot(d, v.basis.forward));
  }
  v.halfWidth = m.extent.x > 0.0f ? 0.5 * m.extent.x : std::max(maxX, 1e-6) * 1.001;
  v.halfHeight = m.extent.y > 0.0f ? 0.5 * m.extent.y : std::max(maxY, 1e-6) * 1.001;
  v.farPlane = m.farPlane > 0.0f ? m.farPlane : std::max(maxZ * 1.01, v.nearPlane * 2.0);
  return v;
}

}  // namespace penumbra

namespace penumbra {

RasterView makeDirectionalView(const Light& light, const WorldGeometry& world, std::span<const glm::dvec3> wsFocus,
                               int width, int height, double marginTexels) {
  PENUMBRA_CHECK(light.directional(), "light ", light.name, " is not directional");
  return makeDirectionalView(light.basis(), world, wsFocus, width, height, marginTexels);
}

RasterView makeDirectionalView(const Basis& b, const WorldGeometry& world, std::span<const glm::dvec3> wsFocus,
                               int width, int height, double marginTexels) {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300, zFar = -1e300;
  for (const glm::dvec3& p : wsFocus) {
    const double x = glm::dot(p, b.right), y = glm::dot(p, b.up), z = glm::dot(p, b.forward);
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
    zFar = std::max(zFar, z);
  }
  double zNear = 1e300;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 p((c & 1) ? world.boundsMax.x : world.boundsMin.x, (c & 2) ? world.boundsMax.y : world.boundsMin.y,
                       (c & 4) ? world.boundsMax.z : world.boundsMin.z);
    zNear = std::min(zNear, glm::dot(p, b.forward));
  }
  const double diam = std::max(world.diameter(), 1e-6);
  if (wsFocus.empty()) {  // nothing to fit: the scene's bounds
    for (int c = 0; c < 8; ++c) {
      const glm::dvec3 p((c & 1) ? world.boundsMax.x : world.boundsMin.x, (c & 2) ? world.boundsMax.y : world.boundsMin.y,
                         (c & 4) ? world.boundsMax.z : world.boundsMin.z);
      const double x = glm::dot(p, b.right), y = glm::dot(p, b.up), z = glm::dot(p, b.forward);
      x0 = std::min(x0, x);
      x1 = std::max(x1, x);
      y0 = std::min(y0, y);
      y1 = std::max(y1, y);
      zFar = std::max(zFar, z);
    }
  }
  // A focus of one point (or a line) still needs an area: at least 1e-6 diameters.
  const double minHalf = 1e-6 * diam;
  double hw = std::max(0.5 * (x1 - x0), minHalf), hh = std::max(0.5 * (y1 - y0), minHalf);
  // marginTexels on each side: half-extent h covers W - 2 m texels of the fitted box.
  hw *= static_cast<double>(width) / std::max(1.0, width - 2.0 * marginTexels);
  hh *= static_cast<double>(height) / std::max(1.0, height - 2.0 * marginTexels);
  hw *= 1.0 + 1e-9;  // the box's own edges project strictly inside
  hh *= 1.0 + 1e-9;
  const double margin = 1e-3 * diam;
  RasterView v;
  v.kind = ProjectionKind::Orthographic;
  v.basis = b;
  v.width = width;
  v.height = height;
  const double eyeZ = std::min(zNear, zFar) - margin;
  v.wsEye = b.right * (0.5 * (x0 + x1)) + b.up * (0.5 * (y0 + y1)) + b.forward * eyeZ;
  v.halfWidth = hw;
  v.halfHeight = hh;
  v.nearPlane = 0.5 * margin;
  v.farPlane = zFar - eyeZ + margin;
  return v;
}

}  // namespace penumbra
