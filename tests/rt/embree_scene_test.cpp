// Embree wrapper: occlusion and nearest-hit queries against hand-placed geometry.
#include <gtest/gtest.h>

#include "penumbra/rt/embree_scene.h"
#include "penumbra/scenes/primitives.h"

namespace penumbra {
namespace {

WorldGeometry unitSquareAt(float y) {
  WorldGeometry w;
  w.wsPositions = {{-0.5f, y, -0.5f}, {0.5f, y, -0.5f}, {0.5f, y, 0.5f}, {-0.5f, y, 0.5f}};
  w.wsNormals.assign(4, glm::vec3(0, 1, 0));
  w.triangles = {{0, 2, 1}, {0, 3, 2}};
  w.triObject = {0, 0};
  return w;
}

TEST(EmbreeScene, OccludedRespectsTheSegment) {
  EmbreeScene s;
  s.build(unitSquareAt(1.0f));
  const glm::vec3 up(0, 1, 0);
  EXPECT_TRUE(s.occluded({0, 0, 0}, up, 0.0f, 2.0f));
  EXPECT_FALSE(s.occluded({0, 0, 0}, up, 0.0f, 0.99f));      // stops short of the square
  EXPECT_FALSE(s.occluded({0.6f, 0, 0}, up, 0.0f, 2.0f));     // passes beside it
  EXPECT_TRUE(s.occluded({0, 2, 0}, -up, 0.0f, 2.0f));        // back side counts too
}

TEST(EmbreeScene, IntersectReturnsTheTriangleIdAndDistance) {
  EmbreeScene s;
  s.build(unitSquareAt(1.0f));
  float t = 0.0f;
  const unsigned id = s.intersect({0.25f, 0, -0.2f}, {0, 1, 0}, 0.0f, 10.0f, t);
  ASSERT_NE(id, EmbreeScene::kNoHit);
  EXPECT_LT(id, 2u);
  EXPECT_NEAR(t, 1.0f, 1e-6f);
  EXPECT_EQ(s.intersect({3, 0, 0}, {0, 1, 0}, 0.0f, 10.0f, t), EmbreeScene::kNoHit);
}

TEST(EmbreeScene, RefitMovesTheGeometry) {
  EmbreeScene s;
  s.build(unitSquareAt(1.0f));
  EXPECT_FALSE(s.refitted());
  s.build(unitSquareAt(3.0f));
  EXPECT_TRUE(s.refitted());
  EXPECT_FALSE(s.occluded({0, 0, 0}, {0, 1, 0}, 0.0f, 2.0f));
  EXPECT_TRUE(s.occluded({0, 0, 0}, {0, 1, 0}, 0.0f, 4.0f));
}

}  // namespace
}  // namespace penumbra
