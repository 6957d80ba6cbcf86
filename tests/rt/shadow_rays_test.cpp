// Shadow-ray kernel: horizon rule, origin offset, and agreement of the three
// Embree query paths bit by bit.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "penumbra/core/sampling.h"
#include "penumbra/rt/shadow_rays.h"
#include "penumbra/scenes/primitives.h"
#include "test_support.h"

namespace penumbra {
namespace {

TEST(ShadowRays, OffsetMovesAlongTheNormalForAnyScale) {
  for (float s : {1e-3f, 0.02f, 1.0f, 1e3f, 1e5f}) {
    const glm::vec3 p(0.3f * s, -0.7f * s, 0.1f * s), n = glm::normalize(glm::vec3(1, 2, -1));
    const glm::vec3 o = offsetRayOrigin(p, n);
    const float along = glm::dot(o - p, n);
    EXPECT_GT(along, 0.0f) << s;
    EXPECT_LT(along, 1e-4f * std::max(1.0f, s)) << s;  // a few hundred ulps, not a visible gap
  }
}

WorldGeometry groundAndSquare() {
  WorldGeometry w;
  auto add = [&](const TriangleMesh& m, glm::vec3 t) {
    const auto base = static_cast<unsigned>(w.wsPositions.size());
    for (const auto& p : m.positions) w.wsPositions.push_back(p + t);
    for (const auto& n : m.normals) w.wsNormals.push_back(n);
    for (const auto& tri : m.triangles) {
      w.triangles.push_back(tri + base);
      w.triObject.push_back(0);
    }
  };
  add(makePlane(10, 10), {0, 0, 0});
  add(makePlane(0.5f, 0.5f), {0, 1, 0});
  return w;
}

/// 64 jittered samples of a 0.4 x 0.4 rect light at `centre`, facing down.
std::vector<glm::vec3> rectLightSamples(const glm::vec3& centre) {
  Light l;
  l.shape = LightShape::Rect;
  l.wsPosition = centre;
  l.wsNormal = {0, -1, 0};
  l.size = {0.4f, 0.4f};
  return LightSampleSet({64, SamplePattern::Jittered, 0, false}, 0).worldPositions(l.emitter());
}

TEST(ShadowRays, UmbraPenumbraAndHorizon) {
  EmbreeScene scene;
  scene.build(groundAndSquare());
  const auto samples = rectLightSamples({0, 2, 0});
  std::vector<std::uint64_t> mask(1);
  ShadowRayCounts c;
  // Directly under the square: its projection from p covers the whole light.
  EXPECT_EQ(traceReceiver(scene, {0, 0, 0}, {0, 1, 0}, samples, RayQuery::Packet16, mask, c), 0);
  EXPECT_EQ(mask[0], ~0ull);
  // Far away: nothing in between.
  EXPECT_EQ(traceReceiver(scene, {4, 0, 4}, {0, 1, 0}, samples, RayQuery::Packet16, mask, c), 64);
  EXPECT_EQ(mask[0], 0ull);
  // A receiver facing down sees every sample behind its own plane: no rays traced.
  const std::uint64_t traced = c.traced;
  EXPECT_EQ(traceReceiver(scene, {4, 0, 4}, {0, -1, 0}, samples, RayQuery::Packet16, mask, c), 0);
  EXPECT_EQ(c.traced, traced);
  EXPECT_EQ(c.belowHorizon, 64u);
  // The top of the occluder itself is fully lit: the offset avoids self-hits.
  EXPECT_EQ(traceReceiver(scene, {0.1f, 1, 0.1f}, {0, 1, 0}, samples, RayQuery::Single, mask, c), 64);
}

TEST(ShadowRays, AReceiverOnAConcaveRightAngledCreaseIsNotShadowedByTheOtherFace) {
  // A floor (y = 0) meeting a wall (x = 4) at 90 degrees; the receiver lies on the
  // shared edge, as a view sample clamped onto it does. Its normal (0, 1, 0) has no x,
  // so the offset origin stays in the wall's plane, and the segments to a light in
  // the open corner leave the wall at their first point: every sample is visible.
  // With t starting at 0, Embree reported a hit at t = 0 for all of them.
  WorldGeometry w;
  w.wsPositions = {{-4, 0, -4}, {4, 0, -4}, {4, 0, 4}, {-4, 0, 4}, {4, 0, -4}, {4, 4, -4}, {4, 4, 4}, {4, 0, 4}};
  w.wsNormals = {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}, {0, 1, 0}, {-1, 0, 0}, {-1, 0, 0}, {-1, 0, 0}, {-1, 0, 0}};
  w.triangles = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}};
  w.triObject = {0, 0, 0, 0};
  EmbreeScene scene;
  scene.build(w);
  const auto samples = rectLightSamples({0, 2, 0});
  std::vector<std::uint64_t> mask(1);
  ShadowRayCounts c;
  for (const RayQuery q : {RayQuery::Single, RayQuery::Packet16, RayQuery::Stream})
    for (const float z : {-1.0f, 0.0f, 0.37f}) {
      EXPECT_EQ(traceReceiver(scene, {4, 0, z}, {0, 1, 0}, samples, q, mask, c), 64) << "z " << z;
      EXPECT_EQ(mask[0], 0ull);
    }
  // A directional light low over the floor, from the open side (towards -x).
  const std::vector<glm::vec3> sun = {glm::normalize(glm::vec3(-1, 0.5f, 0)),
                                      glm::normalize(glm::vec3(-1, 0.3f, 0.2f))};
  SamplePositions dirs;
  dirs.assign(sun, /*areDirections=*/true);
  for (const RayQuery q : {RayQuery::Single, RayQuery::Packet16, RayQuery::Stream})
    EXPECT_EQ(traceReceiver(scene, {4, 0, 0.37f}, {0, 1, 0}, dirs, q, mask, c), 2);
  // The wall still shadows what it should: a receiver on the floor beyond it.
  EXPECT_EQ(traceReceiver(scene, {5, 0, 0}, {0, 1, 0}, samples, RayQuery::Packet16, mask, c), 0);
  // And a contact shadow still counts: a sheet 5e-5 above the floor (3.5e-5 above the
  // offset origin, t of about 1.7e-5 on segments of about 2, far beyond t = 1e-7).
  WorldGeometry sheet;
  sheet.wsPositions = {{-2.1f, 5e-5f, 0.9f}, {-1.9f, 5e-5f, 0.9f}, {-1.9f, 5e-5f, 1.1f}, {-2.1f, 5e-5f, 1.1f}};
  sheet.wsNormals.assign(4, {0, 1, 0});
  sheet.triangles = {{0, 2, 1}, {0, 3, 2}};
  sheet.triObject = {0, 0};
  EmbreeScene contact;
  contact.build(sheet);
  const auto above = rectLightSamples({-2, 2, 1});
  for (const RayQuery q : {RayQuery::Single, RayQuery::Packet16, RayQuery::Stream})
    EXPECT_EQ(traceReceiver(contact, {-2, 0, 1}, {0, 1, 0}, above, q, mask, c), 0);
}

TEST(ShadowRays, SinglePacketAndStreamAgreeBitByBitOnAMesh) {
  PENUMBRA_REQUIRE_MESHES();
  const Scene s = loadScene(test::builtinScene("bunny")).atFrame(0);
  WorldGeometry w;
  buildWorldGeometry(s, w);
  EmbreeScene scene;
  scene.build(w);
  const auto samples = LightSampleSet({256, SamplePattern::Jittered, 4, false}, 0).worldPositions(s.lights[0].emitter());
  std::mt19937 rng(5);
  std::uniform_int_distribution<std::size_t> pick(0, w.triangles.size() - 1);
  std::uniform_real_distribution<float> bary(0.0f, 1.0f);
  int partial = 0;
  for (int i = 0; i < 300; ++i) {
    const glm::uvec3 t = w.triangles[pick(rng)];
    float a = bary(rng), b = bary(rng);
    if (a + b > 1.0f) {
      a = 1.0f - a;
      b = 1.0f - b;
    }
    const glm::vec3 p0 = w.wsPositions[t.x], p1 = w.wsPositions[t.y], p2 = w.wsPositions[t.z];
    const glm::vec3 p = p0 + a * (p1 - p0) + b * (p2 - p0);
    glm::vec3 n = glm::normalize(glm::cross(p1 - p0, p2 - p0));
    if (glm::dot(n, s.lights[0].wsPosition - p) < 0.0f) n = -n;
    std::vector<std::uint64_t> m1(4), m16(4), mS(4);
    ShadowRayCounts c;
    const int v1 = traceReceiver(scene, p, n, samples, RayQuery::Single, m1, c);
    const int v16 = traceReceiver(scene, p, n, samples, RayQuery::Packet16, m16, c);
    const int vS = traceReceiver(scene, p, n, samples, RayQuery::Stream, mS, c);
    ASSERT_EQ(m1, m16) << "receiver " << i;
    ASSERT_EQ(m1, mS) << "receiver " << i;
    EXPECT_EQ(v1, v16);
    EXPECT_EQ(v1, vS);
    partial += v1 > 0 && v1 < 256;
  }
  EXPECT_GT(partial, 5);  // some receivers really are in a penumbra
}

}  // namespace
}  // namespace penumbra
