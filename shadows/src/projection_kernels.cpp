// Kernels of projection shadows (penumbra/shadows/projection_shadows.h): the planar
// projection, hulls and moments (Boost.Geometry), the vague fit, jitter positions,
// priorities, the cost model's counts and the scheduler. Pure functions.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

#include <boost/geometry.hpp>
#include <boost/geometry/geometries/multi_point.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/ring.hpp>

#include "penumbra/core/error.h"
#include "penumbra/core/random.h"
#include "penumbra/shadows/projection_shadows.h"

namespace penumbra {

namespace bg = boost::geometry;

namespace {
using BgPoint = bg::model::d2::point_xy<double>;
using BgRing = bg::model::ring<BgPoint, /*ClockWise=*/false, /*Closed=*/false>;

BgRing toRing(std::span<const glm::dvec2> poly) {
  BgRing r;
  r.reserve(poly.size());
  for (const glm::dvec2& p : poly) r.emplace_back(p.x, p.y);
  return r;
}

PixelRect unite(const PixelRect& a, const PixelRect& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  return {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
}
}  // namespace

PlaneFrame makePlaneFrame(const glm::dvec3& point, const glm::dvec3& normal, const glm::dvec3& towards) {
  PlaneFrame f;
  f.origin = point;
  f.normal = glm::normalize(normal);
  if (glm::dot(towards - point, f.normal) < 0.0) f.normal = -f.normal;
  const glm::dvec3 a = std::abs(f.normal.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
  f.e1 = glm::normalize(glm::cross(a, f.normal));
  f.e2 = glm::cross(f.normal, f.e1);
  return f;
}

glm::dmat4 planarProjectionMatrix(const glm::dvec4& plane, const glm::dvec4& light) {
  // glm::outerProduct(c, r)[col][row] = c[row] * r[col]: the matrix L P^T.
  return glm::dot(plane, light) * glm::dmat4(1.0) - glm::outerProduct(light, plane);
}

bool projectToPlane(std::span<const glm::vec3> wsPoints, const PlaneFrame& plane, const glm::dvec3& wsLight,
                    std::vector<glm::dvec2>& out) {
  const glm::dvec4 P = plane.equation(), L(wsLight, 1.0);
  const glm::dmat4 M = planarProjectionMatrix(P, L);
  out.resize(wsPoints.size());
  for (std::size_t i = 0; i < wsPoints.size(); ++i) {
    const glm::dvec4 q = M * glm::dvec4(glm::dvec3(wsPoints[i]), 1.0);
    // q.w = (P . L) - (P . p) = h_L - h: positive exactly when p is below the light.
    if (!(q.w > 0.0)) return false;
    out[i] = plane.toPlane(glm::dvec3(q) / q.w);
  }
  return true;
}

std::vector<glm::dvec2> convexHull(std::span<const glm::dvec2> points, bool prefilter) {
  bg::model::multi_point<BgPoint> mp;
  mp.reserve(points.size());
  // Akl-Toussaint throw-away: the support points of eight directions (every 45
  // degrees), in counter-clockwise order, span a convex polygon of input points; a
  // point strictly inside it is not a hull vertex, so only the others go to Boost.
  // For the projection of a tessellated sphere that leaves about one point in ten.
  std::vector<glm::dvec2> poly;
  if (prefilter && points.size() > 16) {
    static constexpr double kDir[8][2] = {{1, 0}, {1, 1}, {0, 1}, {-1, 1}, {-1, 0}, {-1, -1}, {0, -1}, {1, -1}};
    std::size_t best[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (std::size_t i = 1; i < points.size(); ++i)
      for (int d = 0; d < 8; ++d)
        if (kDir[d][0] * points[i].x + kDir[d][1] * points[i].y >
            kDir[d][0] * points[best[d]].x + kDir[d][1] * points[best[d]].y)
          best[d] = i;
    for (int d = 0; d < 8; ++d)
      if (poly.empty() || points[best[d]] != poly.back()) poly.push_back(points[best[d]]);
    while (poly.size() > 1 && poly.back() == poly.front()) poly.pop_back();
  }
  auto strictlyInside = [&](const glm::dvec2& p) {
    for (std::size_t k = 0; k < poly.size(); ++k) {
      const glm::dvec2 a = poly[k], b = poly[(k + 1) % poly.size()];
      if (!((b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x) > 0.0)) return false;
    }
    return true;
  };
  const bool filter = poly.size() >= 3;
  for (const glm::dvec2& p : points)
    if (!filter || !strictlyInside(p)) mp.emplace_back(p.x, p.y);
  BgRing hull;
  if (!mp.empty()) bg::convex_hull(mp, hull);
  std::vector<glm::dvec2> out;
  out.reserve(hull.size());
  for (const BgPoint& p : hull) out.emplace_back(p.x(), p.y());
  return out;
}

PolygonMoments polygonMoments(std::span<const glm::dvec2> polygon) {
  PolygonMoments m;
  if (polygon.size() < 3) return m;
  const BgRing ring = toRing(polygon);
  m.area = bg::area(ring);
  if (!(m.area > 0.0)) {
    m.area = 0.0;
    return m;
  }
  BgPoint c(0.0, 0.0);
  bg::centroid(ring, c);
  m.centroid = {c.x(), c.y()};
  // Second moments about the centroid (Green's theorem over the edges).
  double ixx = 0.0, iyy = 0.0, ixy = 0.0;
  const std::size_t n = polygon.size();
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec2 a = polygon[i] - m.centroid, b = polygon[(i + 1) % n] - m.centroid;
    const double cr = a.x * b.y - b.x * a.y;
    ixx += cr * (a.x * a.x + a.x * b.x + b.x * b.x);
    iyy += cr * (a.y * a.y + a.y * b.y + b.y * b.y);
    ixy += cr * (a.x * b.y + 2.0 * a.x * a.y + 2.0 * b.x * b.y + b.x * a.y);
  }
  m.cxx = ixx / 12.0 / m.area;
  m.cyy = iyy / 12.0 / m.area;
  m.cxy = ixy / 24.0 / m.area;
  return m;
}

std::vector<glm::dvec2> fitVagueShape(std::span<const glm::dvec2> hull, VagueShape shape, int segments) {
  const PolygonMoments m = polygonMoments(hull);
  if (!(m.area > 0.0)) return {};
  // Principal axes of the covariance [[cxx, cxy], [cxy, cyy]]. An isotropic
  // covariance (a square, a regular polygon) has no preferred axis: theta = 0.
  const double mean = 0.5 * (m.cxx + m.cyy), dev = std::hypot(0.5 * (m.cxx - m.cyy), m.cxy);
  const double l1 = mean + dev, l2 = std::max(mean - dev, 0.0);
  const double theta = 0.5 * std::atan2(2.0 * m.cxy, m.cxx - m.cyy);
  const glm::dvec2 u(std::cos(theta), std::sin(theta)), w(-u.y, u.x);
  const double rho = l2 > 0.0 ? std::sqrt(l1 / l2) : 1.0;
  std::vector<glm::dvec2> out;
  if (shape == VagueShape::Quad) {
    // Half extents a = rho b and 4 a b = area (a rectangle's covariance is diag(a^2, b^2) / 3).
    const double b = std::sqrt(m.area / (4.0 * rho)), a = rho * b;
    const double su[4] = {-1, 1, 1, -1}, sw[4] = {-1, -1, 1, 1};
    for (int k = 0; k < 4; ++k) out.push_back(m.centroid + u * (su[k] * a) + w * (sw[k] * b));
    return out;
  }
  PENUMBRA_CHECK(segments >= 3, "segments=", segments);
  // The inscribed n-gon of the ellipse (alpha, beta) has area (n/2) alpha beta sin(2 pi / n).
  const double n = segments;
  const double beta = std::sqrt(2.0 * m.area / (n * rho * std::sin(2.0 * std::numbers::pi / n))), alpha = rho * beta;
  for (int k = 0; k < segments; ++k) {
    const double phi = 2.0 * std::numbers::pi * k / n;
    out.push_back(m.centroid + u * (alpha * std::cos(phi)) + w * (beta * std::sin(phi)));
  }
  return out;
}

std::vector<glm::dvec2> jitterPositions(const JitterSettings& s, std::size_t lightIndex) {
  if (s.kind == JitterKind::Set) {
    PENUMBRA_CHECK(!s.samples.rotatePerPixel, "projection shadows need one sample set for all pixels");
    const LightSampleSet set(s.samples, lightIndex);
    std::vector<glm::dvec2> out;
    for (const glm::vec2& uv : set.uv()) out.emplace_back(uv);
    return out;
  }
  const int K = s.positions;
  PENUMBRA_CHECK(K >= 1, "positions=", K);
  if (K == 1) return {glm::dvec2(0.5)};
  const std::uint64_t L = lightIndex;
  // A fixed pseudo-random permutation of the rows: sort by hash (ties cannot occur
  // in practice, and the index breaks them anyway).
  std::vector<int> perm(static_cast<std::size_t>(K));
  std::iota(perm.begin(), perm.end(), 0);
  std::vector<std::uint64_t> key(static_cast<std::size_t>(K));
  for (int i = 0; i < K; ++i) key[i] = hashCombine(s.seed, L, static_cast<std::uint64_t>(i), 6);
  std::sort(perm.begin(), perm.end(), [&](int a, int b) { return key[a] != key[b] ? key[a] < key[b] : a < b; });
  std::vector<glm::dvec2> out(static_cast<std::size_t>(K));
  for (int i = 0; i < K; ++i) {
    const double a = (i + static_cast<double>(randomFloat(s.seed, 0, L, static_cast<std::uint64_t>(i), 4))) / K;
    const double b = (perm[i] + static_cast<double>(randomFloat(s.seed, 0, L, static_cast<std::uint64_t>(i), 5))) / K;
    if (s.kind == JitterKind::Uniform) {
      out[i] = {a, b};
      continue;
    }
    // Truncated normal radius (inverse CDF of the Rayleigh distribution cut at 1/2).
    const double sig = s.centreSigma, cut = 1.0 - std::exp(-0.125 / (sig * sig));
    const double r = std::min(0.5, sig * std::sqrt(-2.0 * std::log(1.0 - a * cut)));
    const double phi = 2.0 * std::numbers::pi * b;
    out[i] = {0.5 + r * std::cos(phi), 0.5 + r * std::sin(phi)};
  }
  return out;
}

double priorityScore(const PriorityTerms& t, const PriorityWeights& w) {
  return w.distance * t.distance + w.motion * t.motion + w.periphery * t.periphery + w.lightExtent * t.lightExtent +
         w.occluderRatio * t.occluderRatio;
}

const char* tierName(ShadowTier t) {
  switch (t) {
    case ShadowTier::None: return "none";
    case ShadowTier::Vague: return "vague";
    case ShadowTier::Correct: return "correct";
    case ShadowTier::Detailed: return "detailed";
  }
  return "?";
}

CostFeatures planFeatures(std::span<const ScheduleItem> items, std::span<const ShadowTier> tiers,
                          const PlanSettings& s) {
  PENUMBRA_CHECK(items.size() == tiers.size(), "items ", items.size(), " tiers ", tiers.size());
  CostFeatures f;
  const double image = static_cast<double>(s.width) * s.height;
  const double K = s.positions;
  f.lights = s.lights;
  f.shadowPixels = s.lights * image;
  f.shadows = static_cast<double>(items.size());
  // Group by (light, receiver), in order of first appearance (the plan's order).
  std::vector<std::pair<std::size_t, std::size_t>> groups;
  for (const ScheduleItem& it : items) {
    const std::pair<std::size_t, std::size_t> g{it.light, it.receiver};
    if (std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
  }
  for (std::size_t i = 0; i < items.size(); ++i)
    f.projectedVertices += items[i].occluderVertices * (tiers[i] == ShadowTier::Detailed ? 1.0 + K : 1.0);
  for (const auto& [light, receiver] : groups) {
    PixelRect hardWindow, detailWindow;
    double hardTris = 0.0, detailTris = 0.0;
    bool anyDetailed = false;
    for (std::size_t i = 0; i < items.size(); ++i) {
      const ScheduleItem& it = items[i];
      if (it.light != light || it.receiver != receiver) continue;
      if ((tiers[i] == ShadowTier::Correct || tiers[i] == ShadowTier::Vague) && !it.bounds.empty()) {
        hardWindow = unite(hardWindow, it.bounds);
        hardTris += tiers[i] == ShadowTier::Correct ? it.hullVertices - 2 : s.vagueVertices - 2;
      } else if (tiers[i] == ShadowTier::Detailed) {
        anyDetailed = true;
        detailWindow = unite(detailWindow, it.detailedBounds);
        detailTris += it.hullVertices - 2;
      }
    }
    if (!hardWindow.empty()) {
      f.passes += 1;
      f.passPixels += static_cast<double>(hardWindow.pixels());
      f.passTriangles += hardTris;
    }
    if (anyDetailed) {
      const double window = s.clip ? static_cast<double>(detailWindow.pixels()) : image;
      f.passes += K;
      f.passPixels += K * window;
      f.passTriangles += K * detailTris;
      f.accumulatedPixels += K * window;
    }
  }
  return f;
}

std::vector<ShadowTier> scheduleTiers(std::span<const ScheduleItem> items, const PlanSettings& s,
                                      const CostModel& model, double budgetMs) {
  std::vector<std::size_t> order(items.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return items[a].priority > items[b].priority; });
  std::vector<ShadowTier> tiers(items.size(), ShadowTier::None);
  for (const std::size_t i : order) {
    for (const ShadowTier t : {ShadowTier::Detailed, ShadowTier::Correct, ShadowTier::Vague}) {
      if (t == ShadowTier::Detailed && !items[i].detailedAllowed) continue;
      tiers[i] = t;
      if (model.totalMs(planFeatures(items, tiers, s)) <= budgetMs) break;
      tiers[i] = ShadowTier::None;
    }
  }
  return tiers;
}

}  // namespace penumbra
