// Scene-file validation: every kind of bad input gives one line naming the file,
// the JSON location and the problem.
#include <gtest/gtest.h>

#include <cmath>

#include "penumbra/scenes/builtin.h"
#include "penumbra/core/error.h"
#include "penumbra/scenes/scene.h"
#include "test_support.h"

namespace penumbra {
namespace {

const char* kValid = R"({
  "camera": {"position": [0, 1, 5], "look_at": [0, 0, 0], "resolution": [64, 48]},
  "objects": [{"name": "floor", "primitive": "plane", "size": [4, 4]},
              {"name": "box", "primitive": "box", "size": 1, "transform": {"translate": [0, 0.5, 0]}}],
  "lights": [{"name": "key", "type": "rect", "size": [1, 1], "position": [0, 3, 0], "look_at": [0, 0, 0]}]
})";

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  return s.replace(p, from.size(), to);
}

void expectSceneError(const std::string& text, const std::vector<std::string>& needles) {
  try {
    (void)parseScene(text, "bad.json");
    ADD_FAILURE() << "parsed but should fail with " << needles.front();
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("bad.json:", 0), 0u) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    for (const auto& n : needles) EXPECT_NE(msg.find(n), std::string::npos) << "'" << n << "' not in: " << msg;
  }
}

TEST(SceneFormat, ValidSceneParses) {
  const Scene s = parseScene(kValid, "ok.json");
  EXPECT_EQ(s.objects.size(), 2u);
  EXPECT_EQ(s.camera.width, 64);
  EXPECT_EQ(s.lights[0].shape, LightShape::Rect);
  EXPECT_NEAR(s.lights[0].wsNormal.y, -1.0f, 1e-6f);
  EXPECT_FLOAT_EQ(s.lights[0].map.fovDeg, 90.0f);  // default for area lights
}

TEST(SceneFormat, MalformedJsonReportsLineAndColumn) {
  expectSceneError("{\n  \"camera\": {\n    \"position\": [0, 1, 5],,\n", {"bad.json:3:", "malformed JSON"});
}

TEST(SceneFormat, UnknownKeysAreRejectedWithTheirPath) {
  expectSceneError(replaced(kValid, "\"look_at\": [0, 0, 0], \"resolution\"", "\"lookat\": [0, 0, 0], \"resolution\""),
                   {"/camera", "look_at"});
  expectSceneError(replaced(kValid, "\"size\": [4, 4]", "\"size\": [4, 4], \"colour\": 1"),
                   {"/objects/0/colour", "unknown key"});
  expectSceneError(replaced(kValid, "\"objects\"", "\"extra\": 1, \"objects\""), {"/extra", "unknown key"});
}

TEST(SceneFormat, WrongTypesAreRejected) {
  expectSceneError(replaced(kValid, "\"position\": [0, 1, 5]", "\"position\": \"here\""),
                   {"/camera/position", "expected an array of 3 numbers"});
  expectSceneError(replaced(kValid, "\"position\": [0, 1, 5]", "\"position\": [0, 1]"),
                   {"/camera/position", "expected an array of 3 numbers"});
  expectSceneError(replaced(kValid, "[64, 48]", "[64.5, 48]"), {"/camera/resolution/0", "expected an integer"});
  expectSceneError(replaced(kValid, "\"type\": \"rect\"", "\"type\": \"laser\""), {"/lights/0/type", "laser"});
}

TEST(SceneFormat, NonFiniteValuesAreRejected) {
  // JSON has no NaN or Inf literal; the nearest a file can get is a number too
  // large for a double, which must be rejected, not turned into infinity.
  expectSceneError(replaced(kValid, "[0, 1, 5]", "[0, 1e999, 5]"), {"malformed JSON", "1e999"});
}

TEST(SceneFormat, ZeroOrAbsurdResolutionsAreRejected) {
  expectSceneError(replaced(kValid, "[64, 48]", "[0, 48]"), {"/camera/resolution/0", "[1, 16384]"});
  expectSceneError(replaced(kValid, "[64, 48]", "[64, 1000000]"), {"/camera/resolution/1", "[1, 16384]"});
  expectSceneError(replaced(kValid, "\"look_at\": [0, 0, 0]}]", "\"look_at\": [0, 0, 0], \"map\": {\"resolution\": 0}}]"),
                   {"/lights/0/map/resolution", "[1, 16384]"});
}

TEST(SceneFormat, NegativeOrZeroLightSizesAreRejected) {
  expectSceneError(replaced(kValid, "\"size\": [1, 1]", "\"size\": [-1, 1]"), {"/lights/0/size", "must be > 0"});
  expectSceneError(replaced(kValid, "\"type\": \"rect\", \"size\": [1, 1]", "\"type\": \"disk\", \"radius\": -0.5"),
                   {"/lights/0/radius", "must be > 0"});
}

TEST(SceneFormat, MissingRequiredPiecesAreNamed) {
  expectSceneError(R"({"objects": [], "lights": []})", {"missing required key 'camera'"});
  expectSceneError(replaced(kValid, "\"primitive\": \"plane\", ", ""), {"/objects/0", "exactly one of 'mesh' or 'primitive'"});
  expectSceneError(replaced(kValid, "\"look_at\": [0, 0, 0]}]", "\"look_at\": [0, 3, 0]}]"), {"/lights/0", "direction is zero"});
}

TEST(SceneFormat, MissingAndMalformedMeshFilesNameTheSceneEntry) {
  const auto dir = test::freshTempDir("scene");
  const std::string withMesh = replaced(kValid, "\"primitive\": \"box\", \"size\": 1", "\"mesh\": \"nope.obj\"");
  test::writeFile(dir / "scene.json", withMesh);
  try {
    (void)loadScene(dir / "scene.json");
    ADD_FAILURE() << "missing mesh accepted";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("/objects/1/mesh"), std::string::npos) << msg;
    EXPECT_NE(msg.find((dir / "nope.obj").string()), std::string::npos) << msg;  // resolved relative to the scene
    EXPECT_NE(msg.find("not found"), std::string::npos) << msg;
  }
  test::writeFile(dir / "nope.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
  EXPECT_THROW((void)loadScene(dir / "scene.json"), InputError);
  EXPECT_THROW((void)loadScene(dir / "absent.json"), InputError);
}

TEST(SceneFormat, AnimationErrorsAreSpecific) {
  const std::string anim = replaced(kValid, "]\n}", R"(], "animation": {"frames": 10, "tracks": [TRACK]}})");
  expectSceneError(replaced(anim, "TRACK", R"({"target": "object:ghost", "keys": [{"frame": 0, "translate": [0,0,0]}]})"),
                   {"/animation/tracks/0/target", "ghost"});
  expectSceneError(replaced(anim, "TRACK", R"({"target": "object:box", "keys": [{"frame": 12, "translate": [0,0,0]}]})"),
                   {"/animation/tracks/0/keys/0/frame", "[0, 9]"});
  expectSceneError(replaced(anim, "TRACK", R"({"target": "object:box", "keys": [{"frame": 3, "translate": [0,0,0]},
                                                                                    {"frame": 2, "translate": [1,0,0]}]})"),
                   {"strictly increasing"});
  expectSceneError(replaced(anim, "TRACK", R"({"target": "light:key", "keys": [{"frame": 0, "normal": [0,-1,0]}]})"),
                   {"/animation/tracks/0/keys/0", "normal"});
}

TEST(SceneFormat, ReceiversArePlanesAndBoxFacesOnly) {
  expectSceneError(replaced(kValid, "\"size\": [4, 4]", "\"size\": [4, 4], \"receiver\": \"-y\""),
                   {"/objects/0/receiver", "expected true or false"});
  expectSceneError(replaced(kValid, "\"size\": 1,", "\"size\": 1, \"receiver\": \"bottom\","),
                   {"/objects/1/receiver", "one face", "'bottom'"});
  expectSceneError(replaced(kValid, "\"primitive\": \"box\", \"size\": 1,",
                            "\"primitive\": \"sphere\", \"receiver\": true,"),
                   {"/objects/1/receiver", "sphere"});
  expectSceneError(replaced(kValid, "\"resolution\": [64, 48]", "\"resolution\": [64, 48], \"gaze\": [0.5, 1.5]"),
                   {"/camera/gaze", "[0, 1]"});
}

TEST(SceneFormat, ReceiverPlanesAndTheirTriangles) {
  // A floor plane lifted to y = 0.25 and an inward room box whose floor face is marked.
  const Scene s = parseScene(R"({
    "camera": {"position": [0, 1, 5], "look_at": [0, 0, 0], "gaze": [0.25, 0.75]},
    "objects": [{"name": "floor", "primitive": "plane", "size": [4, 4], "receiver": true, "transform": {"translate": [0, 0.25, 0]}},
                {"name": "room", "primitive": "box", "size": [8, 5, 8], "inward": true, "receiver": "-y", "transform": {"translate": [0, 2.5, 0]}},
                {"name": "box", "primitive": "box", "size": 1}],
    "lights": [{"name": "key", "type": "rect", "size": [1, 1], "position": [0, 3, 0], "look_at": [0, 0, 0]}]})",
                             "ok.json");
  EXPECT_EQ(s.camera.gaze, glm::vec2(0.25f, 0.75f));
  const std::vector<ReceiverPlane> r = receiverPlanes(s);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].object, 0u);
  EXPECT_NEAR(r[0].wsPoint.y, 0.25, 1e-12);
  EXPECT_NEAR(r[0].wsNormal.y, 1.0, 1e-12);
  EXPECT_EQ(r[1].object, 1u);
  EXPECT_NEAR(r[1].wsPoint.y, 0.0, 1e-12);  // the room's floor: 2.5 - 5/2
  EXPECT_NEAR(std::abs(r[1].wsNormal.y), 1.0, 1e-12);
  WorldGeometry w;
  buildWorldGeometry(s, w);
  const std::vector<std::int32_t> tri = receiverTriangles(s, w, r);
  int floorTris = 0, roomTris = 0, others = 0;
  for (std::size_t t = 0; t < tri.size(); ++t) {
    if (tri[t] == 0) ++floorTris;
    else if (tri[t] == 1) ++roomTris;
    else ++others;
    if (tri[t] == 1) {
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(w.wsPositions[w.triangles[t][k]].y, 0.0f, 1e-6f);
    }
  }
  EXPECT_EQ(floorTris, 2);   // the plane's two triangles
  EXPECT_EQ(roomTris, 2);    // the room's floor face, not its walls or ceiling
  EXPECT_EQ(others, 10 + 12);
}

TEST(SceneFormat, EveryBuiltinSceneParses) {
  PENUMBRA_REQUIRE_MESHES();
  const auto scenes = listBuiltinScenes();
  EXPECT_GE(scenes.size(), 12u);
  for (const auto& b : scenes) {
    SCOPED_TRACE(b.name);
    if (b.name == "mobile_sponza") continue;  // 237k triangles: loaded by the CLI test instead
    const Scene s = loadScene(b.path);
    EXPECT_FALSE(s.description.empty());
    for (int f = 0; f < s.frameCount(); f += std::max(1, s.frameCount() / 4)) (void)s.atFrame(f);
  }
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

// Values that are finite doubles but overflow float, or products that leave what
// floats and Embree handle. They used to pass validation and then abort in
// makeBasis (camera 1e39), trip Embree's ray.valid() assertion (rect light or
// object scale 1e20, with reference) or render silently all-lit (scale or translate
// 1e38, fov 1e-40, map near 1e30).
TEST(SceneFormat, ValuesBeyondWhatFloatsAndEmbreeHandleAreRejected) {
  expectSceneError(replaced(kValid, "\"position\": [0, 1, 5]", "\"position\": [1e39, 1, 5]"),
                   {"/camera/position/0", "must be within +-1e+09", "1e+39"});
  expectSceneError(replaced(kValid, "\"look_at\": [0, 0, 0], \"resolution\"", "\"look_at\": [0, -1e39, 0], \"resolution\""),
                   {"/camera/look_at/1"});
  expectSceneError(replaced(kValid, "\"translate\": [0, 0.5, 0]", "\"translate\": [0, 0.5, 0], \"scale\": 1e38"),
                   {"/objects/1/transform/scale"});
  expectSceneError(replaced(kValid, "\"translate\": [0, 0.5, 0]", "\"translate\": [1e38, 0.5, 0]"),
                   {"/objects/1/transform/translate/0"});
  expectSceneError(replaced(kValid, "\"resolution\": [64, 48]", "\"resolution\": [64, 48], \"fov_y_deg\": 1e-40"),
                   {"/camera/fov_y_deg", "at least 0.01 degrees"});
  expectSceneError(replaced(kValid, "\"look_at\": [0, 0, 0]}]", "\"look_at\": [0, 0, 0], \"map\": {\"near\": 1e30}}]"),
                   {"/lights/0/map/near"});
  expectSceneError(replaced(kValid, "\"look_at\": [0, 0, 0]}]", "\"look_at\": [0, 0, 0], \"map\": {\"fov_deg\": 1e-20}}]"),
                   {"/lights/0/map/fov_deg", "0 (automatic) or at least 0.01"});
  expectSceneError(replaced(kValid, "\"size\": [1, 1]", "\"size\": [1e20, 1]"), {"/lights/0/size/0"});
  expectSceneError(replaced(kValid, "\"size\": [1, 1]", "\"size\": 1e20"), {"/lights/0/size"});
}

TEST(SceneFormat, WorldSpaceExtentIsBoundedAtEveryFrame) {
  // Each value is in range, but the box (half-diagonal 0.87) scaled by 1e9 reaches
  // 8.7e8 + 5e8 in world space.
  expectSceneError(replaced(kValid, "\"translate\": [0, 0.5, 0]", "\"translate\": [5e8, 0.5, 0], \"scale\": 1e9"),
                   {"/objects/1", "can reach", "beyond the supported +-1e+09"});
  // A rect light whose emitter corners leave the range.
  expectSceneError(replaced(replaced(kValid, "\"size\": [1, 1]", "\"size\": [1e9, 1]"), "\"position\": [0, 3, 0]",
                            "\"position\": [6e8, 3, 0]"),
                   {"/lights/0", "emitter can reach"});
  // Animated: the smooth track's keys stay in range, its overshoot bound does not.
  const std::string animated = replaced(kValid, "}]\n}", R"(}],
    "animation": {"frames": 10, "tracks": [{"target": "object:box", "interpolation": "smooth",
      "keys": [{"frame": 0, "translate": [0, 0, 0]}, {"frame": 9, "translate": [9.9e8, 0, 0]}]}]}
  })");
  expectSceneError(animated, {"/animation/tracks/0", "animated object 'box'"});
  // The largest allowed scene renders with every algorithm family (test_shadows:
  // Conformance and test_app's extreme scene); here just that it parses.
  EXPECT_NO_THROW(parseScene(replaced(kValid, "\"translate\": [0, 0.5, 0]", "\"translate\": [5e8, 0.5, 0], \"scale\": 5e8"),
                             "ok.json"));
}

TEST(SceneFormat, ScenesBuiltInCodeAreCheckedBeforeRendering) {
  Scene s = parseScene(kValid, "code.json");
  s.objects[1].transform.scale = glm::vec3(1e30f);
  WorldGeometry w;
  buildWorldGeometry(s, w);
  EXPECT_THROW(checkWorldExtent(s, w, 0), InputError);
  s.objects[1].transform.scale = glm::vec3(std::numeric_limits<float>::quiet_NaN());
  buildWorldGeometry(s, w);
  EXPECT_THROW(checkWorldExtent(s, w, 0), InputError);  // NaN positions count as unbounded
  s.objects[1].transform.scale = glm::vec3(1.0f);
  buildWorldGeometry(s, w);
  EXPECT_NO_THROW(checkWorldExtent(s, w, 0));
}

TEST(SceneFormat, PrimitivesAreCheckedAgainstTheMemoryLimitBeforeTheyAreBuilt) {
  const std::string huge = replaced(kValid, "\"primitive\": \"box\", \"size\": 1",
                                    "\"primitive\": \"sphere\", \"segments\": 4096, \"rings\": 4096");
  SceneLoadOptions small;
  small.maxBytes = 100u << 20;  // 4096 x 4096 x 2 triangles need about 3.2 GB
  try {
    (void)parseScene(huge, "bad.json", small);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("/objects/1: this sphere has 33554432 triangles"), std::string::npos) << m;
    EXPECT_NE(m.find("above the memory limit max_memory=100 MiB"), std::string::npos) << m;
  }
  EXPECT_NO_THROW(parseScene(kValid, "ok.json", small));
}

TEST(SceneFormat, MeshEntriesGoThroughTheGivenLoader) {
  SceneLoadOptions o;
  std::vector<std::string> asked;
  o.meshLoader = [&](const std::filesystem::path& p, const MeshLoadOptions& mo) {
    asked.push_back(p.filename().string());
    EXPECT_GT(mo.maxBytes, 0u);
    LoadedMesh m;
    m.mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.mesh.triangles = {{0, 1, 2}};
    m.info.path = p.string();
    return m;
  };
  const Scene s = parseScene(replaced(kValid, "\"primitive\": \"box\", \"size\": 1", "\"mesh\": \"tri.obj\""), "m.json", o);
  EXPECT_EQ(asked, std::vector<std::string>{"tri.obj"});
  EXPECT_EQ(s.objects[1].mesh->triangles.size(), 1u);
}

const char* kSun = R"({
  "camera": {"position": [0, 1, 5], "look_at": [0, 0, 0], "resolution": [64, 48]},
  "objects": [{"name": "floor", "primitive": "plane", "size": [4, 4]}],
  "lights": [{"name": "sun", "type": "directional", "direction": [1, -2, 0], "angular_diameter_deg": 0.5,
              "map": {"resolution": [256, 128], "fit": "scene"}}]
})";

TEST(SceneFormat, DirectionalLightsParse) {
  const Scene s = parseScene(kSun, "sun.json");
  const Light& l = s.lights[0];
  EXPECT_EQ(l.shape, LightShape::Directional);
  EXPECT_TRUE(l.directional());
  EXPECT_NEAR(l.wsNormal.x, 1.0f / std::sqrt(5.0f), 1e-6f);
  EXPECT_NEAR(l.wsNormal.y, -2.0f / std::sqrt(5.0f), 1e-6f);
  EXPECT_FLOAT_EQ(l.angularDiameterDeg, 0.5f);
  EXPECT_EQ(l.map.width, 256);
  EXPECT_EQ(l.map.height, 128);
  EXPECT_EQ(l.map.fit, MapFit::Scene);
  EXPECT_EQ(l.map.projection, ProjectionKind::Orthographic);
  EXPECT_STREQ(l.typeName(), "directional");
  // The emitter: samples within tan(0.25 deg) of -direction, at unit distance.
  const Emitter e = l.emitter();
  EXPECT_EQ(e.shape, EmitterShape::Directional);
  EXPECT_NEAR(e.size.x, std::tan(0.25 * 3.14159265358979323846 / 180.0), 1e-12);
  EXPECT_NEAR(glm::length(e.wsToLight + glm::dvec3(l.wsNormal)), 0.0, 1e-7);
  // Defaults: the sun's 0.53 degrees and a map fitted to the view.
  const Scene d = parseScene(replaced(replaced(kSun, "\"angular_diameter_deg\": 0.5,", ""), ", \"fit\": \"scene\"", ""),
                             "sun.json");
  EXPECT_FLOAT_EQ(d.lights[0].angularDiameterDeg, 0.53f);
  EXPECT_EQ(d.lights[0].map.fit, MapFit::View);
}

TEST(SceneFormat, DirectionalLightsRejectWhatDoesNotApply) {
  expectSceneError(replaced(kSun, "\"direction\": [1, -2, 0]", "\"direction\": [1, -2, 0], \"position\": [0, 3, 0]"),
                   {"/lights/0/position", "no position", "direction"});
  expectSceneError(replaced(kSun, "\"direction\": [1, -2, 0]", "\"normal\": [1, -2, 0]"), {"/lights/0/normal"});
  expectSceneError(replaced(kSun, "\"direction\": [1, -2, 0]", "\"direction\": [0, 0, 0]"),
                   {"/lights/0/direction", "nonzero"});
  expectSceneError(replaced(kSun, "\"angular_diameter_deg\": 0.5", "\"angular_diameter_deg\": 25"),
                   {"/lights/0/angular_diameter_deg", "below 20"});
  expectSceneError(replaced(kSun, "\"fit\": \"scene\"", "\"fit\": \"scene\", \"fov_deg\": 30"),
                   {"/lights/0/map/fov_deg", "orthographic"});
  expectSceneError(replaced(kSun, "\"fit\": \"scene\"", "\"fit\": \"camera\""), {"/lights/0/map/fit", "view, scene"});
  expectSceneError(replaced(kSun, "\"direction\": [1, -2, 0]", "\"direction\": [1, -2, 0], \"size\": 1"),
                   {"/lights/0/size", "unknown key"});
}

TEST(SceneFormat, DirectionalLightsAnimateTheirDirection) {
  std::string text = replaced(kSun, "\n}", R"(,
  "animation": {"frames": 3, "tracks": [{"target": "light:sun", "keys": [
    {"frame": 0, "direction": [0, -1, 0]}, {"frame": 2, "direction": [1, -1, 0]}]}]}
})");
  const Scene s = parseScene(text, "sun.json");
  const Scene mid = s.atFrame(1);
  EXPECT_NEAR(mid.lights[0].wsNormal.x, 0.5f / std::sqrt(1.25f), 1e-6f);
  expectSceneError(replaced(text, "{\"frame\": 0, \"direction\"", "{\"frame\": 0, \"position\""), {"keys/0/position"});
}

}  // namespace
}  // namespace penumbra
