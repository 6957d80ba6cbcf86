#include "penumbra/scenes/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "penumbra/core/error.h"

namespace penumbra {

Basis makeBasis(const glm::dvec3& forward, const glm::dvec3& upHint) {
  const double len = glm::length(forward);
  PENUMBRA_CHECK(len > 0.0 && std::isfinite(len), "forward=(", forward.x, ",", forward.y, ",", forward.z, ")");
  Basis b;
  b.forward = forward / len;
  const glm::dvec3 candidates[3] = {upHint, {0, 1, 0}, {0, 0, -1}};
  for (const auto& c : candidates) {
    const double cl = glm::length(c);
    if (!(cl > 0.0) || std::abs(glm::dot(b.forward, c / cl)) > 0.999) continue;
    b.right = glm::normalize(glm::cross(b.forward, c));
    b.up = glm::cross(b.right, b.forward);
    return b;
  }
  PENUMBRA_CHECK(false, "no usable up vector");
}

glm::dmat4 Transform::matrix() const {
  const glm::dvec3 r = glm::radians(glm::dvec3(rotateDeg));
  const double cx = std::cos(r.x), sx = std::sin(r.x);
  const double cy = std::cos(r.y), sy = std::sin(r.y);
  const double cz = std::cos(r.z), sz = std::sin(r.z);
  // Column-major (glm): m[col][row].
  const glm::dmat3 rx(1, 0, 0, 0, cx, sx, 0, -sx, cx);
  const glm::dmat3 ry(cy, 0, -sy, 0, 1, 0, sy, 0, cy);
  const glm::dmat3 rz(cz, sz, 0, -sz, cz, 0, 0, 0, 1);
  const glm::dmat3 rs = rz * ry * rx * glm::dmat3(scale.x, 0, 0, 0, scale.y, 0, 0, 0, scale.z);
  glm::dmat4 m(rs);
  m[3] = glm::dvec4(glm::dvec3(translate), 1.0);
  return m;
}

Emitter Light::emitter() const {
  const Basis b = basis();
  Emitter e;
  e.shape = shape;
  e.wsCentre = glm::dvec3(wsPosition);
  e.right = b.right;
  e.up = b.up;
  e.size = glm::dvec2(size);
  if (shape == LightShape::Directional) {
    e.wsCentre = glm::dvec3(0.0);
    e.size = {std::tan(glm::radians(0.5 * static_cast<double>(angularDiameterDeg))), 0.0};
    e.wsToLight = -b.forward;
  }
  return e;
}

const char* Light::typeName() const {
  switch (shape) {
    case LightShape::Rect: return "rect";
    case LightShape::Disk: return "disk";
    case LightShape::Point: return spotFovDeg > 0.0f ? "spot" : "point";
    case LightShape::Directional: return "directional";
  }
  return "?";
}

double Light::area() const {
  switch (shape) {
    case LightShape::Rect: return static_cast<double>(size.x) * size.y;
    case LightShape::Disk: return std::numbers::pi * size.x * size.x;
    case LightShape::Point:
    case LightShape::Directional: return 0.0;
  }
  return 0.0;
}

double Light::worldSize() const {
  switch (shape) {
    case LightShape::Rect: return std::hypot(static_cast<double>(size.x), static_cast<double>(size.y));
    case LightShape::Disk: return 2.0 * size.x;
    case LightShape::Point:
    case LightShape::Directional: return 0.0;
  }
  return 0.0;
}

namespace {

glm::vec3 catmullRom(const glm::vec3& p0, const glm::vec3& p1, const glm::vec3& p2, const glm::vec3& p3, float t) {
  const float t2 = t * t, t3 = t2 * t;
  return 0.5f * ((2.0f * p1) + (-p0 + p2) * t + (2.0f * p0 - 5.0f * p1 + 4.0f * p2 - p3) * t2 +
                 (-p0 + 3.0f * p1 - 3.0f * p2 + p3) * t3);
}

glm::vec3 evalTrack(const Track& tr, const std::string& prop, int frame) {
  const auto& k = tr.keys;
  if (frame <= k.front().frame) return k.front().values.at(prop);
  if (frame >= k.back().frame) return k.back().values.at(prop);
  std::size_t i = 0;
  while (k[i + 1].frame <= frame) ++i;
  const float t = static_cast<float>(frame - k[i].frame) / static_cast<float>(k[i + 1].frame - k[i].frame);
  const glm::vec3& a = k[i].values.at(prop);
  const glm::vec3& b = k[i + 1].values.at(prop);
  if (tr.interpolation == Interpolation::Linear) return a + (b - a) * t;
  const glm::vec3& pa = k[i == 0 ? 0 : i - 1].values.at(prop);
  const glm::vec3& pb = k[std::min(i + 2, k.size() - 1)].values.at(prop);
  return catmullRom(pa, a, b, pb, t);
}

}  // namespace

Scene Scene::atFrame(int frame) const {
  if (frame < 0 || frame >= animation.frameCount)
    fileError(path.string(), "", "frame ", frame, " is out of range; the scene has ", animation.frameCount,
               " frame(s), 0..", animation.frameCount - 1);
  Scene s = *this;
  for (const Track& tr : animation.tracks) {
    for (const auto& [prop, unused] : tr.keys.front().values) {
      const glm::vec3 v = evalTrack(tr, prop, frame);
      if (tr.target == Track::Target::Object) {
        Transform& t = s.objects[tr.index].transform;
        if (prop == "translate") t.translate = v;
        else if (prop == "rotate_deg") t.rotateDeg = v;
        else if (prop == "scale") t.scale = v;
      } else {
        Light& l = s.lights[tr.index];
        if (prop == "position") l.wsPosition = v;
        else if (prop == "look_at") l.wsLookAt = v;
        else if (prop == "normal" || prop == "direction") l.wsNormal = v;
      }
    }
  }
  for (Light& l : s.lights) {
    if (l.wsLookAt) l.wsNormal = *l.wsLookAt - l.wsPosition;
    const float len = glm::length(l.wsNormal);
    if (!(len > 0.0f) || !std::isfinite(len))
      fileError(path.string(), "", "light '", l.name, "' at frame ", frame,
                 " has no direction (look_at equals position, or normal or direction is zero)");
    l.wsNormal /= len;
  }
  return s;
}

void buildWorldGeometry(const Scene& scene, WorldGeometry& out) {
  out.wsPositions.clear();
  out.wsNormals.clear();
  out.triangles.clear();
  out.triObject.clear();
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (std::size_t oi = 0; oi < scene.objects.size(); ++oi) {
    const Object& o = scene.objects[oi];
    const TriangleMesh& m = *o.mesh;
    const glm::dmat4 M = o.transform.matrix();
    const glm::dmat3 N = glm::transpose(glm::inverse(glm::dmat3(M)));
    const auto base = static_cast<std::uint32_t>(out.wsPositions.size());
    for (std::size_t v = 0; v < m.positions.size(); ++v) {
      const glm::vec3 p(M * glm::dvec4(glm::dvec3(m.positions[v]), 1.0));
      out.wsPositions.push_back(p);
      glm::vec3 n(0.0f);
      if (m.hasNormals() && m.normals[v] != glm::vec3(0.0f)) n = glm::vec3(glm::normalize(N * glm::dvec3(m.normals[v])));
      out.wsNormals.push_back(n);
    }
    for (const auto& t : m.triangles) {
      out.triangles.emplace_back(t + base);
      out.triObject.push_back(static_cast<std::uint32_t>(oi));
      for (int k = 0; k < 3; ++k) {
        lo = glm::min(lo, out.wsPositions[base + t[k]]);
        hi = glm::max(hi, out.wsPositions[base + t[k]]);
      }
    }
  }
  if (out.triangles.empty()) lo = hi = glm::vec3(0.0f);
  out.boundsMin = lo;
  out.boundsMax = hi;
}

std::vector<ReceiverPlane> receiverPlanes(const Scene& scene) {
  std::vector<ReceiverPlane> out;
  for (std::size_t oi = 0; oi < scene.objects.size(); ++oi) {
    const Object& o = scene.objects[oi];
    if (!o.receiver) continue;
    const glm::dmat4 M = o.transform.matrix();
    const glm::dmat3 N = glm::transpose(glm::inverse(glm::dmat3(M)));
    ReceiverPlane r;
    r.object = oi;
    r.wsPoint = glm::dvec3(M * glm::dvec4(glm::dvec3(o.receiver->osPoint), 1.0));
    r.wsNormal = glm::normalize(N * glm::dvec3(o.receiver->osNormal));
    out.push_back(r);
  }
  return out;
}

std::vector<std::int32_t> receiverTriangles(const Scene& scene, const WorldGeometry& world,
                                            const std::vector<ReceiverPlane>& receivers) {
  std::vector<std::int32_t> out(world.triangles.size(), kNoReceiver);
  if (receivers.empty()) return out;
  std::vector<std::int32_t> ofObject(scene.objects.size(), kNoReceiver);
  for (std::size_t r = 0; r < receivers.size(); ++r) ofObject[receivers[r].object] = static_cast<std::int32_t>(r);
  const double tolerance = 1e-5 * std::max(1.0, world.diameter());
  for (std::size_t t = 0; t < world.triangles.size(); ++t) {
    const std::int32_t r = ofObject[world.triObject[t]];
    if (r == kNoReceiver) continue;
    const ReceiverPlane& p = receivers[static_cast<std::size_t>(r)];
    bool onPlane = true;
    for (int k = 0; k < 3; ++k)
      onPlane = onPlane && std::abs(glm::dot(glm::dvec3(world.wsPositions[world.triangles[t][k]]) - p.wsPoint,
                                             p.wsNormal)) <= tolerance;
    if (onPlane) out[t] = r;
  }
  return out;
}

void checkWorldExtent(const Scene& scene, const WorldGeometry& world, int frame) {
  auto reach = [](const glm::vec3& v) { return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}); };
  double r = 0.0;
  for (const glm::vec3& p : world.wsPositions) {
    const double a = reach(p);
    if (!(a <= r)) r = std::isnan(a) ? std::numeric_limits<double>::infinity() : a;  // NaN counts as unbounded
  }
  for (const Light& l : scene.lights) r = std::max(r, reach(l.wsPosition) + 0.5 * l.worldSize());
  if (!(r <= kMaxSceneExtent))
    fileError(scene.path.string(), "", "at frame ", frame, " the scene reaches ", r,
              " in world space, beyond the supported +-", kMaxSceneExtent, " scene units");
}

}  // namespace penumbra
