#include "penumbra/scenes/primitives.h"

#include <cmath>
#include <numbers>

#include "penumbra/core/error.h"

namespace penumbra {

TriangleMesh makePlane(float sizeX, float sizeZ, int subdivisions) {
  PENUMBRA_CHECK(subdivisions >= 1, "subdivisions=", subdivisions);
  TriangleMesh m;
  const int n = subdivisions;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const float x = (static_cast<float>(i) / static_cast<float>(n) - 0.5f) * sizeX;
      const float z = (static_cast<float>(j) / static_cast<float>(n) - 0.5f) * sizeZ;
      m.positions.emplace_back(x, 0.0f, z);
      m.normals.emplace_back(0.0f, 1.0f, 0.0f);
    }
  const auto idx = [n](int i, int j) { return static_cast<unsigned>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      // Counter-clockwise seen from +y: (x,z) -> (x,z+1) -> (x+1,z+1).
      m.triangles.emplace_back(idx(i, j), idx(i, j + 1), idx(i + 1, j + 1));
      m.triangles.emplace_back(idx(i, j), idx(i + 1, j + 1), idx(i + 1, j));
    }
  return m;
}

TriangleMesh makeBox(const glm::vec3& size, bool inward) {
  TriangleMesh m;
  const glm::vec3 h = size * 0.5f;
  // For each face: outward normal n and two tangents (u, v) with u × v = n.
  const glm::vec3 axes[6][3] = {
      {{1, 0, 0}, {0, 0, -1}, {0, 1, 0}}, {{-1, 0, 0}, {0, 0, 1}, {0, 1, 0}},
      {{0, 1, 0}, {1, 0, 0}, {0, 0, -1}}, {{0, -1, 0}, {1, 0, 0}, {0, 0, 1}},
      {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}},  {{0, 0, -1}, {-1, 0, 0}, {0, 1, 0}},
  };
  for (const auto& f : axes) {
    const glm::vec3 n = f[0], u = f[1], v = f[2];
    const auto base = static_cast<unsigned>(m.positions.size());
    const float su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
    for (int k = 0; k < 4; ++k) {
      m.positions.push_back(h * (n + su[k] * u + sv[k] * v));
      m.normals.push_back(inward ? -n : n);
    }
    if (!inward) {
      m.triangles.emplace_back(base + 0, base + 1, base + 2);
      m.triangles.emplace_back(base + 0, base + 2, base + 3);
    } else {
      m.triangles.emplace_back(base + 0, base + 2, base + 1);
      m.triangles.emplace_back(base + 0, base + 3, base + 2);
    }
  }
  return m;
}

TriangleMesh makeSphere(float radius, int segments, int rings) {
  PENUMBRA_CHECK(segments >= 3 && rings >= 2, "segments=", segments, " rings=", rings);
  TriangleMesh m;
  const double pi = std::numbers::pi;
  for (int r = 0; r <= rings; ++r) {
    const double theta = pi * r / rings;  // 0 at +y pole
    // Exact poles and an exact seam (s = segments repeats s = 0), so vertices that
    // coincide are bit-identical and the mesh is watertight for the rasterizer.
    const double sinT = (r == 0 || r == rings) ? 0.0 : std::sin(theta);
    const double cosT = r == 0 ? 1.0 : r == rings ? -1.0 : std::cos(theta);
    for (int s = 0; s <= segments; ++s) {
      const double phi = 2.0 * pi * (s % segments) / segments;
      const glm::dvec3 n(sinT * std::cos(phi), cosT, -sinT * std::sin(phi));
      m.normals.emplace_back(n);
      m.positions.emplace_back(glm::vec3(n) * radius);
    }
  }
  const auto idx = [segments](int r, int s) { return static_cast<unsigned>(r * (segments + 1) + s); };
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      // Pole rows would give zero-area triangles; emit only the non-degenerate half there.
      if (r != 0) m.triangles.emplace_back(idx(r, s), idx(r + 1, s), idx(r, s + 1));
      if (r != rings - 1) m.triangles.emplace_back(idx(r, s + 1), idx(r + 1, s), idx(r + 1, s + 1));
    }
  return m;
}

}  // namespace penumbra
