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
#include "penumbra/scenes/primitives.h"
#include "penumbra/scenes/scene.h"

namespace penumbra {

namespace {

using nlohmann::json;

constexpr int kMaxResolution = 16384;

const char* typeName(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return "boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return "integer";
    case json::value_t::number_float: return "number";
    case json::value_t::string: return "string";
    case json::value_t::array: return "array";
    case json::value_t::object: return "object";
    default: return "value";
  }
}

/// A JSON object being read, with its JSON pointer for messages. Keys read are
/// remembered so that `finish()` can reject the ones nobody asked for.
class Node {
 public:
  Node(const json& j, std::string ptr, const std::string& file) : j_(j), ptr_(std::move(ptr)), file_(file) {
    if (!j_.is_object()) fail("expected an object, got ", typeName(j_));
  }

  template <typename... A>
  [[noreturn]] void fail(const A&... a) const {
    fileError(file_, ptr_.empty() ? "/" : ptr_, a...);
  }
  template <typename... A>
  [[noreturn]] void failAt(const std::string& key, const A&... a) const {
    fileError(file_, ptr_ + "/" + key, a...);
  }

  bool has(const std::string& key) const { return j_.contains(key); }
  const json& raw(const std::string& key) {
    seen_.insert(key);
    return j_.at(key);
  }
  std::string path(const std::string& key) const { return ptr_ + "/" + key; }
  const std::string& file() const { return file_; }

  Node child(const std::string& key) {
    if (!has(key)) fail("missing required key '", key, "'");
    seen_.insert(key);
    return Node(j_.at(key), path(key), file_);
  }

  double number(const std::string& key, std::optional<double> def = std::nullopt) {
    if (!has(key)) {
      if (def) return *def;
      fail("missing required key '", key, "'");
    }
    return toNumber(raw(key), key);
  }
  double positive(const std::string& key, std::optional<double> def = std::nullopt) {
    const double v = number(key, def);
    if (!(v > 0.0)) failAt(key, "must be > 0, got ", v);
    return v;
  }
  double nonNegative(const std::string& key, std::optional<double> def = std::nullopt) {
    const double v = number(key, def);
    if (!(v >= 0.0)) failAt(key, "must be >= 0, got ", v);
    return v;
  }
  long long integer(const std::string& key, long long lo, long long hi, std::optional<long long> def = std::nullopt) {
    if (!has(key)) {
      if (def) return *def;
      fail("missing required key '", key, "'");
    }
    const json& v = raw(key);
    if (!v.is_number_integer()) failAt(key, "expected an integer, got ", typeName(v));
    const long long x = v.get<long long>();
    if (x < lo || x > hi) failAt(key, "must be in [", lo, ", ", hi, "], got ", x);
    return x;
  }
  std::string string(const std::string& key, std::optional<std::string> def = std::nullopt) {
    if (!has(key)) {
      if (def) return *def;
      fail("missing required key '", key, "'");
    }
    const json& v = raw(key);
    if (!v.is_string()) failAt(key, "expected a string, got ", typeName(v));
    return v.get<std::string>();
  }
  std::string choice(const std::string& key, const std::vector<std::string>& options,
                     std::optional<std::string> def = std::nullopt) {
    const std::string v = string(key, def);
    if (std::find(options.begin(), options.end(), v) == options.end()) {
      std::string list;
      for (const auto& o : options) list += (list.empty() ? "" : ", ") + o;
      failAt(key, "unknown value '", v, "' (expected one of: ", list, ")");
    }
    return v;
  }
  bool boolean(const std::string& key, bool def) {
    if (!has(key)) return def;
    const json& v = raw(key);
    if (!v.is_boolean()) failAt(key, "expected true or false, got ", typeName(v));
    return v.get<bool>();
  }
  glm::vec3 vec3(const std::string& key, std::optional<glm::vec3> def = std::nullopt) {
    if (!has(key)) {
      if (def) return *def;
      fail("missing required key '", key, "'");
    }
    return toVec3(raw(key), path(key), file_);
  }
  /// A vec3, or one number meaning (x, x, x).
  glm::vec3 vec3OrScalar(const std::string& key, glm::vec3 def) {
    if (!has(key)) return def;
    const json& v = raw(key);
    if (v.is_number()) return glm::vec3(static_cast<float>(toNumber(v, key)));
    return toVec3(v, path(key), file_);
  }
  glm::vec2 vec2(const std::string& key, std::optional<glm::vec2> def = std::nullopt) {
    if (!has(key)) {
      if (def) return *def;
      fail("missing required key '", key, "'");
    }
    const json& v = raw(key);
    if (!v.is_array() || v.size() != 2) failAt(key, "expected an array of 2 numbers, got ", describe(v));
    return {static_cast<float>(toNumber(v[0], key + "/0")), static_cast<float>(toNumber(v[1], key + "/1"))};
  }

  /// Rejects keys that were never read.
  void finish(const std::vector<std::string>& alsoAllowed = {}) const {
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (seen_.count(it.key())) continue;
      if (std::find(alsoAllowed.begin(), alsoAllowed.end(), it.key()) != alsoAllowed.end()) continue;
      failAt(it.key(), "unknown key");
    }
  }

  static std::string describe(const json& v) {
    if (v.is_array()) return "an array of " + std::to_string(v.size());
    return typeName(v);
  }
  double toNumber(const json& v, const std::string& key) const {
    if (!v.is_number()) failAt(key, "expected a number, got ", typeName(v));
    const double x = v.get<double>();
    if (!std::isfinite(x)) failAt(key, "must be finite, got ", x);
    return x;
  }
  static glm::vec3 toVec3(const json& v, const std::string& ptr, const std::string& file) {
    if (!v.is_array() || v.size() != 3)
      fileError(file, ptr, "expected an array of 3 numbers, got ", describe(v));
    glm::vec3 r;
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number()) fileError(file, ptr + "/" + std::to_string(i), "expected a number, got ", typeName(v[i]));
      const double x = v[i].get<double>();
      if (!std::isfinite(x)) fileError(file, ptr + "/" + std::to_string(i), "must be finite, got ", x);
      r[i] = static_cast<float>(x);
    }
    return r;
  }

 private:
  const json& j_;
  std::string ptr_;
  const std::string& file_;
  std::set<std::string> seen_;
};

/// `resolution` is an integer (square) or [width, height].
std::pair<int, int> readResolution(Node& n, const std::string& key, std::pair<int, int> def) {
  if (!n.has(key)) return def;
  const json& v = n.raw(key);
  auto check = [&](const json& e, const std::string& where) {
    if (!e.is_number_integer()) n.failAt(where, "expected an integer, got ", typeName(e));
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

Object readObject(Node& n, const std::filesystem::path& sceneDir, std::vector<MeshInfo>& meshes) {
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
      lm = loadMesh(p.lexically_normal());
    } catch (const InputError& e) {
      // Keep the mesh loader's message and say which scene entry asked for it.
      n.failAt("mesh", e.what());
    }
    mesh = std::move(lm.mesh);
    meshes.push_back(lm.info);
    o.source = "mesh " + lm.info.path;
    if (n.has("fit_size")) fitMesh(mesh, static_cast<float>(n.positive("fit_size")));
  } else {
    const std::string kind = n.choice("primitive", {"plane", "quad", "box", "sphere"});
    o.source = "primitive " + kind;
    if (kind == "plane" || kind == "quad") {
      const glm::vec2 s = n.vec2("size", glm::vec2(1.0f));
      if (!(s.x > 0.0f && s.y > 0.0f)) n.failAt("size", "both extents must be > 0");
      const int sub = static_cast<int>(n.integer("subdivisions", 1, 1024, 1));
      mesh = makePlane(s.x, s.y, sub);
    } else if (kind == "box") {
      const glm::vec3 s = n.vec3OrScalar("size", glm::vec3(1.0f));
      if (!(s.x > 0.0f && s.y > 0.0f && s.z > 0.0f)) n.failAt("size", "all extents must be > 0");
      mesh = makeBox(s, n.boolean("inward", false));
    } else {
      const float r = static_cast<float>(n.positive("radius", 0.5));
      const int seg = static_cast<int>(n.integer("segments", 3, 4096, 32));
      const int rings = static_cast<int>(n.integer("rings", 2, 4096, 16));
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
    m.extent = n.vec2("extent", glm::vec2(0.0f));
    if (m.extent.x < 0.0f || m.extent.y < 0.0f) n.failAt("extent", "must be >= 0");
    m.nearPlane = static_cast<float>(n.nonNegative("near", 0.0));
    m.farPlane = static_cast<float>(n.nonNegative("far", 0.0));
    if (m.farPlane > 0.0f && m.farPlane <= m.nearPlane) n.failAt("far", "must be greater than near");
    n.finish();
  }
  if (m.fovDeg == 0.0f) m.fovDeg = (spotFov > 0.0f && spotFov < 179.0f) ? spotFov : 90.0f;
}

Light readLight(Node& n) {
  Light l;
  l.name = n.string("name", "");
  const std::string type = n.choice("type", {"rect", "disk", "spot", "point"});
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
  if (!tracks.is_array()) a.failAt("tracks", "expected an array, got ", typeName(tracks));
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
      allowed = {"position", s.lights[tr.index].wsLookAt ? "look_at" : "normal"};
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

Scene parseScene(const std::string& text, const std::filesystem::path& path) {
  const std::string file = path.string();
  json j;
  try {
    j = json::parse(text, nullptr, /*allow_exceptions=*/true, /*ignore_comments=*/true);
  } catch (const json::parse_error& e) {
    // Convert the byte offset into line:column for the user.
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string what = e.what();
    if (auto p = what.find("parse error"); p != std::string::npos) what = what.substr(p);
    fileError(file, std::to_string(line) + ":" + std::to_string(col), "malformed JSON: ", what);
  } catch (const json::exception& e) {
    // e.g. out_of_range.406 for a number literal too large for a double (1e999).
    std::string what = e.what();
    if (auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    fileError(file, "", "malformed JSON: ", what);
  }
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
    std::tie(s.camera.width, s.camera.height) = readResolution(c, "resolution", {640, 480});
    s.camera.nearPlane = static_cast<float>(c.nonNegative("near", 0.0));
    s.camera.gaze = c.vec2("gaze", glm::vec2(0.5f, 0.5f));
    if (!(s.camera.gaze.x >= 0.0f && s.camera.gaze.x <= 1.0f && s.camera.gaze.y >= 0.0f && s.camera.gaze.y <= 1.0f))
      c.failAt("gaze", "normalised screen coordinates must be in [0, 1], got [", s.camera.gaze.x, ", ", s.camera.gaze.y, "]");
    c.finish();
  }

  const std::filesystem::path dir = path.parent_path();
  {
    const json& objs = root.has("objects") ? root.raw("objects") : json();
    if (!objs.is_array() || objs.empty()) root.fail("'objects' must be a non-empty array");
    std::set<std::string> names;
    for (std::size_t i = 0; i < objs.size(); ++i) {
      Node n(objs[i], "/objects/" + std::to_string(i), file);
      Object o = readObject(n, dir, s.meshes);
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
  return s;
}

Scene loadScene(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fileError(path.string(), "", "scene file not found");
  std::ifstream in(path, std::ios::binary);
  if (!in) fileError(path.string(), "", "scene file cannot be opened for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) fileError(path.string(), "", "error while reading the scene file");
  return parseScene(ss.str(), path);
}

}  // namespace penumbra
