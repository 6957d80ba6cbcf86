// Hard shadow mapping against the analytic footprint: a spot light above a box
// floating over a ground plane. A ground point is in shadow exactly when the
// segment from it to the light crosses the box; away from a one-texel band around
// the footprint's boundary the shadow map must agree.
#include <gtest/gtest.h>

#include <cmath>

#include "penumbra/shadows/registry.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/hard.h"
#include "penumbra/render/shading.h"
#include "test_support.h"

namespace penumbra {
namespace {

const glm::dvec3 kBoxMin(-0.2, 0.9, -0.6), kBoxMax(0.8, 1.5, 0.2);
const glm::dvec3 kLight(0.8, 4.0, 0.5);

const char* kScene = R"({
  "camera": {"position": [0, 6, 5], "look_at": [0, 0, 0], "fov_y_deg": 50, "resolution": [320, 240]},
  "objects": [{"name": "ground", "primitive": "plane", "size": [12, 12]},
              {"name": "box", "primitive": "box", "size": [1.0, 0.6, 0.8], "transform": {"translate": [0.3, 1.2, -0.2]}}],
  "lights": [{"name": "spot", "type": "spot", "fov_deg": 100, "position": [0.8, 4.0, 0.5], "look_at": [0, 0, 0],
              "map": {"resolution": 512}}]
})";

/// Slab test: does the segment p -> q cross the axis-aligned box?
bool segmentHitsBox(const glm::dvec3& p, const glm::dvec3& q) {
  double t0 = 0.0, t1 = 1.0;
  const glm::dvec3 d = q - p;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-15) {
      if (p[a] < kBoxMin[a] || p[a] > kBoxMax[a]) return false;
      continue;
    }
    double ta = (kBoxMin[a] - p[a]) / d[a], tb = (kBoxMax[a] - p[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

/// Analytic shadow at ground point p, or -1 if within 1.5 texels of the boundary
/// (tested at the ground points seen through neighbouring light-image positions).
int clearAnalyticShadow(const RasterView& lightView, const glm::dvec3& p) {
  const glm::dvec3 s = lightView.project(p);
  int value = -1;
  for (double dy : {-1.5, 0.0, 1.5})
    for (double dx : {-1.5, 0.0, 1.5}) {
      const Ray r = lightView.ray(s.x + dx, s.y + dy);
      const glm::dvec3 q = r.origin + r.dir * (-r.origin.y / r.dir.y);
      const int v = segmentHitsBox(q, kLight) ? 1 : 0;
      if (value == -1) value = v;
      if (v != value) return -1;
    }
  return value;
}

struct Tally {
  int shadowMatches = 0, litMatches = 0, mismatches = 0;
};

Tally compare(const FrameOutput& f) {
  Tally t;
  const auto& vis = f.lights[0].visibility;
  for (std::size_t i = 0; i < f.view.samples.size(); ++i) {
    const ViewSample& s = f.view.samples[i];
    if (!s.covered() || s.objectId != 0) continue;  // ground only
    const int expected = clearAnalyticShadow(f.lights[0].maps[0].view, glm::dvec3(s.wsPos));
    if (expected < 0) continue;
    const bool shadowed = vis[i] < 0.5f;
    if (shadowed != (expected == 1)) ++t.mismatches;
    else if (shadowed) ++t.shadowMatches;
    else ++t.litMatches;
  }
  return t;
}

TEST(HardShadows, MatchAnalyticBoxFootprintAwayFromTheTexelBand) {
  const Scene scene = parseScene(kScene, "hard.json");
  ConfiguredAlgorithm hard = makeAlgorithm("hard", {});
  FrameRenderer r(RenderOptions{});
  const FrameOutput& f = r.render(scene, 0, *hard.algorithm);
  const Tally t = compare(f);
  EXPECT_EQ(t.mismatches, 0);
  EXPECT_GT(t.shadowMatches, 1000);  // the footprint is really there
  EXPECT_GT(t.litMatches, 10000);
}

TEST(HardShadows, ZeroBiasProducesAcneThatTheDefaultBiasRemoves) {
  const Scene scene = parseScene(kScene, "hard.json");
  FrameRenderer r(RenderOptions{});
  ConfiguredAlgorithm unbiased = makeAlgorithm("hard", {{"bias", "0"}, {"slope_bias", "0"}});
  const Tally t = compare(r.render(scene, 0, *unbiased.algorithm));
  // Without bias the ground compares against its own depth at the texel centre,
  // so a large share of clearly lit pixels self-shadow (over-darkening).
  EXPECT_GT(t.mismatches, t.litMatches / 10);
}

TEST(HardShadows, OutsideTheMapFrustumIsLitAndBackFacingIsShadowed) {
  const Scene scene = parseScene(kScene, "hard.json");
  FrameRenderer r(RenderOptions{});
  ConfiguredAlgorithm hard = makeAlgorithm("hard", {});
  const FrameOutput& f = r.render(scene, 0, *hard.algorithm);
  const LightDepthMap& map = f.lights[0].maps[0];
  ViewSample s;
  s.triId = 0;
  s.objectId = 0;
  s.wsGeomNormal = s.wsNormal = {0, 1, 0};
  s.wsPos = {40.0f, 0.0f, 40.0f};  // far outside the 100-degree cone
  EXPECT_EQ(hardShadowVisibility(s, kLight, map, HardShadowParams{}), 1.0f);
  s.wsPos = {0.0f, 0.0f, 0.0f};
  s.wsGeomNormal = {0, -1, 0};  // faces away from the light
  EXPECT_EQ(hardShadowVisibility(s, kLight, map, HardShadowParams{}), 0.0f);
  EXPECT_EQ(hardShadowVisibility(ViewSample{}, kLight, map, HardShadowParams{}), 1.0f);  // background
}

TEST(Shading, LambertTimesEmitterCosinePlusAmbient) {
  const Scene scene = parseScene(R"({
    "camera": {"position": [0, 3, 0.001], "look_at": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 10, "resolution": [8, 8]},
    "ambient": 0.1,
    "objects": [{"name": "ground", "primitive": "plane", "size": [4, 4], "albedo": 0.5}],
    "lights": [{"type": "rect", "size": 0.5, "position": [0, 2, 0], "normal": [0, -1, 0], "intensity": 0.8}]})",
                                 "shade.json");
  FrameRenderer r(RenderOptions{});
  ConfiguredAlgorithm hard = makeAlgorithm("hard", {});
  const FrameOutput& f = r.render(scene, 0, *hard.algorithm);
  // Near the image centre the light is straight above: cos = 1 at both ends.
  const glm::vec3 c = f.linearRgb[4 * 8 + 4];
  const glm::vec3 p = f.view.at(4, 4).wsPos;
  const glm::vec3 l = glm::normalize(glm::vec3(0, 2, 0) - p);
  const float expected = 0.5f * (0.1f + 0.8f * l.y * l.y);
  EXPECT_NEAR(c.r, expected, 1e-5f);
  EXPECT_EQ(linearToSrgb8(0.0f), 0);
  EXPECT_EQ(linearToSrgb8(1.0f), 255);
  EXPECT_EQ(linearToSrgb8(0.5f), 188);  // sRGB(0.5) = 0.7354
}

}  // namespace
}  // namespace penumbra
