// Projection shadows as objects, after RTShadow (../shared/papers/
// heuristical-real-time-shadows.txt, "Heuristical Real-time Shadows").
//
// A shadow is an entity of the scene (§2.1, §4.1): for each (occluder object,
// light, receiver plane) the occluder's vertices are projected onto the plane with
// the planar projection matrix (Blinn 1988), and the convex hull of the projected
// points is the shadow's outline. Three tiers draw it (§3.1-3.3, §4.2-4.4):
//   vague     a quad (§4.2) or an ellipse (§3.3) with the hull's area, centroid and
//             principal axes (its second moments);
//   correct   the hull polygon, drawn hard;
//   detailed  K hard projections from K positions on the light, accumulated
//             (jittering, §4.4.3), optionally scissored to the shadow's screen
//             bounds (§4.4.1, the paper's 5.8x);
// and `heuristic` chooses a tier per shadow by a priority score of the five factors
// of §3.5 under a frame budget, with a deterministic cost model (below).
//
// Conventions
//  * Receivers are planes: the plane, quad and box-face primitives marked
//    `receiver` in the scene file (scenes/scene.h, ReceiverPlane). A receiver
//    object casts no projection shadow (the paper's floor), and projection shadows
//    fall on nothing else: every pixel that is not on a receiver has V = 1, as in
//    the paper. A receiver pixel whose geometric normal faces away from the light's
//    centre has V = 0 (the convention of every map-based algorithm).
//  * Plane coordinates: a receiver's PlaneFrame has its origin on the plane, a unit
//    normal towards the light, and in-plane axes e1, e2 with e1 x e2 = normal;
//    polygons are counter-clockwise in (e1, e2) coordinates, in scene units.
//  * Heights are signed distances along the normal: the light's centre at h_L > 0,
//    a vertex at h. A vertex projects when h < h_L (strictly below the light).
//  * Screen coordinates and bounds are the camera's (raster/view.h): pixels, y down,
//    bounds as half-open PixelRects clipped to the image.
//
// Limits (docs/algorithms.md): a concave occluder's shadow is its convex hull
// (holes and notches are filled); an occluder shadows only receivers, never itself
// or other occluders; an occluder reaching to or above the light's height over a
// receiver casts no shadow on it (its projection is unbounded); the light's extent
// only enters through the jitter positions of the detailed tier.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/core/sampling.h"
#include "penumbra/raster/rasterizer.h"
#include "penumbra/shadows/algorithm.h"
#include "penumbra/shadows/projection_cost_model.h"

namespace penumbra {

// ---- Geometry kernels ---------------------------------------------------------------

/// A receiver plane with 2-D coordinates (see the conventions above).
struct PlaneFrame {
  glm::dvec3 origin{0.0}, normal{0.0, 1.0, 0.0}, e1{1.0, 0.0, 0.0}, e2{0.0, 0.0, -1.0};

  [[nodiscard]] glm::dvec2 toPlane(const glm::dvec3& ws) const {
    const glm::dvec3 d = ws - origin;
    return {glm::dot(d, e1), glm::dot(d, e2)};
  }
  [[nodiscard]] glm::dvec3 toWorld(const glm::dvec2& uv) const { return origin + e1 * uv.x + e2 * uv.y; }
  [[nodiscard]] double height(const glm::dvec3& ws) const { return glm::dot(ws - origin, normal); }
  /// The plane equation (a, b, c, d): a x + b y + c z + d = 0, (a, b, c) = normal.
  [[nodiscard]] glm::dvec4 equation() const { return {normal, -glm::dot(normal, origin)}; }
};

/// The frame of the plane through `point` with normal +-`normal`, the sign chosen so
/// that `towards` is on the positive side (or kept when `towards` is on the plane).
PlaneFrame makePlaneFrame(const glm::dvec3& point, const glm::dvec3& normal, const glm::dvec3& towards);

/// Blinn's planar projection ("Me and my (fake) shadow", IEEE CG&A 1988), the matrix
/// of §2.1: for the plane P = (a, b, c, d) and the homogeneous light position L,
///     M = (P . L) I - L P^T,
/// so that M p lies on the plane and on the line through p and L (a point light for
/// L.w = 1, a directional light for L.w = 0). Column-major (glm).
glm::dmat4 planarProjectionMatrix(const glm::dvec4& plane, const glm::dvec4& light);

/// Projects world points from the point light `wsLight` onto `plane` with
/// planarProjectionMatrix, in plane coordinates. Returns false (and leaves `out`
/// partly written) when some point is not strictly below the light (h >= h_L), whose
/// projection would be at infinity or behind the light.
bool projectToPlane(std::span<const glm::vec3> wsPoints, const PlaneFrame& plane, const glm::dvec3& wsLight,
                    std::vector<glm::dvec2>& out);

/// Convex hull with Boost.Geometry (Andrew's monotone chain): counter-clockwise,
/// without the closing repeat and without collinear points. Fewer than three points,
/// or all collinear, give a degenerate hull (zero area). With `prefilter` (the
/// default) the points strictly inside the polygon of the support points of eight
/// directions are dropped first (Akl & Toussaint 1978), which changes nothing but
/// the time: §5.2.3 found the hull to be correct shadows' bottleneck.
std::vector<glm::dvec2> convexHull(std::span<const glm::dvec2> points, bool prefilter = true);

/// Area, centroid and the centred second moments (covariance) of a simple polygon,
/// counter-clockwise (area > 0). Area and centroid come from Boost.Geometry.
struct PolygonMoments {
  double area = 0.0;
  glm::dvec2 centroid{0.0};
  double cxx = 0.0, cyy = 0.0, cxy = 0.0;  // (1/area) * integral of (x - cx)^2, (y - cy)^2, (x - cx)(y - cy)
};
PolygonMoments polygonMoments(std::span<const glm::dvec2> polygon);

enum class VagueShape { Quad, Ellipse };

/// The vague tier's shape (§3.3, §4.2): a rectangle (quad) or an inscribed regular
/// `segments`-gon of an ellipse, centred at the hull's centroid, with its axes along
/// the hull's principal axes, its aspect ratio sqrt(lambda1 / lambda2) from the
/// eigenvalues of the hull's covariance, and exactly the hull's area. For a
/// rectangular hull the quad is the rectangle itself. Counter-clockwise.
std::vector<glm::dvec2> fitVagueShape(std::span<const glm::dvec2> hull, VagueShape shape, int segments);

// ---- Jitter positions (§4.4.3) ------------------------------------------------------

enum class JitterKind {
  Centre,   // §4.4.3: "a uniform or normalised distribution, clustering toward the centre"
  Uniform,  // stratified over the whole light (N-rooks / Latin hypercube), any K
  Set,      // the shared LightSampleSet (core/sampling.h), as the reference traces
};

struct JitterSettings {
  JitterKind kind = JitterKind::Centre;
  int positions = 8;           // K for Centre and Uniform (the paper's example: 8)
  double centreSigma = 0.25;   // Centre: standard deviation in canonical light units (light width = 1)
  LightSampleSettings samples;  // Set: N, pattern and seed (rotatePerPixel must be false)
  std::uint64_t seed = 0;       // Centre and Uniform (combined with the run's seed by the caller)
};

/// The K canonical positions (u, v) in [0, 1]^2 of light `lightIndex`, mapped to the
/// light with LightSampleSet::mapToLight. K = 1 is the centre for every kind.
///  * Uniform: u_i = (i + xi_i) / K, v_i = (pi(i) + eta_i) / K for a fixed pseudo-random
///    permutation pi: one position per column and per row of a K x K grid.
///  * Centre: the same stratified (a_i, b_i) mapped to a disk of radius 1/2 about the
///    centre with a normal distribution of standard deviation sigma truncated at
///    1/2: r = sigma sqrt(-2 ln(1 - a (1 - exp(-1 / (8 sigma^2))))), phi = 2 pi b.
///  * Set: LightSampleSet(samples, lightIndex).uv(), so K = N.
/// All values are pure functions of (seed, light, index) (core/random.h).
std::vector<glm::dvec2> jitterPositions(const JitterSettings& s, std::size_t lightIndex);

// ---- Priorities (§3.5) -----------------------------------------------------------------

/// The five factors of §3.5, each a dimensionless term in [0, 1], larger = more
/// important (docs/algorithms.md):
///   distance        d_ref / (d_ref + d): d = camera eye to the shadow's centroid,
///                   d_ref = eye to the camera's look-at point (§3.5.1);
///   motion          1 / (1 + v / s): v = screen speed of the centroid in image
///                   diagonals per frame, s = motion_scale (§3.5.2);
///   periphery       1 - min(1, r): r = screen distance of the centroid from the gaze
///                   point (scenes' camera.gaze, the centre by default) in half
///                   diagonals; 0 when the centroid is behind the camera (§3.5.3);
///   light_extent    w_L / (w_L + h_L): light size (rect diagonal, disk diameter, 0
///                   for points) against its height over the receiver (§3.5.4);
///   occluder_ratio  h_o / h_L: the occluder's silhouette height over the receiver
///                   relative to the light's, 1 at the light, 0 on the plane; the
///                   penumbra width w_L h_o / (h_L - h_o) grows with it (§3.5.5).
struct PriorityTerms {
  double distance = 0.0, motion = 0.0, periphery = 0.0, lightExtent = 0.0, occluderRatio = 0.0;
};
struct PriorityWeights {
  double distance = 1.0, motion = 1.0, periphery = 1.0, lightExtent = 1.0, occluderRatio = 1.0;
};
/// The weighted sum of the terms.
double priorityScore(const PriorityTerms& t, const PriorityWeights& w);

// ---- Tiers, the cost model and the scheduler -------------------------------------------

enum class ShadowTier { None, Vague, Correct, Detailed };
const char* tierName(ShadowTier t);

/// What the scheduler knows of one shadow before drawing it.
struct ScheduleItem {
  double priority = 0.0;
  bool detailedAllowed = true;     // false when the estimated penumbra is too narrow
  std::size_t light = 0, receiver = 0;
  int occluderVertices = 0;        // projected per position
  int hullVertices = 0;            // of the centre projection
  PixelRect bounds;                // screen bounds of the hull (empty: off screen)
  PixelRect detailedBounds;        // estimated bounds of the jittered hulls
};

struct PlanSettings {
  int width = 1, height = 1;       // camera image
  int lights = 1;                  // lights of the frame (one visibility pass each)
  int positions = 8;               // K
  bool clip = true;                // scissor the detailed passes and the accumulation
  int vagueVertices = 4;           // polygon vertices of the vague shape
};

/// The counts of a tier assignment (one tier per item), as the plan would draw it:
/// per (light, receiver), one hard pass for its correct and vague shadows, windowed
/// to the union of their bounds, and K passes for its detailed shadows, windowed to
/// the union of their detailed bounds (the image when !clip), plus the accumulation.
CostFeatures planFeatures(std::span<const ScheduleItem> items, std::span<const ShadowTier> tiers,
                          const PlanSettings& s);

/// §3.5's list "prioritised in order of decreasing importance": walks the items by
/// decreasing priority (ties: lower index first) and gives each the best tier of
/// detailed (if allowed), correct, vague whose addition keeps the model's predicted
/// total within `budgetMs`; None if no tier fits. The total includes the base cost
/// every frame pays (building every shadow once, the visibility pass), so with a
/// budget below that base every shadow is None. Never reads a clock.
std::vector<ShadowTier> scheduleTiers(std::span<const ScheduleItem> items, const PlanSettings& s,
                                      const CostModel& model, double budgetMs);

// ---- The algorithms -------------------------------------------------------------------

enum class ProjectionMode { Vague, Correct, Detailed, Heuristic };

struct ProjectionShadowSettings {
  ProjectionMode mode = ProjectionMode::Correct;
  VagueShape vagueShape = VagueShape::Quad;
  int ellipseSegments = 32;
  JitterSettings jitter;
  bool clip = true;
  // heuristic only
  double budgetMs = 4.0;
  PriorityWeights weights;
  double motionScale = 0.01;    // image diagonals per frame that halve the motion term
  double minPenumbraPx = 1.0;   // detailed only for an estimated penumbra at least this wide
  CostModel costModel = kCalibratedCostModel;
};

/// The `vague`, `correct`, `detailed` and `heuristic` algorithms (one engine, the
/// tier forced or scheduled).
std::unique_ptr<ShadowAlgorithm> makeProjectionShadows(const ProjectionShadowSettings& settings);

}  // namespace penumbra
