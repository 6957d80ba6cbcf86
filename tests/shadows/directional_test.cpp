// Directional lights (suns): the reference's rays towards directions, afsm's
// projective frame, and shadow maps fitted to the view, against the closed form of a
// plate's parallel shadow and against each other.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/registry.h"
#include "test_support.h"

namespace penumbra {
namespace {

using Params = std::vector<std::pair<std::string, std::string>>;

// A 1 x 1 plate at height 1 above a 12 x 12 floor, a box and a sphere, under a sun
// travelling along (0.5, -1, 0.2).
std::string sunScene(double angularDeg, int resolution = 160) {
  return R"({
  "camera": {"position": [0, 5, 6], "look_at": [0.5, 0, 0], "fov_y_deg": 50, "resolution": [)" +
         std::to_string(resolution) + ", " + std::to_string(resolution * 3 / 4) + R"(]},
  "objects": [{"name": "floor", "primitive": "plane", "size": [12, 12]},
              {"name": "plate", "primitive": "plane", "size": [1, 1], "transform": {"translate": [0, 1, 0]}},
              {"name": "box", "primitive": "box", "size": [0.6, 0.8, 0.6], "transform": {"translate": [-1.5, 0.4, -1], "rotate_deg": [0, 30, 0]}},
              {"name": "ball", "primitive": "sphere", "radius": 0.4, "transform": {"translate": [1.5, 0.6, 1]}}],
  "lights": [{"name": "sun", "type": "directional", "direction": [0.5, -1, 0.2], "angular_diameter_deg": )" +
         std::to_string(angularDeg) + R"(, "map": {"resolution": 1024}}]
})";
}

struct Rendered {
  LargeVector<float> vis;
  SampleMasks masks;
  LargeVector<ViewSample> samples;
};

Rendered run(const Scene& scene, const std::string& algo, Params p, int threads = 0, int tile = 32) {
  const AlgorithmInfo& info = findAlgorithm(algo);
  if (std::any_of(info.params.begin(), info.params.end(), [](const ParamSpec& s) { return s.key == "dump_masks"; }))
    p.emplace_back("dump_masks", "true");
  ConfiguredAlgorithm a = makeAlgorithm(algo, p);
  FrameRenderer r(test::tiledOptions(tile, threads));
  const FrameOutput& f = r.render(scene, 0, *a.algorithm);
  return {f.lights[0].visibility, f.lights[0].masks, f.view.samples};
}

/// The plate's shadow on the floor, by parallel projection: floor point p is shadowed
/// iff p + t omega (omega towards the sun) meets the plate at height 1; -1 within
/// `band` of the shadow's edge.
int plateShadow(const glm::dvec3& p, const glm::dvec3& omega, double band) {
  const double t = (1.0 - p.y) / omega.y;
  const double x = p.x + omega.x * t, z = p.z + omega.z * t;
  const double e = std::min(0.5 - std::abs(x), 0.5 - std::abs(z));  // > 0 inside
  if (std::abs(e) < band) return -1;
  return e > 0.0 ? 1 : 0;
}

TEST(Directional, TheReferenceCastsThePlatesParallelShadow) {
  const Scene scene = parseScene(sunScene(0.0), "sun.json");
  const glm::dvec3 omega = -glm::normalize(glm::dvec3(0.5, -1, 0.2));
  const Rendered ref = run(scene, "reference", {{"samples", "1"}});
  int shadowed = 0, lit = 0, checked = 0;
  for (std::size_t i = 0; i < ref.samples.size(); ++i) {
    const ViewSample& s = ref.samples[i];
    if (!s.covered() || s.objectId != 0) continue;
    // Away from the box's and the ball's shadows (they lie at x < -0.5 or z > 0.6).
    const glm::dvec3 p(s.wsPos);
    if (p.x < -0.6 || p.z > 0.7 || p.z < -0.9) continue;
    const int expected = plateShadow(p, omega, 1e-3);
    if (expected < 0) continue;
    ++checked;
    EXPECT_EQ(ref.vis[i], expected ? 0.0f : 1.0f) << "floor point " << p.x << "," << p.z;
    (expected ? shadowed : lit) += 1;
  }
  EXPECT_GT(shadowed, 100);
  EXPECT_GT(lit, 300);
}

TEST(Directional, HardAfsmIsTheOneRayReferenceUnderASun) {
  const Scene scene = parseScene(sunScene(0.53), "sun.json");
  const Rendered ref = run(scene, "reference", {{"samples", "1"}});
  const Rendered afsm = run(scene, "afsm", {{"samples", "1"}});
  std::size_t covered = 0, differ = 0, shadowed = 0;
  for (std::size_t i = 0; i < ref.samples.size(); ++i) {
    if (!ref.samples[i].covered()) continue;
    ++covered;
    differ += ref.vis[i] != afsm.vis[i];
    shadowed += ref.vis[i] == 0.0f;
  }
  std::printf("hard sun: afsm differs from the 1-ray reference on %zu of %zu pixels\n", differ, covered);
  EXPECT_GT(shadowed, covered / 40);
  EXPECT_LE(differ, covered / 10000 + 1);
}

TEST(Directional, SoftAfsmAgreesWithTheReferenceSampleBySample) {
  const Scene scene = parseScene(sunScene(6.0), "sun.json");
  const Rendered ref = run(scene, "reference", {{"samples", "64"}});
  const Rendered afsm = run(scene, "afsm", {{"samples", "64"}});
  ASSERT_EQ(ref.masks.sampleSet, afsm.masks.sampleSet);
  std::uint64_t differ = 0, pairs = 0, penumbra = 0;
  for (std::size_t p = 0; p < ref.samples.size(); ++p) {
    if (!ref.samples[p].covered()) continue;
    for (int k = 0; k < ref.masks.wordsPerPixel; ++k)
      differ += static_cast<std::uint64_t>(__builtin_popcountll(ref.masks.pixel(p)[k] ^ afsm.masks.pixel(p)[k]));
    pairs += 64;
    penumbra += ref.vis[p] > 0.02f && ref.vis[p] < 0.98f;
  }
  std::printf("soft sun: afsm agrees on %.6f of %llu pairs (%llu penumbra pixels)\n",
              1.0 - static_cast<double>(differ) / pairs, static_cast<unsigned long long>(pairs),
              static_cast<unsigned long long>(penumbra));
  EXPECT_GT(penumbra, 100u);  // a 6-degree sun: wide penumbrae
  EXPECT_GE(1.0 - static_cast<double>(differ) / pairs, 0.999);
}

TEST(Directional, TheSunsSamplesAreDirectionsWithinItsDisk) {
  const Scene scene = parseScene(sunScene(6.0), "sun.json");
  const Emitter e = scene.lights[0].emitter();
  const LightSampleSet set(LightSampleSettings{256, SamplePattern::Jittered, 3, false}, 0);
  const std::vector<glm::vec3> dirs = set.worldPositions(e);
  const double cosMax = std::cos(glm::radians(3.0));
  double minCos = 1.0;
  for (const glm::vec3& d : dirs) {
    EXPECT_NEAR(glm::length(glm::dvec3(d)), 1.0, 1e-6);
    minCos = std::min(minCos, glm::dot(glm::dvec3(d), e.wsToLight));
  }
  // tan of the largest angle is at most tan(3 deg); stratification reaches near it.
  EXPECT_GE(minCos, cosMax - 1e-7);
  EXPECT_LT(minCos, std::cos(glm::radians(2.5)));
  const LightSampleSet one(LightSampleSettings{1, SamplePattern::Jittered, 0, false}, 0);
  EXPECT_NEAR(glm::length(glm::dvec3(one.worldPositions(e)[0]) - e.wsToLight), 0.0, 1e-7);
}

TEST(Directional, HardShadowMapsFitTheViewAndAgreeAwayFromEdges) {
  const Scene scene = parseScene(sunScene(0.0), "sun.json");
  const Rendered ref = run(scene, "reference", {{"samples", "1"}});
  const Rendered hard = run(scene, "hard", {});
  std::size_t covered = 0, differ = 0;
  for (std::size_t i = 0; i < ref.samples.size(); ++i) {
    if (!ref.samples[i].covered()) continue;
    ++covered;
    differ += ref.vis[i] != hard.vis[i];
  }
  std::printf("hard sun, 1024^2 fitted map: %zu of %zu pixels differ from the exact shadow\n", differ, covered);
  // Only pixels at shadow edges (a texel-wide band) and near the objects' contact
  // points can differ.
  EXPECT_LT(differ, covered / 50);
}

TEST(Directional, ResultsAreIdenticalAcrossThreadsAndTiles) {
  const Scene scene = parseScene(sunScene(3.0, 96), "sun.json");
  for (const std::string algo : {"afsm", "reference", "hard", "pcss"}) {
    const Params p = algo == "afsm" || algo == "reference" ? Params{{"samples", "16"}} : Params{};
    const Rendered a = run(scene, algo, p, 1, 8), b = run(scene, algo, p, 3, 128);
    EXPECT_EQ(a.vis, b.vis) << algo;
  }
}

}  // namespace
}  // namespace penumbra
