#include "penumbra/raster/view.h"

#include <algorithm>
#include <cmath>

#include "penumbra/core/error.h"

namespace penumbra {

glm::dvec4 RasterView::toClip(const glm::dvec3& wsPos) const {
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

Ray RasterView::ray(double ssX, double ssY) const {
  const double nx = 2.0 * ssX / width - 1.0, ny = 1.0 - 2.0 * ssY / height;
  if (kind == ProjectionKind::Perspective)
    return {wsEye, basis.forward + basis.right * (nx * tanHalfX) + basis.up * (ny * tanHalfY)};
  return {wsEye + basis.right * (nx * halfWidth) + basis.up * (ny * halfHeight), basis.forward};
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
