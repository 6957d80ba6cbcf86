#include "penumbra/raster/view_samples.h"

#include <cmath>

namespace penumbra {

ViewSample computeViewSample(const RasterView& camera, const WorldGeometry& world, std::uint32_t tri, int px, int py,
                             float reversedDepth) {
  const glm::uvec3 idx = world.triangles[tri];
  const glm::dvec3 p0(world.wsPositions[idx.x]), p1(world.wsPositions[idx.y]), p2(world.wsPositions[idx.z]);
  const Ray ray = camera.ray(px + 0.5, py + 0.5);
  const glm::dvec3 e1 = p1 - p0, e2 = p2 - p0;
  glm::dvec3 ng = glm::cross(e1, e2);
  const double ngLen = glm::length(ng);
  ng /= ngLen;

  ViewSample s;
  s.triId = tri;
  s.objectId = world.triObject[tri];
  // Ray-plane intersection, barycentrics from the plane point (Moller-Trumbore form).
  const glm::dvec3 pv = glm::cross(ray.dir, e2);
  const double det = glm::dot(e1, pv);
  double u, v;
  glm::dvec3 wsPos;
  if (std::abs(det) > 1e-12 * ngLen * glm::length(ray.dir)) {
    const glm::dvec3 tv = ray.origin - p0;
    u = glm::dot(tv, pv) / det;
    const glm::dvec3 qv = glm::cross(tv, e1);
    v = glm::dot(ray.dir, qv) / det;
  } else {
    // Grazing: the ray lies in the triangle's plane. Use the rasterized depth.
    const double depth = camera.viewDepthFromD(reversedDepth);
    const glm::dvec3 p = ray.origin + ray.dir * (depth / glm::dot(ray.dir, camera.basis.forward));
    const glm::dvec3 q = p - p0;
    const double d00 = glm::dot(e1, e1), d01 = glm::dot(e1, e2), d11 = glm::dot(e2, e2);
    const double d20 = glm::dot(q, e1), d21 = glm::dot(q, e2);
    const double den = d00 * d11 - d01 * d01;
    u = (d11 * d20 - d01 * d21) / den;
    v = (d00 * d21 - d01 * d20) / den;
  }
  // Clamp to the triangle: snapping lets pixel centres fall a hair outside it.
  u = std::max(u, 0.0);
  v = std::max(v, 0.0);
  if (u + v > 1.0) {
    const double sum = u + v;
    u /= sum;
    v /= sum;
  }
  const double w = 1.0 - u - v;
  wsPos = p0 * w + p1 * u + p2 * v;
  s.wsPos = glm::vec3(wsPos);
  s.viewDepth = static_cast<float>(camera.viewDepth(wsPos));

  const glm::dvec3 toEye = camera.kind == ProjectionKind::Perspective ? camera.wsEye - wsPos : -camera.basis.forward;
  const bool flip = glm::dot(ng, toEye) < 0.0;
  if (flip) ng = -ng;
  s.wsGeomNormal = glm::vec3(ng);
  const glm::dvec3 n0(world.wsNormals[idx.x]), n1(world.wsNormals[idx.y]), n2(world.wsNormals[idx.z]);
  glm::dvec3 ns = n0 * w + n1 * u + n2 * v;
  const double nsLen = glm::length(ns);
  // Missing vertex normals are stored as zero; fall back to the face normal then.
  const bool haveVertexNormals = n0 != glm::dvec3(0.0) && n1 != glm::dvec3(0.0) && n2 != glm::dvec3(0.0);
  if (haveVertexNormals && nsLen > 1e-8) {
    ns /= nsLen;
    if (flip) ns = -ns;
  } else {
    ns = ng;
  }
  s.wsNormal = glm::vec3(ns);
  return s;
}

void ViewSampleResolver::resolveTile(const TileView& tile) {
  for (int y = 0; y < tile.height; ++y) {
    ViewSample* dst = out_.samples.data() + static_cast<std::size_t>(tile.y0 + y) * out_.width + tile.x0;
    const std::uint32_t* prim = tile.prim + static_cast<std::size_t>(y) * tile.stride;
    const float* depth = tile.depth + static_cast<std::size_t>(y) * tile.stride;
    for (int x = 0; x < tile.width; ++x)
      dst[x] = prim[x] == kNoPrim ? ViewSample{}
                                  : computeViewSample(camera_, world_, prim[x], tile.x0 + x, tile.y0 + y, depth[x]);
  }
}

void renderViewSamples(TileRasterizer& rasterizer, const RasterView& camera, const WorldGeometry& world,
                       const RasterConfig& config, ViewSampleBuffer& out) {
  out.resize(camera.width, camera.height);
  ViewSampleResolver resolver(camera, world, out);
  rasterizer.draw(camera, world.wsPositions, world.triangles, config, resolver);
}

}  // namespace penumbra
