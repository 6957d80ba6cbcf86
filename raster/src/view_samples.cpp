#include "penumbra/raster/view_samples.h"

#include <cmath>

namespace penumbra {

namespace {

/// Per-triangle terms of the view-sample computation. Neighbouring pixels mostly
/// share a triangle, so the resolve loop keeps the last one.
struct TriTerms {
  std::uint32_t tri = kNoPrim;
  std::uint32_t objectId = kNoObject;
  glm::dvec3 p0, e1, e2, ng;
  double ngLen = 0.0;
  bool degenerate = false;  // no area in world space: ng is undefined
  glm::dvec3 n0, n1, n2;
  bool haveVertexNormals = false;

  void load(const WorldGeometry& world, std::uint32_t t) {
    tri = t;
    objectId = world.triObject[t];
    const glm::uvec3 idx = world.triangles[t];
    p0 = glm::dvec3(world.wsPositions[idx.x]);
    e1 = glm::dvec3(world.wsPositions[idx.y]) - p0;
    e2 = glm::dvec3(world.wsPositions[idx.z]) - p0;
    ng = glm::cross(e1, e2);
    ngLen = glm::length(ng);
    // A triangle with no area in world space (collinear vertices) can still cover
    // pixels: its projection is snapped to the pixel grid after rounding (a fuzz
    // finding: its NaN normal reached the ray-origin offset). It has no plane;
    // sampleFromTerms places its samples at the rasterized depth, facing the eye.
    degenerate = !(ngLen > 0.0) || !std::isfinite(ngLen);
    ng = degenerate ? glm::dvec3(0.0) : ng / ngLen;
    n0 = glm::dvec3(world.wsNormals[idx.x]);
    n1 = glm::dvec3(world.wsNormals[idx.y]);
    n2 = glm::dvec3(world.wsNormals[idx.z]);
    // Missing vertex normals are stored as zero; the face normal is used then.
    haveVertexNormals = n0 != glm::dvec3(0.0) && n1 != glm::dvec3(0.0) && n2 != glm::dvec3(0.0);
  }
};

ViewSample sampleFromTerms(const RasterView& camera, const TriTerms& T, int px, int py, float reversedDepth) {
  const Ray ray = camera.ray(px + 0.5, py + 0.5);
  ViewSample s;
  s.triId = T.tri;
  s.objectId = T.objectId;
  if (T.degenerate) {
    const double depth = camera.viewDepthAt(px + 0.5, py + 0.5, reversedDepth);
    const glm::dvec3 wsPos = ray.origin + ray.dir * (depth / glm::dot(ray.dir, camera.basis.forward));
    s.wsPos = glm::vec3(wsPos);
    s.viewDepth = static_cast<float>(camera.viewDepth(wsPos));
    const glm::dvec3 toEye =
        camera.kind == ProjectionKind::Perspective ? camera.wsEye - wsPos : -camera.basis.forward;
    const double len = glm::length(toEye);
    s.wsGeomNormal = s.wsNormal = len > 0.0 ? glm::vec3(toEye / len) : glm::vec3(-camera.basis.forward);
    return s;
  }
  // Ray-plane intersection, barycentrics from the plane point (Moller-Trumbore form).
  const glm::dvec3 pv = glm::cross(ray.dir, T.e2);
  const double det = glm::dot(T.e1, pv);
  double u, v;
  if (std::abs(det) > 1e-12 * T.ngLen * glm::length(ray.dir)) {
    const glm::dvec3 tv = ray.origin - T.p0;
    u = glm::dot(tv, pv) / det;
    const glm::dvec3 qv = glm::cross(tv, T.e1);
    v = glm::dot(ray.dir, qv) / det;
  } else {
    // Grazing: the ray lies in the triangle's plane. Use the rasterized depth.
    const double depth = camera.viewDepthFromD(reversedDepth);
    const glm::dvec3 p = ray.origin + ray.dir * (depth / glm::dot(ray.dir, camera.basis.forward));
    const glm::dvec3 q = p - T.p0;
    const double d00 = glm::dot(T.e1, T.e1), d01 = glm::dot(T.e1, T.e2), d11 = glm::dot(T.e2, T.e2);
    const double d20 = glm::dot(q, T.e1), d21 = glm::dot(q, T.e2);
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
  const glm::dvec3 wsPos = T.p0 + T.e1 * u + T.e2 * v;
  s.wsPos = glm::vec3(wsPos);
  s.viewDepth = static_cast<float>(camera.viewDepth(wsPos));

  const glm::dvec3 toEye = camera.kind == ProjectionKind::Perspective ? camera.wsEye - wsPos : -camera.basis.forward;
  const bool flip = glm::dot(T.ng, toEye) < 0.0;
  s.wsGeomNormal = glm::vec3(flip ? -T.ng : T.ng);
  glm::dvec3 ns = T.n0 * w + T.n1 * u + T.n2 * v;
  const double nsLen = glm::length(ns);
  if (T.haveVertexNormals && nsLen > 1e-8) {
    ns /= nsLen;
    if (flip) ns = -ns;
  } else {
    ns = flip ? -T.ng : T.ng;
  }
  s.wsNormal = glm::vec3(ns);
  return s;
}

}  // namespace

ViewSample computeViewSample(const RasterView& camera, const WorldGeometry& world, std::uint32_t tri, int px, int py,
                             float reversedDepth) {
  TriTerms t;
  t.load(world, tri);
  return sampleFromTerms(camera, t, px, py, reversedDepth);
}

void ViewSampleResolver::resolveTile(const TileView& tile) {
  TriTerms cache;
  for (int y = 0; y < tile.height; ++y) {
    ViewSample* dst = out_.samples.data() + static_cast<std::size_t>(tile.y0 + y) * out_.width + tile.x0;
    const std::uint32_t* prim = tile.prim + static_cast<std::size_t>(y) * tile.stride;
    const float* depth = tile.depth + static_cast<std::size_t>(y) * tile.stride;
    for (int x = 0; x < tile.width; ++x) {
      if (prim[x] == kNoPrim) {
        dst[x] = ViewSample{};
        continue;
      }
      if (prim[x] != cache.tri) cache.load(world_, prim[x]);
      dst[x] = sampleFromTerms(camera_, cache, tile.x0 + x, tile.y0 + y, depth[x]);
    }
  }
}

void renderViewSamples(TileRasterizer& rasterizer, const RasterView& camera, const WorldGeometry& world,
                       const RasterConfig& config, ViewSampleBuffer& out) {
  out.resize(camera.width, camera.height);
  ViewSampleResolver resolver(camera, world, out);
  rasterizer.draw(camera, world.wsPositions, world.triangles, config, resolver);
}

}  // namespace penumbra
