#include "penumbra/shadows/light_views.h"

#include <algorithm>
#include <cmath>

#include "penumbra/core/error.h"

namespace penumbra {

bool viewDepthRange(const ViewSampleBuffer& view, double& zNear, double& zFar) {
  zNear = 1e300;
  zFar = -1e300;
  for (const ViewSample& s : view.samples)
    if (s.covered()) {
      zNear = std::min(zNear, static_cast<double>(s.viewDepth));
      zFar = std::max(zFar, static_cast<double>(s.viewDepth));
    }
  return zFar >= zNear;
}

std::vector<double> cascadeSplits(double zNear, double zFar, int count, SplitScheme scheme, double lambda) {
  PENUMBRA_CHECK(zNear > 0.0 && zFar > zNear && count >= 1, "near=", zNear, " far=", zFar, " count=", count);
  std::vector<double> z(static_cast<std::size_t>(count) + 1);
  for (int i = 0; i <= count; ++i) {
    const double f = static_cast<double>(i) / count;
    const double uni = zNear + (zFar - zNear) * f;
    const double lg = zNear * std::pow(zFar / zNear, f);
    switch (scheme) {
      case SplitScheme::Uniform: z[i] = uni; break;
      case SplitScheme::Logarithmic: z[i] = lg; break;
      case SplitScheme::Practical: z[i] = lambda * lg + (1.0 - lambda) * uni; break;
    }
  }
  z.front() = zNear;
  z.back() = zFar;
  return z;
}

int cascadeOf(std::span<const double> splits, double z) {
  const int count = static_cast<int>(splits.size()) - 1;
  for (int i = 0; i + 1 < count; ++i)
    if (z < splits[i + 1]) return i;
  return count - 1;
}

double cascadeBlendWeight(std::span<const double> splits, int i, double z, double blend) {
  const int count = static_cast<int>(splits.size()) - 1;
  if (i + 1 >= count || !(blend > 0.0)) return 0.0;
  const double end = splits[i + 1], start = end - blend * (end - splits[i]);
  if (!(z >= start && z < end)) return 0.0;
  return (z - start) / (end - start);
}

double lispsmNopt(double zNear, double zFar, double sinGamma) {
  PENUMBRA_CHECK(zNear > 0.0 && zFar >= zNear && sinGamma > 0.0, "near=", zNear, " far=", zFar, " sin=", sinGamma);
  return (zNear + std::sqrt(zNear * zFar)) / sinGamma;
}

namespace {

double sceneMargin(const WorldGeometry& world) { return 1e-3 * std::max(world.diameter(), 1e-6); }

/// Half-extent of [lo, hi] grown so that the interval covers width - 2 margin texels.
double paddedHalf(double lo, double hi, int width, double marginTexels) {
  double h = 0.5 * (hi - lo);
  h = std::max(h, 1e-9 * std::max(std::abs(lo), std::abs(hi)) + 1e-300);
  h *= static_cast<double>(width) / std::max(1.0, width - 2.0 * marginTexels);
  return h * (1.0 + 1e-9);
}

glm::dvec4 row(const glm::dvec3& a, double b) { return {a, b}; }

/// The General view of a directional light whose lateral image is (rx . P, ry . P) /
/// (rw . P), P = (p, 1): fitted to the focus with a margin, with the shared depth row
/// (light_views.h). `ok` is false when some focus point has rw . P <= 0.
RasterView fitLateralMap(glm::dvec4 rx, glm::dvec4 ry, glm::dvec4 rw, std::span<const glm::dvec3> focus,
                         const Basis& basis, const LightDepthSpan& span, int width, int height, double marginTexels,
                         bool& ok) {
  double a0 = 1e300, a1 = -1e300, b0 = 1e300, b1 = -1e300, w0 = 1e300, w1 = -1e300;
  for (const glm::dvec3& p : focus) {
    const glm::dvec4 P(p, 1.0);
    const double w = glm::dot(rw, P);
    w0 = std::min(w0, w);
    w1 = std::max(w1, w);
    if (!(w > 0.0)) continue;
    const double a = glm::dot(rx, P) / w, b = glm::dot(ry, P) / w;
    a0 = std::min(a0, a);
    a1 = std::max(a1, a);
    b0 = std::min(b0, b);
    b1 = std::max(b1, b);
  }
  ok = !focus.empty() && w0 > 1e-9 * w1;
  if (!ok) return RasterView{};
  // Scale every row by 1 / w1 (the map is unchanged) to keep numbers near 1.
  rx /= w1;
  ry /= w1;
  rw /= w1;
  w0 /= w1;
  const double ah = paddedHalf(a0, a1, width, marginTexels), ac = 0.5 * (a0 + a1);
  const double bh = paddedHalf(b0, b1, height, marginTexels), bc = 0.5 * (b0 + b1);
  const glm::dvec4 cx = (rx - ac * rw) / ah, cy = (ry - bc * rw) / bh;
  // d = z / w = kappa (f_far - f) / w: 1 at f_near and the smallest w, 0 at f_far.
  const double kappa = w0 / (span.fFar - span.fNear);
  const glm::dvec4 cz = row(-kappa * basis.forward, kappa * span.fFar);
  glm::dmat4 m;
  for (int c = 0; c < 4; ++c) {
    m[c][0] = cx[c];
    m[c][1] = cy[c];
    m[c][2] = cz[c];
    m[c][3] = rw[c];
  }
  return makeGeneralView(m, basis.forward * span.fNear, basis, width, height);
}

}  // namespace

LightDepthSpan directionalDepthSpan(const Light& light, const WorldGeometry& world, std::span<const glm::dvec3> focus) {
  const glm::dvec3 F = light.basis().forward;
  double fNear = 1e300, fFar = -1e300;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 p((c & 1) ? world.boundsMax.x : world.boundsMin.x, (c & 2) ? world.boundsMax.y : world.boundsMin.y,
                       (c & 4) ? world.boundsMax.z : world.boundsMin.z);
    fNear = std::min(fNear, glm::dot(p, F));
  }
  for (const glm::dvec3& p : focus) fFar = std::max(fFar, glm::dot(p, F));
  if (focus.empty()) fFar = fNear;
  const double m = sceneMargin(world);
  return {std::min(fNear, fFar) - m, fFar + m};
}

bool lispsmBasis(const Light& light, const RasterView& camera, Basis& basis, double& sinGamma) {
  basis = light.basis();
  const glm::dvec3 F = basis.forward, v = camera.basis.forward;
  const glm::dvec3 w = v - F * glm::dot(v, F);
  sinGamma = glm::length(w);
  if (!(sinGamma >= 1e-3)) return false;
  basis.up = w / sinGamma;
  basis.right = glm::cross(F, basis.up);
  return true;
}

RasterView uniformViewInFrame(const Light& light, const Basis& basis, const WorldGeometry& world,
                              std::span<const glm::dvec3> focus, int width, int height, double marginTexels) {
  PENUMBRA_CHECK(glm::length(basis.forward - light.basis().forward) < 1e-9, "the frame must look along the light");
  return makeDirectionalView(basis, world, focus, width, height, marginTexels);
}

RasterView lispsmView(const Light& light, const WorldGeometry& world, const RasterView& camera,
                      std::span<const glm::dvec3> focus, double zNear, double zFar, double n, int width, int height,
                      double marginTexels, WarpInfo* info) {
  PENUMBRA_CHECK(light.directional(), "lispsm needs a directional light");
  WarpInfo local;
  WarpInfo& wi = info ? *info : local;
  wi = WarpInfo{};
  Basis b;
  double sinGamma = 0.0;
  const bool axis = lispsmBasis(light, camera, b, sinGamma);
  wi.sinGamma = sinGamma;
  if (!axis || focus.empty() || !(zNear > 0.0) || !(zFar >= zNear))
    return uniformViewInFrame(light, b, world, focus, width, height, marginTexels);
  wi.nOpt = lispsmNopt(zNear, zFar, sinGamma);
  wi.n = n > 0.0 ? n : wi.nOpt;
  // Lateral coordinates s = R . p, u = W . p of the focus; the projection centre C.
  double u0 = 1e300, u1 = -1e300;
  for (const glm::dvec3& p : focus) {
    const double u = glm::dot(p, b.up);
    u0 = std::min(u0, u);
    u1 = std::max(u1, u);
  }
  const double d = std::max(u1 - u0, 1e-9 * std::max(world.diameter(), 1e-6));
  const double nn = wi.n;
  const double uc = u0 - nn, sc = glm::dot(camera.wsEye, b.right);
  // P in homogeneous form, t = u - u0: x = s - s_c, y = t (2n + d) - n d, w = u - u_c = n + t;
  // y / w runs from -d at the near plane to +d at the far plane (times d: the usual
  // [-1, 1] post-perspective depth), written so that no term cancels for large n.
  const glm::dvec4 rx = row(b.right, -sc);
  const glm::dvec4 ry = row((2.0 * nn + d) * b.up, -(2.0 * nn + d) * u0 - nn * d);
  const glm::dvec4 rw = row(b.up, -uc);
  bool ok = false;
  RasterView v = fitLateralMap(rx, ry, rw, focus, b, directionalDepthSpan(light, world, focus), width, height,
                               marginTexels, ok);
  PENUMBRA_CHECK(ok, "lispsm: a focus point behind the warp's centre");
  wi.warped = true;
  return v;
}

RasterView psmView(const Light& light, const WorldGeometry& world, const RasterView& camera,
                   std::span<const glm::dvec3> focus, double zNear, double zFar, bool moveBack, int width, int height,
                   double marginTexels, WarpInfo* info) {
  PENUMBRA_CHECK(light.directional(), "psm needs a directional light");
  PENUMBRA_CHECK(camera.kind == ProjectionKind::Perspective, "psm needs a perspective camera");
  WarpInfo local;
  WarpInfo& wi = info ? *info : local;
  wi = WarpInfo{};
  const Basis lb = light.basis();
  const glm::dvec3 F = lb.forward, toSun = -F;
  const Basis& cb = camera.basis;
  const glm::dvec3 v = cb.forward;
  wi.sinGamma = glm::length(v - F * glm::dot(v, F));
  auto uniform = [&] {
    wi.fallback = true;
    return makeDirectionalView(light, world, focus, width, height, marginTexels);
  };
  if (focus.empty() || !(zNear > 0.0) || !(zFar >= zNear)) return uniform();
  const LightDepthSpan span = directionalDepthSpan(light, world, focus);
  // The receivers' extrusion towards the sun to the scene's bounds: its nearest camera depth.
  double zBody = 1e300;
  const double fMin = span.fNear;
  for (const glm::dvec3& p : focus) {
    const glm::dvec3 ext = p - F * (glm::dot(p, F) - fMin);
    zBody = std::min({zBody, glm::dot(p - camera.wsEye, v), glm::dot(ext - camera.wsEye, v)});
  }
  const double delta = moveBack ? std::max(0.0, zNear - zBody) : 0.0;
  wi.moveBack = delta;
  // The virtual camera: moved back by delta; its near plane stays zNear in front of
  // it (after the move the body's nearest point), its far plane the farthest receiver.
  const glm::dvec3 eye = camera.wsEye - v * delta;
  const double nv = zNear, farPlane = zFar + delta;
  // The virtual camera's clip matrix: (xv / tanX, yv / tanY, A zv + B, zv), z in [-1, 1]
  // over [near, far] (the post-perspective space of the paper).
  const double A = (farPlane + nv) / (farPlane - nv), B = -2.0 * farPlane * nv / (farPlane - nv);
  glm::dmat4 pc(0.0);
  for (int a = 0; a < 3; ++a) {
    pc[a][0] = cb.right[a] / camera.tanHalfX;
    pc[a][1] = cb.up[a] / camera.tanHalfY;
    pc[a][2] = A * v[a];
    pc[a][3] = v[a];
  }
  pc[3][0] = -glm::dot(cb.right, eye) / camera.tanHalfX;
  pc[3][1] = -glm::dot(cb.up, eye) / camera.tanHalfY;
  pc[3][2] = -A * glm::dot(v, eye) + B;
  pc[3][3] = -glm::dot(v, eye);
  // The sun in PPS: Pc (towards the sun, 0).
  const glm::dvec4 L = pc * glm::dvec4(toSun, 0.0);
  const glm::dvec3 Lxyz(L);
  const double lw = L.w;
  wi.pssLightW = lw;
  // The receivers' PPS bounding box and its centre c.
  glm::dvec3 lo(1e300), hi(-1e300);
  for (const glm::dvec3& p : focus) {
    const glm::dvec4 q = pc * glm::dvec4(p, 1.0);
    const glm::dvec3 qe = glm::dvec3(q) / q.w;
    lo = glm::min(lo, qe);
    hi = glm::max(hi, qe);
  }
  const glm::dvec3 c = 0.5 * (lo + hi);
  // The image: perspective from the PPS light onto the plane perpendicular to the
  // direction from it to c (an orthographic one when lw = 0), written without
  // dividing by lw: x = ax . (q - c), y = ay . (q - c), w = lw dir . (q - c) + |dirH|,
  // dirH = lw c - L (light_views.h; each row is a plane through the PPS light).
  const glm::dvec3 dirH = lw * c - Lxyz;
  const double dirLen = glm::length(dirH);
  if (!(dirLen > 1e-12 * (glm::length(Lxyz) + std::abs(lw)))) return uniform();
  const Basis ib = makeBasis(dirH / dirLen, {0, 1, 0});
  glm::dmat4 k(0.0);
  auto setRow = [&](int r, const glm::dvec3& xyz, double w) {
    k[0][r] = xyz.x;
    k[1][r] = xyz.y;
    k[2][r] = xyz.z;
    k[3][r] = w;
  };
  setRow(0, ib.right, -glm::dot(ib.right, c));
  setRow(1, ib.up, -glm::dot(ib.up, c));
  setRow(3, lw * ib.forward, -lw * glm::dot(ib.forward, c) + dirLen);
  const glm::dmat4 kp = k * pc;
  auto worldRow = [&](int r) { return glm::dvec4(kp[0][r], kp[1][r], kp[2][r], kp[3][r]); };
  bool ok = false;
  RasterView out = fitLateralMap(worldRow(0), worldRow(1), worldRow(3), focus, lb, span, width, height, marginTexels, ok);
  if (!ok) return uniform();
  wi.warped = true;
  return out;
}

bool cropToFocus(const RasterView& base, std::span<const glm::dvec3> focus, int width, int height, double marginTexels,
                 RasterView& out) {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const glm::dvec3& p : focus) {
    if (!base.inDepthRange(p)) continue;
    const glm::dvec3 q = base.project(p);
    if (!(q.x >= 0.0 && q.x < base.width && q.y >= 0.0 && q.y < base.height)) continue;
    x0 = std::min(x0, q.x);
    x1 = std::max(x1, q.x);
    y0 = std::min(y0, q.y);
    y1 = std::max(y1, q.y);
  }
  if (!(x1 >= x0)) return false;
  const double hx = paddedHalf(x0, x1, width, marginTexels), hy = paddedHalf(y0, y1, height, marginTexels);
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  const double ex0 = std::max(0.0, cx - hx), ex1 = std::min(static_cast<double>(base.width), cx + hx);
  const double ey0 = std::max(0.0, cy - hy), ey1 = std::min(static_cast<double>(base.height), cy + hy);
  out = cropView(base, ex0, ey0, ex1, ey1, width, height);
  return true;
}

}  // namespace penumbra
