// The ground truth checked against the exact solution: the Embree reference with
// N light samples against closed-form visibility on the `analytic` scenes.
#include <gtest/gtest.h>

#include <cmath>

#include "penumbra/core/error.h"
#include "penumbra/scenes/primitives.h"
#include "penumbra/shadows/registry.h"
#include "penumbra/shadows/analytic.h"
#include "penumbra/render/frame_renderer.h"
#include "test_support.h"

namespace penumbra {
namespace {

TEST(Analytic, UnionAreaOfOverlappingRectangles) {
  // Two 2x2 squares overlapping in a 1x1 corner, and a third inside the first.
  const AxisRect r[] = {{0, 2, 0, 2, 0}, {1, 3, 1, 3, 0}, {0.5, 1.5, 0.5, 1.5, 0}};
  EXPECT_DOUBLE_EQ(unionArea(r), 4.0 + 4.0 - 1.0);
  EXPECT_DOUBLE_EQ(unionArea(std::span<const AxisRect>()), 0.0);
}

TEST(Analytic, ClosedFormAlongTheCentreLineOfTheAnalyticScene) {
  // Light [-0.5, 0.5]^2 at y = 4, occluder [-0.4, 0.4]^2 at y = 2, ground y = 0.
  // From p = (x, 0, 0) the occluder projects to [-0.8 - x, 0.8 - x] (scale 2), so
  // V = 0 for |x| <= 0.3, V = |x| - 0.3 for 0.3 <= |x| <= 1.3, and V = 1 beyond.
  const AxisRect light{-0.5, 0.5, -0.5, 0.5, 4.0};
  const AxisRect occ[] = {{-0.4, 0.4, -0.4, 0.4, 2.0}};
  for (double x : {0.0, 0.2, 0.3, 0.45, 0.8, 1.1, 1.3, 2.0}) {
    const double expected = std::clamp(std::abs(x) - 0.3, 0.0, 1.0);
    EXPECT_NEAR(analyticVisibility(light, occ, {x, 0.0, 0.0}), expected, 1e-12) << x;
    EXPECT_NEAR(analyticVisibility(light, occ, {-x, 0.0, 0.0}), expected, 1e-12) << -x;
  }
  // On the occluder's own top nothing is above it: fully lit.
  EXPECT_DOUBLE_EQ(analyticVisibility(light, occ, {0.1, 2.0, 0.1}), 1.0);
}

/// Renders `scene` with `algo` at a reduced resolution; returns light 0's visibility.
struct Rendered {
  std::vector<float> vis;
  std::vector<std::uint8_t> covered;
};
Rendered render(Scene scene, const std::string& algo, std::vector<std::pair<std::string, std::string>> params,
                int width, int threads = 0, int tile = 32) {
  scene.camera.height = scene.camera.height * width / scene.camera.width;
  scene.camera.width = width;
  ConfiguredAlgorithm a = makeAlgorithm(algo, params);
  FrameRenderer r(test::tiledOptions(tile, threads));
  const FrameOutput& f = r.render(scene, 0, *a.algorithm);
  Rendered out{{f.lights[0].visibility.begin(), f.lights[0].visibility.end()}, {}};
  for (const auto& s : f.view.samples) out.covered.push_back(s.covered());
  return out;
}

struct ErrorSummary {
  double mean = 0.0, max = 0.0, penumbraMean = 0.0;
};
ErrorSummary compareTo(const Rendered& a, const Rendered& exact) {
  ErrorSummary e;
  int n = 0, np = 0;
  for (std::size_t i = 0; i < a.vis.size(); ++i) {
    if (!exact.covered[i]) continue;
    const double d = std::abs(a.vis[i] - exact.vis[i]);
    e.mean += d;
    e.max = std::max(e.max, d);
    ++n;
    if (exact.vis[i] > 0.0f && exact.vis[i] < 1.0f) {
      e.penumbraMean += d;
      ++np;
    }
  }
  e.mean /= n;
  e.penumbraMean /= std::max(np, 1);
  return e;
}

TEST(Reference, MatchesExactVisibilityWith1024Samples) {
  for (const char* name : {"analytic", "analytic_overlap"}) {
    SCOPED_TRACE(name);
    const Scene scene = loadScene(test::builtinScene(name));
    const Rendered exact = render(scene, "analytic", {}, 320);
    const Rendered ref = render(scene, "reference", {{"samples", "1024"}}, 320);
    const ErrorSummary e = compareTo(ref, exact);
    EXPECT_LE(e.mean, 0.005);
    EXPECT_LE(e.max, 0.05);
    RecordProperty(std::string(name) + "_mean_abs_error", std::to_string(e.mean));
    RecordProperty(std::string(name) + "_max_abs_error", std::to_string(e.max));
  }
}

TEST(Reference, ErrorShrinksAsTheSampleCountGrows) {
  const Scene scene = loadScene(test::builtinScene("analytic_overlap"));
  const Rendered exact = render(scene, "analytic", {}, 200);
  double previous = 1.0;
  std::string trend;
  for (int n : {16, 64, 256, 1024, 4096}) {
    const ErrorSummary e = compareTo(render(scene, "reference", {{"samples", std::to_string(n)}}, 200), exact);
    trend += " N=" + std::to_string(n) + ": " + std::to_string(e.penumbraMean);
    EXPECT_LT(e.penumbraMean, previous) << trend;
    previous = e.penumbraMean;
  }
  // Stratified sampling of a straight edge converges like N^-3/4; across the full
  // 16 -> 4096 range the mean penumbra error must fall by well over 10x.
  const double first = compareTo(render(scene, "reference", {{"samples", "16"}}, 200), exact).penumbraMean;
  EXPECT_LT(previous, first / 10.0) << trend;
}

TEST(Reference, IdenticalAcrossThreadsAndTiles) {
  const Scene scene = loadScene(test::builtinScene("analytic_overlap"));
  const Rendered a = render(scene, "reference", {{"samples", "64"}}, 160, 1, 8);
  const Rendered b = render(scene, "reference", {{"samples", "64"}}, 160, 2, 64);
  const Rendered c = render(scene, "reference", {{"samples", "64"}, {"query", "stream"}}, 160, 4, 16);
  EXPECT_EQ(a.vis, b.vis);
  EXPECT_EQ(a.vis, c.vis);  // the query path changes speed, never the answer
}

TEST(Analytic, RejectsScenesItDoesNotApplyTo) {
  auto errorOf = [](const Scene& scene) {
    try {
      (void)render(scene, "analytic", {}, 64);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  // A sphere among the rectangles.
  Scene withSphere = loadScene(test::builtinScene("analytic"));
  withSphere.objects.push_back(Object{"ball", std::make_shared<const TriangleMesh>(makeSphere(0.3f)), {}, glm::vec3(0.8f), ""});
  EXPECT_NE(errorOf(withSphere).find("object 'ball' is not a horizontal axis-aligned rectangle"), std::string::npos)
      << errorOf(withSphere);
  // A tilted light.
  Scene tilted = loadScene(test::builtinScene("analytic"));
  tilted.lights[0].wsNormal = glm::normalize(glm::vec3(0.3f, -1.0f, 0.0f));
  // Named by the scene file and the light's place, as scene errors are.
  const std::string place = test::builtinScene("analytic").string() + ": /lights/0: ";
  EXPECT_NE(errorOf(tilted).find(place + "the analytic truth needs a rect light facing straight down"), std::string::npos)
      << errorOf(tilted);
  Scene disk = loadScene(test::builtinScene("analytic"));
  disk.lights[0].shape = LightShape::Disk;
  EXPECT_NE(errorOf(disk).find("'square' is a disk light"), std::string::npos) << errorOf(disk);
}

}  // namespace
}  // namespace penumbra
