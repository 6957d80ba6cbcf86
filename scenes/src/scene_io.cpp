// Scene-file parser. Strict: every key is known, every value has the right type
// and range, and every problem is reported as one line
//   <file>: <JSON pointer>: <problem>
// (or <file>:<line>:<column>: for syntax errors).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "penumbra/scenes/builtin.h"
#include "penumbra/core/error.h"
#include "penumbra/core/json_reader.h"
#include "penumbra/core/memory.h"
#include "penumbra/scenes/primitives.h"
#include "penumbra/scenes/scene.h"

namespace penumbra {

namespace {

using nlohmann::json;

constexpr int kMaxResolution = 16384;

using Node = JsonNode;

/// `resolution` is an integer (square) or [width, height].
std::pair<int, int> readResolution(Node& n, const std::string& key, std::pair<int, int> def) {
  if (!n.has(key)) return def;
  const json& v = n.raw(key);
  auto check = [&](const json& e, const std::string& where) {
    if (!e.is_number_integer()) n.failAt(where, "expected an integer, got ", jsonTypeName(e));
    const long long x = e.get<long long>();
    if (x < 1 || x > kMaxResolution) n.failAt(where, "resolution must be in [1, ", kMaxResolution, "], got ", x);
    return static_cast<int>(x);
  };
  if (v.is_array()) {
    if (v.size() != 2) n.failAt(key, "expected [width, height], got ", Node::describe(v));
    return {check(v[0], key + "/0"), check(v[1], key + "/1")};
  }
  const int s = check(v, key);
  return {s, s};
}

Transform readTransform(Node& parent) {
  Transform t;
  if (!parent.has("transform")) return t;
  Node n = parent.child("transform");
  t.translate = n.vec3("translate", glm::vec3(0.0f));
  t.rotateDeg = n.vec3("rotate_deg", glm::vec3(0.0f));
  t.scale = n.vec3OrScalar("scale", glm::vec3(1.0f));
  if (t.scale.x == 0.0f || t.scale.y == 0.0f || t.scale.z == 0.0f) n.failAt("scale", "must be nonzero");
  n.finish();
  return t;
}

/// Scales `m` uniformly so its largest extent is `size`, with the bottom-centre
/// of its bounds at the origin (so a fitted mesh stands on y = 0).
void fitMesh(TriangleMesh& m, float size) {
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) {
      lo = glm::min(lo, m.positions[t[k]]);
      hi = glm::max(hi, m.positions[t[k]]);
    }
  const glm::vec3 ext = hi - lo;
  const float big = std::max({ext.x, ext.y, ext.z});
  if (!(big > 0.0f)) return;
  const glm::dvec3 anchor(0.5 * (lo.x + hi.x), lo.y, 0.5 * (lo.z + hi.z));
  const double s = size / static_cast<double>(big);
  for (auto& p : m.positions) p = glm::vec3((glm::dvec3(p) - anchor) * s);
}

/// "${MESHES}/x.ply" -> meshDir()/x.ply; any other path is returned unchanged.
std::filesystem::path expandMeshPath(const std::string& raw) {
  const std::string token = "${MESHES}";
  if (raw.rfind(token, 0) != 0) return raw;
  std::string rest = raw.substr(token.size());
  while (!rest.empty() && rest.front() == '/') rest.erase(rest.begin());
  return meshDir() / rest;
}

/// `receiver`: true on a plane or quad primitive (its plane), or the name of a box
/// face ("+x", "-x", "+y", "-y", "+z", "-z": the face on that side of the box's
/// centre, in object space; "-y" is a room's floor). Projection shadows fall only on
/// planes, so nothing else can be a receiver.
void readReceiver(Node& n, const std::string& kind, const TriangleMesh& mesh, Object& o) {
  const json& v = n.raw("receiver");
  if (kind == "plane" || kind == "quad") {
    if (!v.is_boolean()) n.failAt("receiver", "expected true or false for a ", kind, " primitive, got ", Node::describe(v));
    if (v.get<bool>()) o.receiver = ReceiverMark{{0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, "plane"};
    return;
  }
  if (kind == "box") {
    const std::vector<std::string> faces = {"+x", "-x", "+y", "-y", "+z", "-z"};
    const std::string f = v.is_string() ? v.get<std::string>() : std::string();
    const auto it = std::find(faces.begin(), faces.end(), f);
    if (it == faces.end())
      n.failAt("receiver", "a box receiver names one face: \"+x\", \"-x\", \"+y\", \"-y\", \"+z\" or \"-z\" (got ",
               v.is_string() ? "'" + f + "'" : Node::describe(v), ")");
    const int axis = static_cast<int>(it - faces.begin()) / 2;
    const float sign = (it - faces.begin()) % 2 == 0 ? 1.0f : -1.0f;
    // The box is centred at the origin; its half extent along the axis is the largest
    // |coordinate| of its vertices on that axis.
    float half = 0.0f;
    for (const glm::vec3& p : mesh.positions) half = std::max(half, std::abs(p[axis]));
    ReceiverMark m;
    m.osPoint[axis] = sign * half;
    m.osNormal = glm::vec3(0.0f);
    m.osNormal[axis] = sign;
    m.face = f;
    o.receiver = m;
    return;
  }
  n.failAt("receiver", "only plane and quad primitives (true) and box faces (\"-y\", ...) can be receivers: "
                       "projection shadows fall on planes; this object is a ", kind);
}

/// Bytes a mesh of this size holds while the scene is parsed: positions and normals
/// (24 B per vertex), triangles (12 B) and isClosedManifold's sorted edges (72 B).
constexpr std::uint64_t geometryBytes(std::uint64_t tris, std::uint64_t verts) { return 84 * tris + 24 * verts; }

/// Parse-time geometry memory: meshes (their load estimates) and primitives, against
/// the run's limit, so that no object is built that the run could not hold.
struct GeometryBudget {
  std::uint64_t limit = 0, used = 0;
};

/// Triangles and vertices a primitive will have, before it is built.
std::pair<std::uint64_t, std::uint64_t> primitiveSize(const std::string& kind, std::uint64_t a, std::uint64_t b) {
  if (kind == "plane" || kind == "quad") return {2 * a * a, (a + 1) * (a + 1)};
  if (kind == "sphere") return {2 * a * b, (a + 1) * (b + 1)};
  return {12, 24};
}

Object readObject(Node& n, const std::filesystem::path& sceneDir, std::vector<MeshInfo>& meshes,
                  const SceneLoadOptions& options, GeometryBudget& budget) {
  Object o;
  o.name = n.string("name", "");
  o.albedo = n.vec3OrScalar("albedo", glm::vec3(0.8f));
  for (int i = 0; i < 3; ++i)
    if (o.albedo[i] < 0.0f || o.albedo[i] > 1.0f) n.failAt("albedo", "components must be in [0, 1], got ", o.albedo[i]);
  o.transform = readTransform(n);

  const bool hasMesh = n.has("mesh"), hasPrim = n.has("primitive");
  if (hasMesh == hasPrim) n.fail("an object needs exactly one of 'mesh' or 'primitive'");
  TriangleMesh mesh;
  if (hasMesh) {
    const std::string raw = n.string("mesh");
    std::filesystem::path p = expandMeshPath(raw);
    if (p.is_relative()) p = sceneDir / p;
    LoadedMesh lm;
    try {
      const MeshLoadOptions mo{budget.limit > budget.used ? budget.limit - budget.used : 1};
      lm = options.meshLoader ? options.meshLoader(p.lexically_normal(), mo) : loadMesh(p.lexically_normal(), mo);
    } catch (const InputError& e) {
      // Keep the mesh loader's message and say which scene entry asked for it.
      n.failAt("mesh", e.what());
    }
    mesh = std::move(lm.mesh);
    budget.used += geometryBytes(mesh.triangles.size(), mesh.positions.size());
    meshes.push_back(lm.info);
    o.source = "mesh " + lm.info.path;
    if (n.has("fit_size")) fitMesh(mesh, static_cast<float>(n.positive("fit_size")));
  } else {
    const std::string kind = n.choice("primitive", {"plane", "quad", "box", "sphere"});
    o.source = "primitive " + kind;
    // Checked against the budget before anything is built.
    auto reserve = [&](std::uint64_t tris, std::uint64_t verts) {
      const std::uint64_t need = geometryBytes(tris, verts);
      if (budget.used + need > budget.limit)
        n.fail("this ", kind, " has ", tris, " triangles; the scene's geometry would need about ",
               formatBytes(budget.used + need), ", above the memory limit max_memory=", formatBytes(budget.limit));
      budget.used += need;
    };
    if (kind == "plane" || kind == "quad") {
      const glm::vec2 s = n.vec2("size", glm::vec2(1.0f));
      if (!(s.x > 0.0f && s.y > 0.0f)) n.failAt("size", "both extents must be > 0");
      const int sub = static_cast<int>(n.integer("subdivisions", 1, 1024, 1));
      const auto [tris, verts] = primitiveSize(kind, static_cast<std::uint64_t>(sub), 0);
      reserve(tris, verts);
      mesh = makePlane(s.x, s.y, sub);
    } else if (kind == "box") {
      const glm::vec3 s = n.vec3OrScalar("size", glm::vec3(1.0f));
      if (!(s.x > 0.0f && s.y > 0.0f && s.z > 0.0f)) n.failAt("size", "all extents must be > 0");
      mesh = makeBox(s, n.boolean("inward", false));
    } else {
      const float r = static_cast<float>(n.positive("radius", 0.5));
      const int seg = static_cast<int>(n.integer("segments", 3, 4096, 32));
      const int rings = static_cast<int>(n.integer("rings", 2, 4096, 16));
      const auto [tris, verts] = primitiveSize(kind, static_cast<std::uint64_t>(seg), static_cast<std::uint64_t>(rings));
      reserve(tris, verts);
      mesh = makeSphere(r, seg, rings);
    }
  }
  if (n.has("receiver")) readReceiver(n, hasPrim ? o.source.substr(10) : "mesh", mesh, o);
  mesh.closed = isClosedManifold(mesh);
  o.mesh = std::make_shared<const TriangleMesh>(std::move(mesh));
  n.finish();
  return o;
}

void readMapSettings(Node& light, LightMapSettings& m, float spotFov) {
  if (light.has("map")) {
    Node n = light.child("map");
    std::tie(m.width, m.height) = readResolution(n, "resolution", {m.width, m.height});
    m.projection = n.choice("projection", {"perspective", "orthographic"}, "perspective") == "perspective"
                       ? ProjectionKind::Perspective
                       : ProjectionKind::Orthographic;
    m.fovDeg = static_cast<float>(n.nonNegative("fov_deg", 0.0));
    if (m.fovDeg >= 179.0f) n.failAt("fov_deg", "must be below 179 degrees, got ", m.fovDeg);
    if (m.fovDeg > 0.0f && m.fovDeg < kMinFovDeg)
      n.failAt("fov_deg", "must be 0 (automatic) or at least ", kMinFovDeg, " degrees, got ", m.fovDeg);
    m.extent = n.vec2("extent", glm::vec2(0.0f));
    if (m.extent.x < 0.0f || m.extent.y < 0.0f) n.failAt("extent", "must be >= 0");
    m.nearPlane = static_cast<float>(n.nonNegative("near", 0.0));
    m.farPlane = static_cast<float>(n.nonNegative("far", 0.0));
    if (m.farPlane > 0.0f && m.farPlane <= m.nearPlane) n.failAt("far", "must be greater than near");
    n.finish();
  }
  if (m.fovDeg == 0.0f) m.fovDeg = (spotFov > 0.0f && spotFov < 179.0f) ? spotFov : 90.0f;
}

/// A directional light (a sun): a direction, an angular diameter and an
/// orthographic map fitted to the view (or the scene); no position.
Light readDirectionalLight(Node& n, Light l) {
  l.shape = LightShape::Directional;
  for (const char* key : {"position", "look_at", "normal"})
    if (n.has(key))
      n.failAt(key, "a directional light has no ", key, "; give its 'direction' (the direction its light travels)");
  l.wsPosition = glm::vec3(0.0f);
  l.wsNormal = n.vec3("direction");
  if (!(glm::length(l.wsNormal) > 0.0f)) n.failAt("direction", "must be nonzero");
  l.wsNormal = glm::normalize(l.wsNormal);
  l.wsUpHint = n.vec3("up", glm::vec3(0.0f, 1.0f, 0.0f));
  if (!(glm::length(l.wsUpHint) > 0.0f)) n.failAt("up", "must be nonzero");
  l.intensity = n.vec3OrScalar("intensity", glm::vec3(1.0f));
  for (int i = 0; i < 3; ++i)
    if (l.intensity[i] < 0.0f) n.failAt("intensity", "must be >= 0, got ", l.intensity[i]);
  l.angularDiameterDeg = static_cast<float>(n.nonNegative("angular_diameter_deg", 0.53));
  if (l.angularDiameterDeg >= 20.0f)
    n.failAt("angular_diameter_deg", "must be below 20 degrees, got ", l.angularDiameterDeg);
  l.map.projection = ProjectionKind::Orthographic;
  if (n.has("map")) {
    Node m = n.child("map");
    std::tie(l.map.width, l.map.height) = readResolution(m, "resolution", {l.map.width, l.map.height});
    l.map.fit = m.choice("fit", {"view", "scene"}, "view") == "view" ? MapFit::View : MapFit::Scene;
    for (const char* key : {"projection", "fov_deg", "extent", "near", "far"})
      if (m.has(key))
        m.failAt(key, "a directional light's map is orthographic and fitted ('fit': view or scene); '", key,
                 "' does not apply");
    m.finish();
  }
  n.finish();
  return l;
}

Light readLight(Node& n) {
  Light l;
  l.name = n.string("name", "");
  const std::string type = n.choice("type", {"rect", "disk", "spot", "point", "directional"});
  if (type == "directional") return readDirectionalLight(n, l);
  l.wsPosition = n.vec3("position");
  if (n.has("look_at") == n.has("normal")) n.fail("a light needs exactly one of 'look_at' or 'normal'");
  if (n.has("look_at")) {
    l.wsLookAt = n.vec3("look_at");
    l.wsNormal = *l.wsLookAt - l.wsPosition;
  } else {
    l.wsNormal = n.vec3("normal");
  }
  if (!(glm::length(l.wsNormal) > 0.0f)) n.fail("light direction is zero (look_at equals position, or normal is zero)");
  l.wsNormal = glm::normalize(l.wsNormal);
  l.wsUpHint = n.vec3("up", glm::vec3(0.0f, 1.0f, 0.0f));
  if (!(glm::length(l.wsUpHint) > 0.0f)) n.failAt("up", "must be nonzero");
  l.intensity = n.vec3OrScalar("intensity", glm::vec3(1.0f));
  for (int i = 0; i < 3; ++i)
    if (l.intensity[i] < 0.0f) n.failAt("intensity", "must be >= 0, got ", l.intensity[i]);
  if (type == "rect") {
    l.shape = LightShape::Rect;
    const json& s = n.has("size") ? n.raw("size") : json();
    if (s.is_number()) {
      const double v = n.toNumber(s, "size");
      l.size = glm::vec2(static_cast<float>(v));
    } else if (!s.is_null()) {
      if (!s.is_array() || s.size() != 2) n.failAt("size", "expected a number or [width, height], got ", Node::describe(s));
      l.size = {static_cast<float>(n.toNumber(s[0], "size/0")), static_cast<float>(n.toNumber(s[1], "size/1"))};
    } else {
      n.fail("missing required key 'size' (world-space width and height of the rect light)");
    }
    if (!(l.size.x > 0.0f && l.size.y > 0.0f))
      n.failAt("size", "a rect light's size must be > 0 (got ", l.size.x, " x ", l.size.y,
               "); use type \"spot\" or \"point\" for a zero-size light");
  } else if (type == "disk") {
    l.shape = LightShape::Disk;
    const double r = n.number("radius");
    if (!(r > 0.0)) n.failAt("radius", "a disk light's radius must be > 0, got ", r, "; use type \"spot\" for a zero-size light");
    l.size = glm::vec2(static_cast<float>(r), 0.0f);
  } else {
    l.shape = LightShape::Point;
    if (type == "spot") {
      l.spotFovDeg = static_cast<float>(n.positive("fov_deg"));
      if (l.spotFovDeg >= 180.0f) n.failAt("fov_deg", "must be below 180 degrees, got ", l.spotFovDeg);
      if (l.spotFovDeg < kMinFovDeg) n.failAt("fov_deg", "must be at least ", kMinFovDeg, " degrees, got ", l.spotFovDeg);
    }
  }
  readMapSettings(n, l.map, l.spotFovDeg);
  n.finish();
  return l;
}

void readAnimation(Node& root, Scene& s) {
  if (!root.has("animation")) return;
  Node a = root.child("animation");
  s.animation.frameCount = static_cast<int>(a.integer("frames", 1, 100000));
  const json& tracks = a.has("tracks") ? a.raw("tracks") : json::array();
  if (!tracks.is_array()) a.failAt("tracks", "expected an array, got ", jsonTypeName(tracks));
  for (std::size_t ti = 0; ti < tracks.size(); ++ti) {
    Node t(tracks[ti], a.path("tracks") + "/" + std::to_string(ti), a.file());
    Track tr;
    const std::string target = t.string("target");
    const auto colon = target.find(':');
    const std::string kind = target.substr(0, colon), name = colon == std::string::npos ? "" : target.substr(colon + 1);
    std::set<std::string> allowed;
    if (kind == "object") {
      tr.target = Track::Target::Object;
      auto it = std::find_if(s.objects.begin(), s.objects.end(), [&](const Object& o) { return o.name == name; });
      if (name.empty() || it == s.objects.end()) t.failAt("target", "no object named '", name, "'");
      tr.index = static_cast<std::size_t>(it - s.objects.begin());
      allowed = {"translate", "rotate_deg", "scale"};
    } else if (kind == "light") {
      tr.target = Track::Target::Light;
      auto it = std::find_if(s.lights.begin(), s.lights.end(), [&](const Light& l) { return l.name == name; });
      if (name.empty() || it == s.lights.end()) t.failAt("target", "no light named '", name, "'");
      tr.index = static_cast<std::size_t>(it - s.lights.begin());
      if (s.lights[tr.index].directional()) allowed = {"direction"};
      else allowed = {"position", s.lights[tr.index].wsLookAt ? "look_at" : "normal"};
    } else {
      t.failAt("target", "expected \"object:<name>\" or \"light:<name>\", got '", target, "'");
    }
    tr.interpolation = t.choice("interpolation", {"linear", "smooth"}, "linear") == "linear" ? Interpolation::Linear
                                                                                               : Interpolation::Smooth;
    if (!t.has("keys")) t.fail("missing required key 'keys'");
    const json& keys = t.raw("keys");
    if (!keys.is_array() || keys.empty()) t.failAt("keys", "expected a non-empty array of keyframes");
    for (std::size_t ki = 0; ki < keys.size(); ++ki) {
      Node k(keys[ki], t.path("keys") + "/" + std::to_string(ki), a.file());
      Keyframe kf;
      kf.frame = static_cast<int>(k.integer("frame", 0, s.animation.frameCount - 1));
      if (!tr.keys.empty() && kf.frame <= tr.keys.back().frame)
        k.failAt("frame", "keyframes must have strictly increasing frames (", kf.frame, " after ", tr.keys.back().frame, ")");
      for (const auto& prop : allowed)
        if (k.has(prop)) kf.values[prop] = k.vec3(prop);
      k.finish();
      if (kf.values.empty()) k.fail("keyframe sets no property (allowed here: ", [&] {
          std::string r;
          for (const auto& p : allowed) r += (r.empty() ? "" : ", ") + p;
          return r;
        }(), ")");
      if (!tr.keys.empty() && kf.values.size() != tr.keys.front().values.size())
        k.fail("every keyframe of a track must set the same properties");
      for (const auto& [prop, v] : kf.values)
        if (!tr.keys.empty() && !tr.keys.front().values.count(prop))
          k.failAt(prop, "every keyframe of a track must set the same properties");
      tr.keys.push_back(std::move(kf));
    }
    t.finish();
    s.animation.tracks.push_back(std::move(tr));
  }
  a.finish();
}

}  // namespace

namespace {

/// Largest Euclidean norm of a mesh's positions (object space).
double meshRadius(const TriangleMesh& m) {
  double r = 0.0;
  for (const auto& p : m.positions) r = std::max(r, glm::length(glm::dvec3(p)));
  return r;
}

double maxAbs(const glm::vec3& v) { return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}); }

/// Rejects scenes whose world-space geometry or lights can leave +-kMaxSceneExtent
/// at any frame. A point of an object is R S p + t, so each world coordinate is at
/// most max|t_i| + max|s_i| |p|; animated values are bounded by their keys (times
/// 1.25 for smooth tracks: Catmull-Rom weights sum to at most 1.25 in magnitude).
/// Conservative: a scene can be refused whose exact extent is slightly inside.
void checkExtents(const Scene& s, const std::string& file) {
  auto fail = [&](const std::string& where, const std::string& what, double reach) {
    fileError(file, where, what, " can reach ", reach, " in world space, beyond the supported +-", kMaxSceneExtent,
              " scene units (check its transform, size and mesh units)");
  };
  // Largest |value| of each animated property over a track's keys, with its overshoot.
  auto animated = [&](Track::Target target, std::size_t index, const std::string& prop, double base) {
    double m = base;
    for (const Track& tr : s.animation.tracks) {
      if (tr.target != target || tr.index != index) continue;
      const double k = tr.interpolation == Interpolation::Smooth ? 1.25 : 1.0;
      for (const Keyframe& kf : tr.keys)
        if (const auto it = kf.values.find(prop); it != kf.values.end()) m = std::max(m, k * maxAbs(it->second));
    }
    return m;
  };
  auto trackOf = [&](Track::Target target, std::size_t index) -> std::string {
    for (std::size_t t = 0; t < s.animation.tracks.size(); ++t)
      if (s.animation.tracks[t].target == target && s.animation.tracks[t].index == index)
        return "/animation/tracks/" + std::to_string(t);
    return "";
  };
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    const Object& o = s.objects[i];
    const double r = meshRadius(*o.mesh);
    const double fixed = maxAbs(o.transform.translate) + maxAbs(o.transform.scale) * r;
    if (!(fixed <= kMaxSceneExtent)) fail("/objects/" + std::to_string(i), "the object", fixed);
    const double moving = animated(Track::Target::Object, i, "translate", maxAbs(o.transform.translate)) +
                          animated(Track::Target::Object, i, "scale", maxAbs(o.transform.scale)) * r;
    if (!(moving <= kMaxSceneExtent))
      fail(trackOf(Track::Target::Object, i), "the animated object '" + o.name + "'", moving);
  }
  for (std::size_t i = 0; i < s.lights.size(); ++i) {
    const Light& l = s.lights[i];
    const double half = 0.5 * l.worldSize();
    const double fixed = maxAbs(l.wsPosition) + half;
    if (!(fixed <= kMaxSceneExtent)) fail("/lights/" + std::to_string(i), "the light's emitter", fixed);
    const double moving = animated(Track::Target::Light, i, "position", maxAbs(l.wsPosition)) + half;
    if (!(moving <= kMaxSceneExtent))
      fail(trackOf(Track::Target::Light, i), "the animated light '" + l.name + "'", moving);
  }
}

}  // namespace

Scene parseScene(const std::string& text, const std::filesystem::path& path, const SceneLoadOptions& options) {
  const std::string file = path.string();
  const json j = parseJsonText(text, file);
  Node root(j, "", file);
  Scene s;
  s.path = path;
  s.contentHash = fnv1a64(text.data(), text.size());
  s.name = root.string("name", path.stem().string());
  s.description = root.string("description", "");
  s.ambient = static_cast<float>(root.nonNegative("ambient", 0.03));
  s.background = root.vec3OrScalar("background", glm::vec3(0.02f));

  {
    Node c = root.child("camera");
    s.camera.wsPosition = c.vec3("position");
    s.camera.wsLookAt = c.vec3("look_at");
    s.camera.wsUp = c.vec3("up", glm::vec3(0.0f, 1.0f, 0.0f));
    if (s.camera.wsPosition == s.camera.wsLookAt) c.failAt("look_at", "must differ from position");
    if (!(glm::length(s.camera.wsUp) > 0.0f)) c.failAt("up", "must be nonzero");
    s.camera.fovYDeg = static_cast<float>(c.positive("fov_y_deg", 45.0));
    if (s.camera.fovYDeg >= 179.0f) c.failAt("fov_y_deg", "must be below 179 degrees, got ", s.camera.fovYDeg);
    if (s.camera.fovYDeg < kMinFovDeg)
      c.failAt("fov_y_deg", "must be at least ", kMinFovDeg, " degrees, got ", s.camera.fovYDeg);
    std::tie(s.camera.width, s.camera.height) = readResolution(c, "resolution", {640, 480});
    s.camera.nearPlane = static_cast<float>(c.nonNegative("near", 0.0));
    s.camera.gaze = c.vec2("gaze", glm::vec2(0.5f, 0.5f));
    if (!(s.camera.gaze.x >= 0.0f && s.camera.gaze.x <= 1.0f && s.camera.gaze.y >= 0.0f && s.camera.gaze.y <= 1.0f))
      c.failAt("gaze", "normalised screen coordinates must be in [0, 1], got [", s.camera.gaze.x, ", ", s.camera.gaze.y, "]");
    c.finish();
  }

  const std::filesystem::path dir = path.parent_path();
  GeometryBudget budget{options.maxBytes ? options.maxBytes : defaultMemoryLimit(), 0};
  {
    const json& objs = root.has("objects") ? root.raw("objects") : json();
    if (!objs.is_array() || objs.empty()) root.fail("'objects' must be a non-empty array");
    std::set<std::string> names;
    for (std::size_t i = 0; i < objs.size(); ++i) {
      Node n(objs[i], "/objects/" + std::to_string(i), file);
      Object o = readObject(n, dir, s.meshes, options, budget);
      if (o.name.empty()) o.name = "object" + std::to_string(i);
      if (!names.insert(o.name).second) n.failAt("name", "duplicate object name '", o.name, "'");
      s.objects.push_back(std::move(o));
    }
  }
  {
    const json& lights = root.has("lights") ? root.raw("lights") : json();
    if (!lights.is_array() || lights.empty()) root.fail("'lights' must be a non-empty array");
    std::set<std::string> names;
    for (std::size_t i = 0; i < lights.size(); ++i) {
      Node n(lights[i], "/lights/" + std::to_string(i), file);
      Light l = readLight(n);
      if (l.name.empty()) l.name = "light" + std::to_string(i);
      if (!names.insert(l.name).second) n.failAt("name", "duplicate light name '", l.name, "'");
      s.lights.push_back(std::move(l));
    }
  }
  readAnimation(root, s);
  root.finish();
  checkExtents(s, file);
  s.inputsHash = s.contentHash;
  for (const MeshInfo& m : s.meshes) s.inputsHash = fnv1a64(&m.contentHash, sizeof m.contentHash, s.inputsHash);
  return s;
}

Scene loadScene(const std::filesystem::path& path, const SceneLoadOptions& options) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fileError(path.string(), "", "scene file not found");
  std::ifstream in(path, std::ios::binary);
  if (!in) fileError(path.string(), "", "scene file cannot be opened for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) fileError(path.string(), "", "error while reading the scene file");
  return parseScene(ss.str(), path, options);
}

}  // namespace penumbra
