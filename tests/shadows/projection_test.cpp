// Projection shadows (RTShadow): the kernels against closed forms, the scheduler
// against hand-computed plans, and the tiers against independent ray tests and the
// Embree reference.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/projection_shadows.h"
#include "penumbra/shadows/registry.h"
#include "test_support.h"

namespace penumbra {
namespace {

// ---- Kernels --------------------------------------------------------------------------

/// True when `got` is a cyclic rotation of `want` (to `tol`).
bool sameCycle(const std::vector<glm::dvec2>& got, const std::vector<glm::dvec2>& want, double tol) {
  if (got.size() != want.size()) return false;
  for (std::size_t s = 0; s < got.size(); ++s) {
    bool all = true;
    for (std::size_t i = 0; i < got.size() && all; ++i)
      all = glm::length(got[(s + i) % got.size()] - want[i]) <= tol;
    if (all) return true;
  }
  return false;
}

TEST(ProjectionKernels, BlinnMatrixPutsPointsOnThePlaneAndOnTheLightRay) {
  // Plane y = 0, point light (1, 4, 2). The point (2, 2, 0) is at half the light's
  // height, so its shadow is twice as far from the light's foot (1, 0, 2): (3, 0, -2).
  const glm::dmat4 M = planarProjectionMatrix({0, 1, 0, 0}, {1, 4, 2, 1});
  const glm::dvec4 q = M * glm::dvec4(2, 2, 0, 1);
  EXPECT_NEAR(q.x / q.w, 3.0, 1e-12);
  EXPECT_NEAR(q.y / q.w, 0.0, 1e-12);
  EXPECT_NEAR(q.z / q.w, -2.0, 1e-12);
  // A directional light straight down (w = 0) projects orthographically.
  const glm::dvec4 d = planarProjectionMatrix({0, 1, 0, 0}, {0, 1, 0, 0}) * glm::dvec4(0.7, 3.0, -1.2, 1.0);
  EXPECT_NEAR(d.x / d.w, 0.7, 1e-12);
  EXPECT_NEAR(d.y / d.w, 0.0, 1e-12);
  EXPECT_NEAR(d.z / d.w, -1.2, 1e-12);
}

TEST(ProjectionKernels, UnitCubeUnderAPointLightStraightAboveProjectsToTheAnalyticSquare) {
  // Cube [-0.5, 0.5] x [1, 2] x [-0.5, 0.5], point light (0, 4, 0), plane y = 0. The
  // top face (h = 2) scales by 4 / (4 - 2) = 2 to [-1, 1]^2; the bottom face (h = 1)
  // by 4/3, inside it. The hull is the square [-1, 1]^2, area 4, centroid 0.
  std::vector<glm::vec3> corners;
  for (int i = 0; i < 8; ++i)
    corners.emplace_back((i & 1) ? 0.5f : -0.5f, (i & 2) ? 2.0f : 1.0f, (i & 4) ? 0.5f : -0.5f);
  const glm::dvec3 light(0, 4, 0);
  const PlaneFrame plane = makePlaneFrame({0, 0, 0}, {0, 1, 0}, light);
  std::vector<glm::dvec2> projected;
  ASSERT_TRUE(projectToPlane(corners, plane, light, projected));
  const std::vector<glm::dvec2> hull = convexHull(projected);
  ASSERT_EQ(hull.size(), 4u);
  std::vector<glm::dvec2> xz;
  for (const glm::dvec2& h : hull) {
    const glm::dvec3 w = plane.toWorld(h);
    EXPECT_NEAR(w.y, 0.0, 1e-12);
    EXPECT_NEAR(std::abs(w.x), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(w.z), 1.0, 1e-12);
    xz.emplace_back(w.x, w.z);
  }
  // All four corners of the square, each once.
  for (const glm::dvec2 c : {glm::dvec2(-1, -1), glm::dvec2(1, -1), glm::dvec2(1, 1), glm::dvec2(-1, 1)})
    EXPECT_EQ(std::count_if(xz.begin(), xz.end(), [&](const glm::dvec2& p) { return glm::length(p - c) < 1e-12; }), 1);
  const PolygonMoments m = polygonMoments(hull);
  EXPECT_NEAR(m.area, 4.0, 1e-12);
  EXPECT_NEAR(glm::length(plane.toWorld(m.centroid)), 0.0, 1e-12);
  // A vertex at the light's height has no finite projection.
  corners.emplace_back(0.0f, 4.0f, 0.0f);
  EXPECT_FALSE(projectToPlane(corners, plane, light, projected));
}

TEST(ProjectionKernels, HullOfAKnownPointSet) {
  // The rectangle (0,0)-(4,3) with points inside, on its edges and repeated: the hull
  // is its four corners, counter-clockwise, without the collinear edge points.
  const std::vector<glm::dvec2> pts = {{1, 1}, {0, 0}, {2, 0}, {4, 0}, {4, 1.5}, {4, 3}, {3, 2}, {0, 3},
                                       {0, 1}, {2, 3}, {4, 3}, {0.5, 2.5}, {3.9, 0.1}, {0, 0}};
  const std::vector<glm::dvec2> hull = convexHull(pts);
  EXPECT_TRUE(sameCycle(hull, {{0, 0}, {4, 0}, {4, 3}, {0, 3}}, 0.0)) << hull.size();
  EXPECT_NEAR(polygonMoments(hull).area, 12.0, 1e-12);  // positive: counter-clockwise
  // A regular hexagon of radius 2 around (1, -1) with points strictly inside it.
  std::vector<glm::dvec2> hex, cloud;
  for (int k = 0; k < 6; ++k) {
    const double a = std::numbers::pi / 3.0 * k;
    hex.emplace_back(1.0 + 2.0 * std::cos(a), -1.0 + 2.0 * std::sin(a));
  }
  for (int k = 0; k < 30; ++k) {
    const double a = 0.37 * k, r = 1.5 * (k % 7) / 7.0;  // radius < sqrt(3), the hexagon's inradius
    cloud.emplace_back(1.0 + r * std::cos(a), -1.0 + r * std::sin(a));
  }
  cloud.insert(cloud.begin() + 10, hex.begin(), hex.end());
  EXPECT_TRUE(sameCycle(convexHull(cloud), hex, 1e-12));
  // Collinear points have no area.
  const std::vector<glm::dvec2> line = {{0, 0}, {1, 1}, {2, 2}};
  EXPECT_EQ(polygonMoments(convexHull(line)).area, 0.0);
}

TEST(ProjectionKernels, PrefilteredHullEqualsBoostsHullOfAllPoints) {
  // Random clouds, lattice clouds (ties in every support direction) and the
  // projection-like ring of a sphere: the throw-away filter must never drop a hull vertex.
  std::uint64_t h = 99;
  auto next = [&] {
    h = h * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(h >> 11) / 9007199254740992.0;
  };
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<glm::dvec2> pts;
    const int n = 17 + static_cast<int>(next() * 400);
    for (int i = 0; i < n; ++i) {
      if (trial % 3 == 0) pts.emplace_back(std::floor(next() * 6), std::floor(next() * 4));  // lattice
      else if (trial % 3 == 1) pts.emplace_back(next() * 3 - 1, next() * 2 + 5);
      else {
        const double a = next() * 2 * std::numbers::pi, r = 1.0 - 0.3 * next() * next();
        pts.emplace_back(2.0 * r * std::cos(a), r * std::sin(a));
      }
    }
    EXPECT_EQ(convexHull(pts, true), convexHull(pts, false)) << "trial " << trial;
  }
}

std::vector<glm::dvec2> rotatedRectangle(glm::dvec2 c, double w, double h, double deg) {
  const double a = glm::radians(deg);
  const glm::dvec2 u(std::cos(a), std::sin(a)), v(-u.y, u.x);
  return {c - u * (w / 2) - v * (h / 2), c + u * (w / 2) - v * (h / 2), c + u * (w / 2) + v * (h / 2),
          c - u * (w / 2) + v * (h / 2)};
}

TEST(ProjectionKernels, MomentsOfARectangle) {
  // A w x h rectangle: covariance diag(w^2, h^2) / 12 in its own axes.
  const PolygonMoments m = polygonMoments(rotatedRectangle({1, 2}, 2.0, 1.0, 0.0));
  EXPECT_NEAR(m.area, 2.0, 1e-12);
  EXPECT_NEAR(m.centroid.x, 1.0, 1e-12);
  EXPECT_NEAR(m.centroid.y, 2.0, 1e-12);
  EXPECT_NEAR(m.cxx, 4.0 / 12.0, 1e-12);
  EXPECT_NEAR(m.cyy, 1.0 / 12.0, 1e-12);
  EXPECT_NEAR(m.cxy, 0.0, 1e-12);
  // Rotated by 90 degrees the two swap.
  const PolygonMoments r = polygonMoments(rotatedRectangle({0, 0}, 2.0, 1.0, 90.0));
  EXPECT_NEAR(r.cxx, 1.0 / 12.0, 1e-12);
  EXPECT_NEAR(r.cyy, 4.0 / 12.0, 1e-12);
}

TEST(ProjectionKernels, VagueQuadOfARectangleIsTheRectangleAndTheEllipseKeepsAreaAndAxes) {
  const std::vector<glm::dvec2> rect = rotatedRectangle({1, 2}, 3.0, 1.0, 30.0);
  const std::vector<glm::dvec2> quad = fitVagueShape(rect, VagueShape::Quad, 0);
  EXPECT_TRUE(sameCycle(quad, rect, 1e-9));
  const std::vector<glm::dvec2> ell = fitVagueShape(rect, VagueShape::Ellipse, 24);
  ASSERT_EQ(ell.size(), 24u);
  const PolygonMoments m = polygonMoments(ell);
  EXPECT_NEAR(m.area, 3.0, 1e-9);
  EXPECT_NEAR(m.centroid.x, 1.0, 1e-9);
  EXPECT_NEAR(m.centroid.y, 2.0, 1e-9);
  // The major axis at 30 degrees: 0.5 atan2(2 cxy, cxx - cyy).
  EXPECT_NEAR(0.5 * std::atan2(2.0 * m.cxy, m.cxx - m.cyy), glm::radians(30.0), 1e-9);
  // A regular 24-gon's covariance is isotropic, so the ellipse's eigenvalue ratio is
  // its axis ratio squared: (3 / 1)^2 = 9.
  const double mean = 0.5 * (m.cxx + m.cyy), dev = std::hypot(0.5 * (m.cxx - m.cyy), m.cxy);
  EXPECT_NEAR((mean + dev) / (mean - dev), 9.0, 1e-9);
}

TEST(ProjectionKernels, JitterPositionsStratifyCentreOnMedianAndMatchTheSharedSet) {
  JitterSettings s;
  s.positions = 8;
  s.seed = 7;
  s.kind = JitterKind::Uniform;
  const std::vector<glm::dvec2> u = jitterPositions(s, 0);
  ASSERT_EQ(u.size(), 8u);
  // N-rooks: one position in every column and every row of the 8 x 8 grid.
  std::vector<int> cols, rows;
  for (const glm::dvec2& p : u) {
    cols.push_back(static_cast<int>(p.x * 8));
    rows.push_back(static_cast<int>(p.y * 8));
  }
  std::sort(cols.begin(), cols.end());
  std::sort(rows.begin(), rows.end());
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(cols[i], i);
    EXPECT_EQ(rows[i], i);
  }
  // Centre: inside the disk of radius 1/2, and, since a_i is stratified and r is
  // increasing in a, exactly half of them inside the truncated distribution's
  // median radius r_m = sigma sqrt(-2 ln(1 - (1 - exp(-1 / (8 sigma^2))) / 2)).
  s.kind = JitterKind::Centre;
  s.centreSigma = 0.25;
  const std::vector<glm::dvec2> c = jitterPositions(s, 0);
  const double rm = 0.25 * std::sqrt(-2.0 * std::log(1.0 - 0.5 * (1.0 - std::exp(-2.0))));
  int inside = 0;
  for (const glm::dvec2& p : c) {
    EXPECT_LE(glm::length(p - glm::dvec2(0.5)), 0.5 + 1e-12);
    inside += glm::length(p - glm::dvec2(0.5)) < rm;
  }
  EXPECT_EQ(inside, 4);
  // K = 1 is the light's centre; Set is the shared light-sample set.
  s.positions = 1;
  EXPECT_EQ(jitterPositions(s, 0), std::vector<glm::dvec2>{glm::dvec2(0.5)});
  s.kind = JitterKind::Set;
  s.samples.count = 16;
  s.samples.seed = 3;
  const LightSampleSet set(s.samples, 1);
  const std::vector<glm::dvec2> fromSet = jitterPositions(s, 1);
  ASSERT_EQ(fromSet.size(), 16u);
  for (int i = 0; i < 16; ++i) EXPECT_EQ(fromSet[i], glm::dvec2(set.uv()[i]));
}

// ---- Cost model and scheduler ------------------------------------------------------------

ScheduleItem item(double priority, std::size_t receiver, PixelRect bounds = {0, 0, 10, 10}) {
  ScheduleItem it;
  it.priority = priority;
  it.receiver = receiver;
  it.occluderVertices = 24;
  it.hullVertices = 6;
  it.bounds = bounds;
  it.detailedBounds = bounds;
  return it;
}

TEST(ProjectionScheduler, FeaturesCountPassesWindowsAndTrianglesOfAPlan) {
  // Two shadows on receiver 0 (correct, vague) share one hard pass whose window is
  // the union of their bounds; a detailed shadow on receiver 1 takes K = 4 passes.
  const std::vector<ScheduleItem> items = {item(1, 0, {0, 0, 10, 10}), item(1, 0, {5, 0, 20, 4}),
                                           item(1, 1, {0, 0, 8, 8})};
  const std::vector<ShadowTier> tiers = {ShadowTier::Correct, ShadowTier::Vague, ShadowTier::Detailed};
  PlanSettings s{100, 50, 1, 4, true, 4};
  const CostFeatures f = planFeatures(items, tiers, s);
  EXPECT_EQ(f.shadows, 3);
  EXPECT_EQ(f.projectedVertices, 24 + 24 + 24 * 5);
  EXPECT_EQ(f.passes, 1 + 4);
  EXPECT_EQ(f.passPixels, 20 * 10 + 4 * 64);
  EXPECT_EQ(f.passTriangles, (6 - 2) + (4 - 2) + 4 * (6 - 2));
  EXPECT_EQ(f.accumulatedPixels, 4 * 64);
  EXPECT_EQ(f.shadowPixels, 100 * 50);
  s.clip = false;  // unscissored: the detailed passes and the accumulation cover the image
  const CostFeatures u = planFeatures(items, tiers, s);
  EXPECT_EQ(u.passPixels, 20 * 10 + 4 * 5000);
  EXPECT_EQ(u.accumulatedPixels, 4 * 5000);
}

TEST(ProjectionScheduler, HandComputedAssignmentUnderABudget) {
  // Cost: 1 ms per pass, nothing else. Each shadow on its own receiver: correct or
  // vague costs 1 pass, detailed K = 4 passes.
  CostModel m;
  m.perPass = 1.0;
  const PlanSettings s{100, 100, 1, 4, true, 4};
  const std::vector<ScheduleItem> items = {item(0.5, 0), item(2.0, 1), item(1.0, 2)};
  // Budget 6: the top shadow (index 1) gets detailed (4); the next (index 2) cannot
  // (8 > 6) and gets correct (5); the last gets correct (6).
  EXPECT_EQ(scheduleTiers(items, s, m, 6.0),
            (std::vector<ShadowTier>{ShadowTier::Correct, ShadowTier::Detailed, ShadowTier::Correct}));
  // Budget 5: the last shadow fits no tier (6 > 5) and is dropped.
  EXPECT_EQ(scheduleTiers(items, s, m, 5.0),
            (std::vector<ShadowTier>{ShadowTier::None, ShadowTier::Detailed, ShadowTier::Correct}));
  // Budget 3: detailed does not fit even alone, so everything is correct.
  EXPECT_EQ(scheduleTiers(items, s, m, 3.0),
            (std::vector<ShadowTier>{ShadowTier::Correct, ShadowTier::Correct, ShadowTier::Correct}));
  // A shadow whose penumbra is too narrow is never detailed.
  std::vector<ScheduleItem> narrow = items;
  narrow[1].detailedAllowed = false;
  EXPECT_EQ(scheduleTiers(narrow, s, m, 100.0)[1], ShadowTier::Correct);
  // A base cost above the budget drops everything.
  m.perShadow = 10.0;
  EXPECT_EQ(scheduleTiers(items, s, m, 5.0), std::vector<ShadowTier>(3, ShadowTier::None));
}

TEST(ProjectionScheduler, NeverExceedsTheBudgetAndTheTopShadowGetsTheBestTierThatFits) {
  // Pseudo-random plans with every cost term in play.
  CostModel m{0.05, 0.01, 1e-4, 0.04, 2e-6, 1e-4, 0.05, 3e-6, 2e-6};
  const PlanSettings s{320, 240, 2, 8, true, 4};
  std::uint64_t h = 12345;
  auto next = [&] {
    h = h * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(h >> 11) / 9007199254740992.0;
  };
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<ScheduleItem> items;
    const int n = 1 + static_cast<int>(next() * 12);
    for (int i = 0; i < n; ++i) {
      const int x0 = static_cast<int>(next() * 300), y0 = static_cast<int>(next() * 220);
      ScheduleItem it = item(next() * 5.0, static_cast<std::size_t>(next() * 2),
                             {x0, y0, x0 + 1 + static_cast<int>(next() * 100), y0 + 1 + static_cast<int>(next() * 80)});
      it.light = static_cast<std::size_t>(next() * 2);
      it.occluderVertices = 8 + static_cast<int>(next() * 2000);
      it.detailedBounds = {std::max(0, it.bounds.x0 - 5), std::max(0, it.bounds.y0 - 5), it.bounds.x1 + 5,
                           it.bounds.y1 + 5};
      it.detailedAllowed = next() > 0.2;
      items.push_back(it);
    }
    const std::vector<ShadowTier> none(items.size(), ShadowTier::None);
    const double base = m.totalMs(planFeatures(items, none, s));
    const double budget = base + next() * 8.0;
    const std::vector<ShadowTier> tiers = scheduleTiers(items, s, m, budget);
    EXPECT_LE(m.totalMs(planFeatures(items, tiers, s)), budget) << "trial " << trial;
    // The highest-priority shadow (first in index order among equals) gets the first
    // of detailed, correct, vague that fits on its own.
    std::size_t top = 0;
    for (std::size_t i = 1; i < items.size(); ++i)
      if (items[i].priority > items[top].priority) top = i;
    ShadowTier best = ShadowTier::None;
    for (const ShadowTier t : {ShadowTier::Detailed, ShadowTier::Correct, ShadowTier::Vague}) {
      if (t == ShadowTier::Detailed && !items[top].detailedAllowed) continue;
      std::vector<ShadowTier> only = none;
      only[top] = t;
      if (m.totalMs(planFeatures(items, only, s)) <= budget) {
        best = t;
        break;
      }
    }
    EXPECT_EQ(tiers[top], best) << "trial " << trial;
  }
}

TEST(ProjectionScheduler, PriorityIsTheWeightedSumOfTheTerms) {
  const PriorityTerms t{0.5, 1.0, 0.25, 0.1, 0.2};
  EXPECT_DOUBLE_EQ(priorityScore(t, PriorityWeights{}), 0.5 + 1.0 + 0.25 + 0.1 + 0.2);
  EXPECT_DOUBLE_EQ(priorityScore(t, PriorityWeights{2, 0, 0, 0, 10}), 1.0 + 2.0);
}

// ---- The algorithms ---------------------------------------------------------------------

struct Frame {
  LargeVector<float> vis;
  LargeVector<ViewSample> samples;
  RasterView camera;
  nlohmann::json report;
  int width = 0, height = 0;
};

Frame renderFrame(const Scene& scene, const std::string& algo, std::vector<std::pair<std::string, std::string>> params,
                  int frame = 0, int tile = 32, int threads = 2) {
  ConfiguredAlgorithm a = makeAlgorithm(algo, params);
  FrameRenderer r(test::tiledOptions(tile, threads));
  const FrameOutput& f = r.render(scene, frame, *a.algorithm);
  return {f.lights[0].visibility, f.view.samples, f.camera, f.algorithmReport, f.view.width, f.view.height};
}

/// A box occluder (its world bounds) floating over a receiver plane at y = 0.
const glm::dvec3 kBoxMin(-0.4, 0.9, -0.3), kBoxMax(0.3, 1.3, 0.5);

std::string boxSceneJson(const std::string& light) {
  return R"({
  "camera": {"position": [0.5, 4.5, 4.0], "look_at": [0, 0, 0], "fov_y_deg": 45, "resolution": [240, 180]},
  "objects": [{"name": "ground", "primitive": "plane", "size": [8, 8], "receiver": true},
              {"name": "box", "primitive": "box", "size": [0.7, 0.4, 0.8], "transform": {"translate": [-0.05, 1.1, 0.1]}}],
  "lights": [)" + light + "]}";
}
const char* kPointLight = R"({"name": "spot", "type": "spot", "fov_deg": 100, "position": [0.6, 3.5, 0.4], "look_at": [0, 0, 0], "map": {"resolution": 512}})";
const char* kRectLight = R"({"name": "key", "type": "rect", "size": [0.9, 0.7], "position": [0.6, 3.5, 0.4], "normal": [0, -1, 0], "up": [0, 0, -1]})";

/// Slab test: does the segment p -> q cross the box?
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

/// Is the ground point seen through pixel (x, y) shadowed from `light`? The camera
/// ray through the pixel centre meets y = 0 (independently of the view samples).
bool analyticShadow(const RasterView& cam, double x, double y, const glm::dvec3& light) {
  const Ray r = cam.ray(x, y);
  const glm::dvec3 p = r.origin + r.dir * (-r.origin.y / r.dir.y);
  return segmentHitsBox(p, light);
}

/// An edge pixel for `light`: the analytic answer differs somewhere within `radius`
/// pixels of its centre (sampled on a 5 x 5 grid).
bool edgePixel(const RasterView& cam, int x, int y, const glm::dvec3& light, double radius) {
  const bool c = analyticShadow(cam, x + 0.5, y + 0.5, light);
  for (int j = -2; j <= 2; ++j)
    for (int i = -2; i <= 2; ++i)
      if (analyticShadow(cam, x + 0.5 + radius * i / 2.0, y + 0.5 + radius * j / 2.0, light) != c) return true;
  return false;
}

bool onGround(const ViewSample& s) { return s.covered() && s.objectId == 0; }

TEST(ProjectionShadows, CorrectWithAPointLightMatchesHardAndTheOneRayReferenceOnTheReceiver) {
  const Scene scene = parseScene(boxSceneJson(kPointLight), "point.json");
  const glm::dvec3 light(0.6, 3.5, 0.4);
  const Frame correct = renderFrame(scene, "correct", {});
  const Frame ref = renderFrame(scene, "reference", {{"samples", "1"}});
  const Frame hard = renderFrame(scene, "hard", {});
  int shadowed = 0, lit = 0, refEdge = 0, hardEdge = 0;
  for (int y = 0; y < correct.height; ++y)
    for (int x = 0; x < correct.width; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * correct.width + x;
      if (!onGround(correct.samples[p])) {
        // Not a receiver: projection shadows cast nothing there.
        EXPECT_EQ(correct.vis[p], 1.0f) << x << "," << y;
        continue;
      }
      ASSERT_TRUE(correct.vis[p] == 0.0f || correct.vis[p] == 1.0f);
      const bool c = correct.vis[p] == 0.0f;
      (c ? shadowed : lit)++;
      // Against the independent ray test: equal except within the rasterizer's
      // snapping of an edge (well inside one pixel).
      if (c != analyticShadow(correct.camera, x + 0.5, y + 0.5, light)) {
        EXPECT_TRUE(edgePixel(correct.camera, x, y, light, 0.05)) << "correct vs analytic at " << x << "," << y;
      }
      if (c != (ref.vis[p] < 0.5f)) {
        ++refEdge;
        EXPECT_TRUE(edgePixel(correct.camera, x, y, light, 0.05)) << "correct vs reference at " << x << "," << y;
      }
      // Against the shadow map: equal except in hard's texel band, about 1.5 texels of
      // the 512^2 map at the receiver, which is under 1.5 pixels here.
      if (c != (hard.vis[p] < 0.5f)) {
        ++hardEdge;
        EXPECT_TRUE(edgePixel(correct.camera, x, y, light, 1.5)) << "correct vs hard at " << x << "," << y;
      }
    }
  EXPECT_GT(shadowed, 800);
  EXPECT_GT(lit, 20000);
  EXPECT_LE(refEdge, 5);
  EXPECT_LE(hardEdge, shadowed / 10);
}

TEST(ProjectionShadows, DetailedWithTheSharedSampleSetEqualsTheReferenceWithTheSameSamples) {
  // A convex occluder over a plane: the shadow from each light sample is exactly the
  // hull of the projected box, so the accumulation of K = N hard shadows and the
  // reference's N rays compute the same average, pixel by pixel, except where a
  // sample's hull edge passes through a pixel centre (to rounding).
  const Scene scene = parseScene(boxSceneJson(kRectLight), "rect.json");
  const std::vector<std::pair<std::string, std::string>> set = {{"samples", "16"}, {"pattern", "jittered"},
                                                                 {"seed", "5"}};
  std::vector<std::pair<std::string, std::string>> detailedParams = set;
  detailedParams.emplace_back("jitter", "set");
  const Frame det = renderFrame(scene, "detailed", detailedParams);
  const Frame ref = renderFrame(scene, "reference", set);
  LightSampleSettings ls;
  ls.count = 16;
  ls.seed = 5;
  const std::vector<glm::vec3> samples = LightSampleSet(ls, 0).worldPositions(scene.lights[0].emitter());
  int penumbra = 0, differ = 0;
  for (int y = 0; y < det.height; ++y)
    for (int x = 0; x < det.width; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * det.width + x;
      if (!onGround(det.samples[p])) continue;
      penumbra += det.vis[p] > 0.0f && det.vis[p] < 1.0f;
      if (det.vis[p] == ref.vis[p]) continue;
      ++differ;
      // Every sample on which they can disagree is one whose shadow edge is at this pixel.
      const int delta = static_cast<int>(std::lround(std::abs(det.vis[p] - ref.vis[p]) * 16.0f));
      int edges = 0;
      for (const glm::vec3& s : samples) edges += edgePixel(det.camera, x, y, glm::dvec3(s), 0.05);
      EXPECT_GE(edges, delta) << "pixel " << x << "," << y << " differs by " << delta << " samples";
    }
  EXPECT_GT(penumbra, 500);
  EXPECT_LE(differ, penumbra / 100);
}

TEST(ProjectionShadows, ScissoringAndThreadsAndTilesNeverChangeTheResult) {
  const Scene scene = parseScene(boxSceneJson(kRectLight), "rect.json");
  const LargeVector<float> clipped = renderFrame(scene, "detailed", {}).vis;
  EXPECT_EQ(renderFrame(scene, "detailed", {{"clip", "false"}}).vis, clipped);
  for (int tile : {4, 256})
    for (int threads : {1, 3}) EXPECT_EQ(renderFrame(scene, "detailed", {}, 0, tile, threads).vis, clipped);
  // Heuristic with room for everything is the detailed tier.
  EXPECT_EQ(renderFrame(scene, "heuristic", {{"budget_ms", "1000"}}).vis, clipped);
  // With no budget every shadow is dropped: the receiver is lit.
  const Frame none = renderFrame(scene, "heuristic", {{"budget_ms", "0"}});
  EXPECT_EQ(none.report["tiers"]["none"], 1);
  for (std::size_t p = 0; p < none.vis.size(); ++p) EXPECT_EQ(none.vis[p], 1.0f);
}

TEST(ProjectionShadows, HeuristicUnderATightBudgetMixesTiersKeepsItsModelAndIsDeterministic) {
  // RTShadow's timing scene with 6 cubes at 320 x 240, with a budget halfway between
  // the model's all-correct and all-detailed plans.
  Scene scene = loadScene(test::builtinScene("rtshadow_6"));
  scene.camera.width = 320;
  scene.camera.height = 240;
  const double correctMs = renderFrame(scene, "correct", {}).report["predicted_ms"]["total"].get<double>();
  const double detailedMs = renderFrame(scene, "detailed", {}).report["predicted_ms"]["total"].get<double>();
  ASSERT_LT(correctMs, detailedMs);
  const std::string budget = std::to_string(0.5 * (correctMs + detailedMs));
  const Frame h = renderFrame(scene, "heuristic", {{"budget_ms", budget}});
  EXPECT_GT(h.report["tiers"]["detailed"].get<int>(), 0);
  EXPECT_GT(h.report["tiers"]["correct"].get<int>() + h.report["tiers"]["vague"].get<int>(), 0);
  EXPECT_LE(h.report["scheduled_ms"]["total"].get<double>(), std::stod(budget));
  // The highest-priority shadow is detailed (it fits on its own).
  double top = -1.0;
  std::string topTier;
  for (const nlohmann::json& e : h.report["shadows"])
    if (e["priority"].get<double>() > top) {
      top = e["priority"].get<double>();
      topTier = e["tier"];
    }
  EXPECT_EQ(topTier, "detailed");
  for (int tile : {4, 256})
    for (int threads : {1, 3}) {
      const Frame again = renderFrame(scene, "heuristic", {{"budget_ms", budget}}, 0, tile, threads);
      EXPECT_EQ(again.vis, h.vis) << "tile " << tile << " threads " << threads;
      EXPECT_EQ(again.report["shadows"], h.report["shadows"]);
    }
}

TEST(ProjectionShadows, VagueQuadOfAFlatRectangularPlateIsItsCorrectShadow) {
  // A horizontal plate under a point light projects to a rectangle (scaled by
  // h_L / (h_L - h)), whose vague quad is the rectangle itself.
  const Scene scene = parseScene(R"({
    "camera": {"position": [0.5, 4.5, 4.0], "look_at": [0, 0, 0], "fov_y_deg": 45, "resolution": [160, 120]},
    "objects": [{"name": "ground", "primitive": "plane", "size": [8, 8], "receiver": true},
                {"name": "plate", "primitive": "plane", "size": [0.9, 0.5], "transform": {"translate": [0.2, 1.0, 0], "rotate_deg": [0, 25, 0]}}],
    "lights": [{"name": "spot", "type": "spot", "fov_deg": 90, "position": [0, 3, 0], "look_at": [0, 0, 0]}]})",
                                 "plate.json");
  const Frame correct = renderFrame(scene, "correct", {});
  const Frame vague = renderFrame(scene, "vague", {});
  int shadowed = 0;
  for (std::size_t p = 0; p < correct.vis.size(); ++p) {
    EXPECT_EQ(vague.vis[p], correct.vis[p]) << p;  // the fit is exact to ~1e-15, far below the 1/256-pixel snap
    shadowed += correct.vis[p] == 0.0f && onGround(correct.samples[p]);
  }
  EXPECT_GT(shadowed, 100);
  // Vertices are float world positions: relative rounding of about 1e-7.
  EXPECT_NEAR(vague.report["shadows"][0]["area"].get<double>(), 0.9 * 0.5 * 1.5 * 1.5, 1e-6);
}

TEST(ProjectionShadows, ShadowEntityReportsAreaCentroidBoundsAndVelocity) {
  // A 0.8 x 0.8 plate at height 1 under a point light at height 4 straight above the
  // origin: its shadow is the plate scaled by 4/3 about the light's foot, area
  // (0.8 * 4/3)^2. The plate moves by 0.3 along x per frame, so the shadow's
  // centroid moves from (0.4, 0, 0) to (0.8, 0, 0).
  const Scene scene = parseScene(R"({
    "camera": {"position": [0, 5, 5], "look_at": [0, 0, 0], "fov_y_deg": 50, "resolution": [200, 150]},
    "objects": [{"name": "ground", "primitive": "plane", "size": [10, 10], "receiver": true},
                {"name": "plate", "primitive": "plane", "size": [0.8, 0.8], "transform": {"translate": [0, 1, 0]}}],
    "lights": [{"name": "spot", "type": "spot", "fov_deg": 120, "position": [0, 4, 0], "look_at": [0, 0, 0]}],
    "animation": {"frames": 3, "tracks": [{"target": "object:plate",
      "keys": [{"frame": 0, "translate": [0, 1, 0]}, {"frame": 2, "translate": [0.6, 1, 0]}]}]}})",
                                 "moving.json");
  const Frame f = renderFrame(scene, "correct", {}, 2);
  const nlohmann::json& s = f.report["shadows"].at(0);
  EXPECT_EQ(s["occluder"], "plate");
  EXPECT_EQ(s["receiver"], "ground");
  EXPECT_EQ(s["tier"], "correct");
  EXPECT_NEAR(s["area"].get<double>(), std::pow(0.8 * 4.0 / 3.0, 2.0), 1e-6);  // float vertices
  EXPECT_NEAR(s["centroid"][0].get<double>(), 0.8, 1e-6);
  EXPECT_NEAR(s["centroid"][2].get<double>(), 0.0, 1e-6);
  const glm::dvec3 now = f.camera.project({0.8, 0, 0}), before = f.camera.project({0.4, 0, 0});
  EXPECT_NEAR(s["velocity_px"][0].get<double>(), now.x - before.x, 1e-4);
  EXPECT_NEAR(s["velocity_px"][1].get<double>(), now.y - before.y, 1e-4);
  EXPECT_TRUE(s["has_previous_frame"].get<bool>());
  // Penumbra estimate: a point light has none; the occluder is a quarter of the way up.
  EXPECT_EQ(s["penumbra_width"].get<double>(), 0.0);
  EXPECT_NEAR(s["terms"]["occluder_ratio"].get<double>(), 0.25, 1e-6);
  // Every shadowed pixel lies inside the reported screen bounds.
  const nlohmann::json& b = s["screen_bounds"];
  for (int y = 0; y < f.height; ++y)
    for (int x = 0; x < f.width; ++x)
      if (f.vis[static_cast<std::size_t>(y) * f.width + x] == 0.0f) {
        EXPECT_GE(x, b[0].get<int>());
        EXPECT_GE(y, b[1].get<int>());
        EXPECT_LT(x, b[2].get<int>());
        EXPECT_LT(y, b[3].get<int>());
      }
  // Frame 0 has no previous frame.
  const Frame first = renderFrame(scene, "correct", {}, 0);
  EXPECT_FALSE(first.report["shadows"][0]["has_previous_frame"].get<bool>());
  EXPECT_EQ(first.report["shadows"][0]["speed_px"].get<double>(), 0.0);
}

TEST(ProjectionShadows, RotateIsRejectedAndAReceiverCastsNoShadow) {
  try {
    (void)makeAlgorithm("detailed", {{"rotate", "true"}});
    ADD_FAILURE() << "rotate=true accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.kind(), InputError::Kind::Parameter);
    EXPECT_EQ(e.key(), "rotate");
  }
  // Two receivers: a floor and a raised platform, both marked; neither shadows the other.
  const Scene scene = parseScene(R"({
    "camera": {"position": [0, 5, 5], "look_at": [0, 0, 0], "resolution": [64, 48]},
    "objects": [{"name": "ground", "primitive": "plane", "size": [10, 10], "receiver": true},
                {"name": "platform", "primitive": "plane", "size": [1, 1], "receiver": true, "transform": {"translate": [0, 1, 0]}}],
    "lights": [{"name": "spot", "type": "spot", "fov_deg": 120, "position": [0, 4, 0], "look_at": [0, 0, 0]}]})",
                                 "two.json");
  const Frame f = renderFrame(scene, "correct", {});
  for (float v : f.vis) EXPECT_EQ(v, 1.0f);
  EXPECT_EQ(f.report["shadows"].size(), 0u);
}

}  // namespace
}  // namespace penumbra
