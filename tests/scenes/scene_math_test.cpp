// Transforms, bases, primitives and animation, against hand-derived values.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "penumbra/scenes/primitives.h"
#include "penumbra/scenes/scene.h"
#include "penumbra/core/error.h"
#include "test_support.h"

namespace penumbra {
namespace {

glm::dvec3 apply(const glm::dmat4& m, glm::dvec3 p) { return glm::dvec3(m * glm::dvec4(p, 1.0)); }

TEST(Transform, ScaleThenRotateXYZThenTranslate) {
  Transform t;
  t.scale = {2, 1, 1};
  t.rotateDeg = {0, 90, 0};
  t.translate = {1, 2, 3};
  // (1,0,0) scaled -> (2,0,0); +90 deg about y takes +x to -z -> (0,0,-2); then translate.
  const glm::dvec3 p = apply(t.matrix(), {1, 0, 0});
  EXPECT_NEAR(p.x, 1.0, 1e-12);
  EXPECT_NEAR(p.y, 2.0, 1e-12);
  EXPECT_NEAR(p.z, 1.0, 1e-12);
  Transform r;
  r.rotateDeg = {90, 0, 90};  // x first: +y -> +z; then z: +z stays
  const glm::dvec3 q = apply(r.matrix(), {0, 1, 0});
  EXPECT_NEAR(q.x, 0.0, 1e-12);
  EXPECT_NEAR(q.y, 0.0, 1e-12);
  EXPECT_NEAR(q.z, 1.0, 1e-12);
}

TEST(Basis, RightHandedAndRobustToParallelUp) {
  const Basis b = makeBasis({0, 0, -1}, {0, 1, 0});
  EXPECT_NEAR(b.right.x, 1.0, 1e-12);
  EXPECT_NEAR(b.up.y, 1.0, 1e-12);
  const Basis down = makeBasis({0, -1, 0}, {0, 1, 0});  // up hint parallel: falls back to -z
  EXPECT_NEAR(glm::dot(down.forward, down.up), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(down.right), 1.0, 1e-12);
  EXPECT_NEAR(down.up.z, -1.0, 1e-12);
  EXPECT_NEAR(glm::dot(glm::cross(down.right, down.up), -down.forward), 1.0, 1e-12);
}

/// Signed volume via the divergence theorem: positive for outward-facing closed meshes.
double signedVolume(const TriangleMesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles)
    v += glm::dot(glm::dvec3(m.positions[t.x]), glm::cross(glm::dvec3(m.positions[t.y]), glm::dvec3(m.positions[t.z]))) / 6.0;
  return v;
}

/// Every edge used exactly twice, in opposite directions (closed and consistently
/// wound): an independent, map-based version of isClosedManifold.
bool referenceIsClosed(const TriangleMesh& m) {
  std::map<std::pair<glm::vec3, glm::vec3>, int, bool (*)(const std::pair<glm::vec3, glm::vec3>&,
                                                          const std::pair<glm::vec3, glm::vec3>&)>
      edges([](const auto& a, const auto& b) {
        auto key = [](const auto& e) {
          return std::tuple(e.first.x, e.first.y, e.first.z, e.second.x, e.second.y, e.second.z);
        };
        return key(a) < key(b);
      });
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) ++edges[{m.positions[t[k]], m.positions[t[(k + 1) % 3]]}];
  for (const auto& [e, n] : edges)
    if (n != 1 || edges.count({e.second, e.first}) != 1) return false;
  return true;
}

TEST(Primitives, BoxIsClosedOutwardWithExactVolume) {
  const TriangleMesh box = makeBox({1, 2, 3});
  EXPECT_EQ(box.triangles.size(), 12u);
  EXPECT_TRUE(referenceIsClosed(box));
  EXPECT_NEAR(signedVolume(box), 6.0, 1e-9);
  EXPECT_NEAR(signedVolume(makeBox({1, 2, 3}, true)), -6.0, 1e-9);
}

TEST(Primitives, SphereIsClosedOutwardAndConvergesToTheBallVolume) {
  const TriangleMesh s = makeSphere(1.0f, 64, 32);
  EXPECT_TRUE(referenceIsClosed(s));
  EXPECT_EQ(s.triangles.size(), 64u * (2 * 32 - 2));
  const double v = signedVolume(s), exact = 4.0 / 3.0 * 3.14159265358979;
  EXPECT_LT(v, exact);  // inscribed polyhedron
  EXPECT_GT(v, exact * 0.99);
  for (std::size_t i = 0; i < s.positions.size(); ++i)
    EXPECT_NEAR(glm::dot(s.normals[i], s.positions[i]), 1.0f, 1e-5f);
}

TEST(Mesh, IsClosedManifoldAgreesWithAnEdgeCountOnClosedOpenAndMiswoundMeshes) {
  const TriangleMesh box = makeBox({1, 2, 3}), sphere = makeSphere(1.0f, 16, 8), plane = makePlane(1.0f, 1.0f, 3);
  TriangleMesh flipped = box;  // one triangle wound the wrong way: closed, but inconsistent
  std::swap(flipped.triangles[3].y, flipped.triangles[3].z);
  TriangleMesh holed = sphere;  // one triangle missing
  holed.triangles.pop_back();
  for (const TriangleMesh* m : std::initializer_list<const TriangleMesh*>{&box, &sphere, &plane, &flipped, &holed})
    EXPECT_EQ(isClosedManifold(*m), referenceIsClosed(*m));
  EXPECT_TRUE(isClosedManifold(box));
  EXPECT_TRUE(isClosedManifold(sphere));
  EXPECT_FALSE(isClosedManifold(plane));
  EXPECT_FALSE(isClosedManifold(flipped));
  EXPECT_FALSE(isClosedManifold(holed));
}

TEST(Primitives, PlaneFacesUpWithTheRequestedArea) {
  const TriangleMesh p = makePlane(3.0f, 2.0f, 4);
  EXPECT_EQ(p.triangles.size(), 32u);
  double area = 0.0;
  for (const auto& t : p.triangles) {
    const glm::dvec3 n = glm::cross(glm::dvec3(p.positions[t.y] - p.positions[t.x]),
                                    glm::dvec3(p.positions[t.z] - p.positions[t.x]));
    EXPECT_GT(n.y, 0.0);
    area += 0.5 * glm::length(n);
  }
  EXPECT_NEAR(area, 6.0, 1e-9);
}

Scene animatedScene(const char* interpolation) {
  const std::string text = std::string(R"({
    "camera": {"position": [0, 1, 5], "look_at": [0, 0, 0]},
    "objects": [{"name": "ball", "primitive": "sphere", "radius": 0.5}],
    "lights": [{"name": "key", "type": "spot", "fov_deg": 60, "position": [0, 4, 0], "look_at": [0, 0, 0]}],
    "animation": {"frames": 21, "tracks": [
      {"target": "object:ball", "interpolation": ")") + interpolation + R"(", "keys": [
        {"frame": 0, "translate": [0, 0, 0]}, {"frame": 10, "translate": [10, 0, 0]}, {"frame": 20, "translate": [10, 10, 0]}]},
      {"target": "light:key", "keys": [{"frame": 0, "position": [0, 4, 0]}, {"frame": 20, "position": [4, 4, 0]}]}]}})";
  return parseScene(text, "anim.json");
}

TEST(Animation, LinearInterpolatesBetweenKeysAndClampsAtEnds) {
  const Scene s = animatedScene("linear");
  EXPECT_EQ(s.frameCount(), 21);
  EXPECT_FLOAT_EQ(s.atFrame(5).objects[0].transform.translate.x, 5.0f);
  EXPECT_FLOAT_EQ(s.atFrame(15).objects[0].transform.translate.y, 5.0f);
  EXPECT_FLOAT_EQ(s.atFrame(20).objects[0].transform.translate.y, 10.0f);
  // The light keeps looking at its look_at point while it moves.
  const Light l = s.atFrame(20).lights[0];
  EXPECT_FLOAT_EQ(l.wsPosition.x, 4.0f);
  EXPECT_NEAR(glm::dot(l.wsNormal, glm::normalize(glm::vec3(-4, -4, 0))), 1.0f, 1e-6f);
  EXPECT_THROW((void)s.atFrame(21), InputError);
  EXPECT_THROW((void)s.atFrame(-1), InputError);
}

TEST(Animation, SmoothPassesThroughKeysWithCatmullRomTangents) {
  const Scene s = animatedScene("smooth");
  EXPECT_FLOAT_EQ(s.atFrame(10).objects[0].transform.translate.x, 10.0f);
  // Uniform Catmull-Rom on the first segment with the end key duplicated:
  // P0 = P1 = (0,0,0), P2 = (10,0,0), P3 = (10,10,0). At t = 0.5 the basis
  // weights are (-1/16, 9/16, 9/16, -1/16), so x = (9 - 1) * 10 / 16 = 5 and
  // y = -10 / 16 = -0.625: the curve bends away from the next key, unlike linear.
  const glm::vec3 m = s.atFrame(5).objects[0].transform.translate;
  EXPECT_NEAR(m.x, 5.0f, 1e-5f);
  EXPECT_NEAR(m.y, -0.625f, 1e-5f);
}

TEST(WorldGeometry, FlattensObjectsWithTransformedNormalsAndIds) {
  const Scene s = parseScene(R"({
    "camera": {"position": [0, 1, 5], "look_at": [0, 0, 0]},
    "objects": [{"name": "floor", "primitive": "plane", "size": [2, 2]},
                {"name": "wall", "primitive": "plane", "size": [2, 2],
                 "transform": {"rotate_deg": [90, 0, 0], "scale": [1, 1, 3], "translate": [0, 1, 0]}}],
    "lights": [{"type": "rect", "size": 1, "position": [0, 3, 0], "normal": [0, -1, 0]}]})",
                             "w.json");
  WorldGeometry w;
  buildWorldGeometry(s.atFrame(0), w);
  ASSERT_EQ(w.triangles.size(), 4u);
  EXPECT_EQ(w.triObject[0], 0u);
  EXPECT_EQ(w.triObject[3], 1u);
  // Rotating +90 deg about x turns the +y normal into +z; non-uniform scale must not tilt it.
  EXPECT_NEAR(w.wsNormals[4].z, 1.0f, 1e-6f);
  EXPECT_NEAR(w.boundsMax.y, 1.0f + 3.0f, 1e-5f);
}

}  // namespace
}  // namespace penumbra
