// Planning light views: z-partitioning (cascade splits), and the warped maps of
// directional lights (LiSPSM, PSM). Pure functions of their inputs, shared by the
// `cascades`, `lispsm`, `psm` and `adaptive` algorithms and tested on their own
// (tests/shadows/light_views_test.cpp). Survey: §2.3 of
// ../shared/papers/shadow-rendering-techniques-for-mobile-devices.txt.
//
// Conventions (raster/view.h)
//  * A directional light travels along F = light.basis().forward; the sun is towards
//    -F. Its maps' lateral coordinates are (s, u) = (R . p, W . p) for two unit axes
//    perpendicular to F, and its depth is f = F . p.
//  * Every map of a directional light here is a projective map of the lateral plane
//    (x, y, w rows independent of f: a texel is a line parallel to F, however the map
//    is warped) plus one depth row shared by all of them,
//        z = kappa (f_far - f),   d = z / w in [0, 1],
//    where [f_near, f_far] runs from the scene's nearest point towards the sun to the
//    farthest receiver, and kappa makes d = 1 at the nearest point and smallest w.
//    Departure from PSM and LiSPSM as published: their depth is the warped
//    post-perspective depth; ours is the light-space depth itself (linear along every
//    texel's line), which keeps depth precision uniform and never reorders depths
//    along a light ray, whatever the warp. The lateral warp, which decides aliasing,
//    is theirs.
//  * Receivers ("focus"): world positions of covered view samples. Maps are fitted to
//    their exact bounds (the study's Figure 16: bounds fitted to the actual depths) with
//    a margin of `marginTexels` texels on each side, so every focus point projects
//    inside the map.
#pragma once

#include <limits>
#include <span>
#include <vector>

#include "penumbra/raster/view.h"
#include "penumbra/raster/view_samples.h"

namespace penumbra {

/// The covered view samples' nearest and farthest camera view depths (the fitted
/// depth bounds of the study's Figure 16). False if no pixel is covered.
bool viewDepthRange(const ViewSampleBuffer& view, double& zNear, double& zFar);

// ---- z-partitioning -----------------------------------------------------------------

enum class SplitScheme { Uniform, Logarithmic, Practical };

/// The count + 1 split depths near = z_0 < z_1 < ... < z_count = far of the view
/// depth range (Lloyd et al. 2006 and Lauritzen et al. 2011 for the logarithmic
/// scheme; Zhang et al. 2006, "parallel-split shadow maps", for the practical one):
///   uniform      z_i = near + (far - near) i / count
///   logarithmic  z_i = near (far / near)^(i / count)
///   practical    z_i = lambda log_i + (1 - lambda) uniform_i
/// z_0 and z_count are exactly near and far. Requires 0 < near < far, count >= 1.
std::vector<double> cascadeSplits(double zNear, double zFar, int count, SplitScheme scheme, double lambda);

/// Which cascade holds view depth z: the i with z_i <= z < z_{i+1} (the last also holds
/// z = far; depths outside [near, far] go to the first or last).
int cascadeOf(std::span<const double> splits, double z);

/// The blend band at the far end of cascade i (i + 1 < count): depths in
/// [z_{i+1} - blend (z_{i+1} - z_i), z_{i+1}) are blended linearly into cascade i + 1,
/// with weight t from 0 at the band's start to 1 at z_{i+1}. Returns t, or 0 outside
/// the band (and for the last cascade).
double cascadeBlendWeight(std::span<const double> splits, int i, double z, double blend);

// ---- warping (directional lights) ---------------------------------------------------

/// LiSPSM's optimal warping parameter (Wimmer, Scherzer & Purgathofer, "Light Space
/// Perspective Shadow Maps", EGSR 2004):
///     n_opt = (z_n + sqrt(z_n z_f)) / sin(gamma),
/// z_n and z_f the near and far depths of the view, gamma the angle between the view
/// and light directions. The study's equation (1), n_opt = z_n + sqrt(z_f z_n), is the
/// case gamma = 90 degrees.
double lispsmNopt(double zNear, double zFar, double sinGamma);

/// What a warped view planner decided, for the algorithms' counters and the tests.
struct WarpInfo {
  bool warped = false;     // false: the uniform map was used (LiSPSM with gamma ~ 0, PSM fallback)
  double sinGamma = 0.0;   // sine of the angle between view and light directions
  double n = std::numeric_limits<double>::infinity();  // LiSPSM: distance of the projection centre to the near plane
  double nOpt = std::numeric_limits<double>::infinity();  // LiSPSM: lispsmNopt for the view's depth range
  double moveBack = 0.0;   // PSM: how far the virtual camera was moved back (scene units)
  double pssLightW = 0.0;  // PSM: w of the light in the camera's post-perspective space (> 0: in front)
  bool fallback = false;   // PSM: the light lies among the receivers in post-perspective space
};

/// The depth interval of a directional light's maps for `focus`: from the scene's
/// nearest point towards the sun to the farthest focus point, widened by 1e-3 scene
/// diameters on each side (f = F . p).
struct LightDepthSpan {
  double fNear = 0.0, fFar = 1.0;
};
LightDepthSpan directionalDepthSpan(const Light& light, const WorldGeometry& world, std::span<const glm::dvec3> focus);

/// The LiSPSM frame of a directional light for `camera`: forward F (the light's
/// travel), up W = the view direction projected perpendicular to F (LiSPSM's warp
/// axis), right = F x W. Returns false (and the light's own basis) when the view is
/// (nearly) parallel to the light, sin(gamma) < 1e-3: then there is no warp axis.
bool lispsmBasis(const Light& light, const RasterView& camera, Basis& basis, double& sinGamma);

/// LiSPSM map of a directional light: the perspective warp P whose centre lies n
/// before the focus' near side along W, level with the camera's eye along R, and whose
/// far plane is the focus' far side; then an orthographic map along F fitted to the
/// focus in P's post-perspective space. `n` <= 0 means n_opt for [zNear, zFar] (the
/// focus' camera depth range). As n grows the map tends to the uniform map with the
/// same frame (uniformViewInFrame). Falls back to that uniform map when
/// lispsmBasis finds no warp axis.
RasterView lispsmView(const Light& light, const WorldGeometry& world, const RasterView& camera,
                      std::span<const glm::dvec3> focus, double zNear, double zFar, double n, int width, int height,
                      double marginTexels, WarpInfo* info = nullptr);

/// The uniform (orthographic) map of a directional light with the given frame
/// (basis.forward must be the light's travel direction), fitted like
/// makeDirectionalView.
RasterView uniformViewInFrame(const Light& light, const Basis& basis, const WorldGeometry& world,
                              std::span<const glm::dvec3> focus, int width, int height, double marginTexels);

/// PSM map of a directional light (Stamminger & Drettakis, "Perspective Shadow Maps",
/// SIGGRAPH 2002): the map is rendered in the post-perspective space (PPS) of a
/// virtual camera, where the sun becomes a point (or, when it is perpendicular to the
/// view, stays a direction); its image is the perspective from that point onto the
/// plane perpendicular to the direction from it to the centre of the receivers' PPS
/// bounding box, fitted to the receivers. With `moveBack` the virtual camera is moved
/// back along the view axis until every point of the receivers' extrusion towards the
/// sun (to the scene's bounds) is at least zNear in front of it, the paper's fix for
/// casters behind the camera. (With our depth row, texels are light lines and casters
/// behind the camera are never lost; moving back changes the warp: it weakens it.)
/// When the sun lies among the receivers in PPS (the light faces the camera and its
/// PPS image falls inside the receivers' hull) no single perspective holds them all:
/// the uniform map is returned and info->fallback is set.
RasterView psmView(const Light& light, const WorldGeometry& world, const RasterView& camera,
                   std::span<const glm::dvec3> focus, double zNear, double zFar, bool moveBack, int width, int height,
                   double marginTexels, WarpInfo* info = nullptr);

/// A crop of a (perspective, orthographic or General) base view fitted to the focus
/// points' projections, with a margin, clamped to the base image, at width x height.
/// Points outside the base view's depth range or image are ignored. Returns false if
/// no focus point lies in the base view.
bool cropToFocus(const RasterView& base, std::span<const glm::dvec3> focus, int width, int height, double marginTexels,
                 RasterView& out);

}  // namespace penumbra
