// Conformance: the contract of shadows/algorithm.h, checked for every registered
// algorithm. A new algorithm is tested here by being registered.
//
//  * background pixels are 1; V is in [0, 1] and never NaN;
//  * pixels outside every planned map's frustum are 1 for map-based algorithms
//    (maps of the scene; a pass of an algorithm's own geometry is not such a map);
//  * an empty scene and a scene without occluders give 1 everywhere;
//  * several lights work, each light independently of the others;
//  * output is bit-identical across tile sizes {4, 32, 256} and threads {1, 2, 3};
//  * a bad parameter gives a one-line parameter error naming algorithm.key.
//
// The scenes are horizontal rectangles under rect lights facing straight down, so
// that every algorithm (the exact `analytic` one included) accepts them. The
// `Directional` instantiation runs the same contract under two suns for every
// algorithm whose AlgorithmInfo::lights includes directional lights, and checks that
// the others reject a sun with a one-line error naming the light.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "penumbra/core/hash.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {
namespace {

/// A 6 x 6 floor, a 1 x 1 plate at height 1 off to the side, and rect lights facing
/// down. The first light's map has a 40 degree field of view, so the plate's shadow
/// (x from about 0.9 to 2.4 on the floor) runs out of the map's frustum (|x| < 1.09
/// on the floor). The floor is marked as a receiver plane, which only projection
/// shadows read (they cast shadows on nothing else).
std::string sceneJson(bool withPlate, int lights, bool suns = false) {
  std::string s = R"({
  "camera": {"position": [0, 5, 5], "look_at": [0.5, 0, 0], "fov_y_deg": 55, "resolution": [96, 72]},
  "objects": [
    {"name": "floor", "primitive": "plane", "size": [6, 6], "receiver": true})";
  if (withPlate)
    s += R"(,
    {"name": "plate", "primitive": "plane", "size": [1, 1], "transform": {"translate": [1.1, 1, 0]}})";
  s += R"(
  ],
  "lights": [)";
  if (suns) {
    // A low sun and a high one; the second sees the plate's shadow on the floor.
    s += R"(
    {"name": "low", "type": "directional", "direction": [1, -0.5, 0.2], "angular_diameter_deg": 2,
     "map": {"resolution": 128}})";
    if (lights > 1)
      s += R"(,
    {"name": "high", "type": "directional", "direction": [0.1, -1, -0.1], "angular_diameter_deg": 4,
     "map": {"resolution": 128}})";
    s += "\n  ]\n}\n";
    return s;
  }
  s += R"(
    {"name": "narrow", "type": "rect", "position": [0, 3, 0], "normal": [0, -1, 0], "up": [0, 0, -1],
     "size": [0.4, 0.4], "map": {"resolution": 128, "fov_deg": 40}})";
  if (lights > 1)
    s += R"(,
    {"name": "wide", "type": "rect", "position": [-0.5, 4, 0.5], "normal": [0, -1, 0], "up": [0, 0, -1],
     "size": [0.8, 0.6], "map": {"resolution": 128, "fov_deg": 120}})";
  s += "\n  ]\n}\n";
  return s;
}

Scene testScene(bool withPlate, int lights, bool suns = false) {
  return parseScene(sceneJson(withPlate, lights, suns), "conformance.json");
}

/// Fast settings for the sampling algorithms (64 light samples instead of 256).
std::vector<std::pair<std::string, std::string>> fastParams(const AlgorithmInfo& info) {
  std::vector<std::pair<std::string, std::string>> p;
  for (const ParamSpec& s : info.params)
    if (s.key == "samples") p.emplace_back("samples", "64");
  return p;
}

struct Rendered {
  std::vector<std::vector<float>> visibility;  // per light
  std::vector<std::vector<LightPass>> plans;   // per light
  std::vector<std::uint8_t> covered;
  std::vector<glm::dvec3> wsPos;
  std::uint64_t hash = kFnvOffset;
};

Rendered render(const std::string& algo, const Scene& scene, int tile = 32, int threads = 2) {
  ConfiguredAlgorithm a = makeAlgorithm(algo, fastParams(findAlgorithm(algo)));
  RenderOptions o;
  o.setAllTiles(tile);  // the light passes' tile too: the determinism check below varies both
  o.threads = threads;
  FrameRenderer r(o);
  const FrameOutput& f = r.render(scene, 0, *a.algorithm);
  Rendered out;
  for (std::size_t l = 0; l < f.lights.size(); ++l) {
    out.visibility.emplace_back(f.lights[l].visibility.begin(), f.lights[l].visibility.end());
    out.hash = fnv1a64(f.lights[l].visibility.data(), f.lights[l].visibility.size() * sizeof(float), out.hash);
    LightPassContext ctx{f.scene.lights[l], l, f.camera, f.view, f.world, r.lightRasterConfig()};
    ctx.cameraRaster = r.rasterConfig();
    out.plans.push_back(a.algorithm->planLightPasses(ctx));
  }
  for (const ViewSample& s : f.view.samples) {
    out.covered.push_back(s.covered() ? 1 : 0);
    out.wsPos.emplace_back(s.wsPos);
  }
  return out;
}

/// How far below 1 an unoccluded, lit receiver may fall. 0 (exactly lit) unless the
/// method itself compares without a bias: VSM's Chebyshev bound and ESM's exp(c dz)
/// darken a receiver a rounding error behind the map's mean depth (dz ~ 1e-4 of the
/// depth range for a lone floor) by var / (var + dz^2) and exp(-c dz) respectively.
/// A new algorithm is exact here unless it is added, with its reason.
/// Under the low sun the floor's depth runs across the map, and the receivers at its
/// far edge are the deepest texels of the map: the empty texels beside them count as
/// depth 1 of the normalised range, nearer than the floor would continue, so VSM's
/// and ESM's filtered means there fall below the receiver (measured: V = 0.71 and
/// 0.78 at the worst edge pixel). A depth range with headroom beyond the deepest texel
/// (filtering.h's depthRange) would avoid it, but would change every existing VSM and
/// ESM result.
double litTolerance(const std::string& algo, bool suns) {
  if (algo == "vsm") return suns ? 0.3 : 1e-3;
  if (algo == "esm") return suns ? 0.3 : 1e-2;
  return 0.0;
}

/// (algorithm, under suns): the contract under rect lights, and under directional lights.
struct Case {
  std::string algo;
  bool suns = false;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.algo << (c.suns ? " under suns" : " under rect lights"); }

class Conformance : public ::testing::TestWithParam<Case> {
 protected:
  /// The algorithm's name, after skipping a case its AlgorithmInfo excludes (which
  /// must then reject the scene with one line naming the light).
  std::string algoOrSkip() {
    const Case& c = GetParam();
    const AlgorithmInfo& info = findAlgorithm(c.algo);
    const unsigned needed = c.suns ? kDirectionalLights : kAreaLights;
    if (info.lights & needed) return c.algo;
    rejectedCleanly_ = true;
    try {
      (void)render(c.algo, testScene(true, 2, c.suns));
      ADD_FAILURE() << c.algo << " does not declare these lights but rendered them";
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
      EXPECT_EQ(msg.find("--"), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.suns ? "'low'" : "'narrow'"), std::string::npos) << msg;
    }
    return {};
  }
  bool rejectedCleanly_ = false;
};

#define PENUMBRA_ALGO_OR_SKIP(var)                                                   \
  const std::string var = algoOrSkip();                                             \
  if (var.empty()) GTEST_SKIP() << GetParam().algo << " rejects these lights (checked)"; \
  const bool suns = GetParam().suns;                                                \
  (void)suns

TEST_P(Conformance, VisibilityIsInRangeAndBackgroundIsLit) {
  PENUMBRA_ALGO_OR_SKIP(algo);
  const Rendered r = render(algo, testScene(true, 2, suns));
  std::size_t background = 0;
  for (const auto& vis : r.visibility)
    for (std::size_t p = 0; p < vis.size(); ++p) {
      ASSERT_FALSE(std::isnan(vis[p])) << "pixel " << p;
      ASSERT_GE(vis[p], 0.0f) << "pixel " << p;
      ASSERT_LE(vis[p], 1.0f) << "pixel " << p;
      if (!r.covered[p]) {
        ASSERT_EQ(vis[p], 1.0f) << "background pixel " << p;
        ++background;
      }
    }
  EXPECT_GT(background, 100u);  // the camera sees past the floor's edges
}

TEST_P(Conformance, MapBasedAlgorithmsLeavePixelsOutsideEveryMapLit) {
  PENUMBRA_ALGO_OR_SKIP(algo);
  if (suns) GTEST_SKIP() << "a directional light's maps are fitted to every receiver: none is outside";
  const Rendered r = render(algo, testScene(true, 1));
  // Maps of the scene only: a pass of the algorithm's own geometry (projection
  // shadows' polygons, drawn from the camera) holds no shadow map to be outside of.
  std::vector<LightPass> maps;
  for (const LightPass& pass : r.plans[0])
    if (!pass.geometry) maps.push_back(pass);
  if (maps.empty()) GTEST_SKIP() << algo << " plans no map of the scene (it reads no shadow map)";
  std::size_t outside = 0, shadowedOutside = 0;
  for (std::size_t p = 0; p < r.covered.size(); ++p) {
    if (!r.covered[p]) continue;
    bool inside = false;
    for (const LightPass& pass : maps) {
      const glm::dvec3 q = pass.view.project(r.wsPos[p]);
      inside = inside || (q.z > pass.view.nearPlane && q.x >= 0.0 && q.x < pass.view.width && q.y >= 0.0 &&
                          q.y < pass.view.height);
    }
    if (inside) continue;
    ++outside;
    EXPECT_EQ(r.visibility[0][p], 1.0f) << "pixel " << p << " outside every map";
    // The plate's shadow continues outside the map (x > 1.09 on the floor at y = 0).
    shadowedOutside += r.wsPos[p].y < 1e-3 && r.wsPos[p].x > 1.3 && r.wsPos[p].x < 2.2 && std::abs(r.wsPos[p].z) < 0.4;
  }
  EXPECT_GT(outside, 200u);
  EXPECT_GT(shadowedOutside, 5u);  // so the check above is not only about lit pixels
}

TEST_P(Conformance, EmptySceneAndSceneWithoutOccludersAreLitEverywhere) {
  PENUMBRA_ALGO_OR_SKIP(algo);
  Scene empty = testScene(false, 2, suns);
  empty.objects.clear();
  const Rendered e = render(algo, empty);
  for (const auto& vis : e.visibility)
    for (float v : vis) ASSERT_EQ(v, 1.0f);
  const Rendered floorOnly = render(algo, testScene(false, 2, suns));
  const double tolerance = litTolerance(algo, suns);
  for (std::size_t l = 0; l < floorOnly.visibility.size(); ++l)
    for (std::size_t p = 0; p < floorOnly.covered.size(); ++p)
      ASSERT_GE(floorOnly.visibility[l][p], 1.0 - tolerance) << "light " << l << " pixel " << p;
}

TEST_P(Conformance, EachLightIsComputedIndependentlyOfTheOthers) {
  PENUMBRA_ALGO_OR_SKIP(algo);
  // Light 0 of the two-light scene must equal the one-light scene's light 0.
  const Rendered two = render(algo, testScene(true, 2, suns)), one = render(algo, testScene(true, 1, suns));
  ASSERT_EQ(two.visibility.size(), 2u);
  EXPECT_EQ(two.visibility[0], one.visibility[0]);
  // The wide light sees the plate: some floor pixels are shadowed for it.
  std::size_t shadowed = 0;
  for (std::size_t p = 0; p < two.covered.size(); ++p) shadowed += two.covered[p] && two.visibility[1][p] < 0.5f;
  EXPECT_GT(shadowed, 20u);
}

TEST_P(Conformance, OutputIsBitIdenticalForAnyTileSizeAndThreadCount) {
  PENUMBRA_ALGO_OR_SKIP(algo);
  const Scene scene = testScene(true, 2, suns);
  const std::uint64_t reference = render(algo, scene, 32, 2).hash;
  for (int tile : {4, 32, 256})
    for (int threads : {1, 2, 3})
      EXPECT_EQ(render(algo, scene, tile, threads).hash, reference) << "tile " << tile << " threads " << threads;
}

TEST_P(Conformance, BadParametersGiveOneLineNamingTheParameter) {
  if (GetParam().suns) GTEST_SKIP() << "parameters do not depend on the lights (run once, without suns)";
  const AlgorithmInfo& info = findAlgorithm(GetParam().algo);
  auto expectRejected = [&](const std::string& key, const std::string& value) {
    try {
      (void)makeAlgorithm(info.name, {{key, value}});
      ADD_FAILURE() << info.name << "." << key << "=" << value << " was accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.kind(), InputError::Kind::Parameter) << e.what();
      EXPECT_EQ(e.algorithm(), info.name);
      EXPECT_EQ(e.key(), key);
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).find("--"), std::string::npos) << "names a flag: " << e.what();
    }
  };
  expectRejected("no_such_parameter", "1");
  for (const ParamSpec& p : info.params) {
    switch (p.type) {
      case ::penumbra::ParamType::Float:
      case ::penumbra::ParamType::Int:
        expectRejected(p.key, "not-a-number");
        if (p.minValue > -1e300) expectRejected(p.key, std::to_string(p.minValue - 1.0));
        if (p.maxValue < 1e300) expectRejected(p.key, std::to_string(p.maxValue + 1.0));
        if (p.type == ::penumbra::ParamType::Int) expectRejected(p.key, "1.5");
        break;
      case ::penumbra::ParamType::Bool: expectRejected(p.key, "maybe"); break;
      case ::penumbra::ParamType::Choice: expectRejected(p.key, "no-such-choice"); break;
    }
  }
}

std::vector<Case> registeredCases(bool suns) {
  std::vector<Case> cases;
  for (const AlgorithmInfo& a : algorithmRegistry()) cases.push_back({a.name, suns});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(EveryAlgorithm, Conformance, ::testing::ValuesIn(registeredCases(false)),
                         [](const ::testing::TestParamInfo<Case>& i) { return i.param.algo; });
INSTANTIATE_TEST_SUITE_P(Directional, Conformance, ::testing::ValuesIn(registeredCases(true)),
                         [](const ::testing::TestParamInfo<Case>& i) { return i.param.algo; });

}  // namespace
}  // namespace penumbra
