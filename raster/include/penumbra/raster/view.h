// A camera or light view: where it is, how it projects, and the coordinate
// conventions every rasterizer product uses.
//
// Conventions
//  * View space: origin at the eye, looking along basis.forward. "View depth" (or
//    "linear depth", lsDepth for lights) is the distance from the eye plane along
//    forward, in scene units; it is > 0 in front of the view.
//  * Screen space ("ss"): continuous pixel coordinates, x to the right, y *down*,
//    origin at the top-left corner. Pixel (i, j) covers [i, i+1) x [j, j+1) and its
//    centre is (i + 0.5, j + 0.5). Row 0 is the top row. The same holds for light-map
//    texels ("texel centres at half-integers").
//  * Clip space: (x, y, z, w) with the visible volume -w <= x <= w, -w <= y <= w
//    (y up) and 0 <= z <= w. Depth d = z / w is *reversed*: 1 at the near plane and
//    decreasing with distance, so nearer means larger. Perspective views have an
//    infinite far plane, d = near / viewDepth; orthographic views use
//    d = (far - viewDepth) / (far - near).
//  * General views (ProjectionKind::General; built by algorithms, never read from a
//    scene file) are any projective map: clip = clipFromWorld * (wsPos, 1), with the
//    same clip volume and the same reversed-depth rule (d = z / w in [0, 1], larger
//    is nearer the light; the builder guarantees it). Warped maps (PSM, LiSPSM),
//    cropped perspective maps (cascades and adaptive pages of spot and area lights)
//    are General. The rasterizer treats them exactly like the others: it only reads
//    toClip, so coverage and depth stay exact and deterministic. Their linear depth
//    (viewDepth, lsDepth) is still the distance from the eye plane along
//    basis.forward, which for a warped map of a directional light is the distance
//    along the light's travel direction from a plane before every caster; it is
//    recovered per texel by unprojecting (texel centre, d) with worldFromClip.
#pragma once

#include <algorithm>
#include <span>

#include <glm/glm.hpp>

#include "penumbra/scenes/scene.h"

namespace penumbra {

struct Ray {
  glm::dvec3 origin;
  glm::dvec3 dir;  // not normalised: perspective rays have dot(dir, forward) = 1
};

struct RasterView {
  ProjectionKind kind = ProjectionKind::Perspective;
  glm::dvec3 wsEye{0.0};
  Basis basis;
  int width = 1, height = 1;    // pixels or texels
  double tanHalfX = 1.0, tanHalfY = 1.0;        // perspective: tan of the half field of view
  double halfWidth = 1.0, halfHeight = 1.0;     // orthographic: half extent, scene units
  double nearPlane = 1e-3;                      // scene units, > 0
  double farPlane = 1e3;                        // orthographic only, scene units
  glm::dmat4 clipFromWorld{1.0}, worldFromClip{1.0};  // General only: the projective map and its inverse

  [[nodiscard]] double viewDepth(const glm::dvec3& wsPos) const { return glm::dot(wsPos - wsEye, basis.forward); }
  /// Homogeneous clip coordinates (see the conventions above).
  [[nodiscard]] glm::dvec4 toClip(const glm::dvec3& wsPos) const;
  /// (ssX, ssY, viewDepth). Only meaningful for viewDepth > 0 in perspective.
  [[nodiscard]] glm::dvec3 project(const glm::dvec3& wsPos) const;
  /// View depth from reversed depth d in (0, 1] (perspective and orthographic views,
  /// where it does not depend on the screen point; see viewDepthAt).
  [[nodiscard]] double viewDepthFromD(double d) const {
    return kind == ProjectionKind::Perspective ? nearPlane / d : farPlane - d * (farPlane - nearPlane);
  }
  /// View depth of the surface rasterized at screen point (ssX, ssY) with reversed
  /// depth d in (0, 1]: viewDepthFromD(d), or for General views the unprojection.
  [[nodiscard]] double viewDepthAt(double ssX, double ssY, double d) const {
    return kind == ProjectionKind::General ? viewDepth(unproject(ssX, ssY, d)) : viewDepthFromD(d);
  }
  /// The world point at screen point (ssX, ssY) and reversed depth d in (0, 1].
  [[nodiscard]] glm::dvec3 unproject(double ssX, double ssY, double d) const;
  /// The ray through screen point (ssX, ssY): from the eye (perspective), from the
  /// eye plane (orthographic), or from its point at d = 1 (General), along the view
  /// direction; dot(dir, forward) = 1 for perspective and General views.
  [[nodiscard]] Ray ray(double ssX, double ssY) const;
  /// World-space width of one pixel at the given view depth (not for General views:
  /// their texels vary across the image; use texelWorldSize).
  [[nodiscard]] double pixelWorldSize(double viewDepthValue) const {
    return kind == ProjectionKind::Perspective ? 2.0 * tanHalfX * viewDepthValue / width : 2.0 * halfWidth / width;
  }
  /// World-space footprint of one texel at the given view depth: the larger of its
  /// width and height. Orthographic views fitted to a scene have non-square texels
  /// (halfWidth / width != halfHeight / height); perspective texels are square
  /// (makeLightView derives tanHalfX from the aspect ratio) unless built otherwise.
  [[nodiscard]] double texelFootprint(double viewDepthValue) const {
    if (kind == ProjectionKind::Perspective) {
      // (The x footprint, as pixelWorldSize computes it, unless y is really larger:
      // square texels keep the same bits as before this function existed.)
      const double x = pixelWorldSize(viewDepthValue);
      return tanHalfY / height > (tanHalfX / width) * (1.0 + 1e-9) ? 2.0 * tanHalfY * viewDepthValue / height : x;
    }
    return 2.0 * std::max(halfWidth / width, halfHeight / height);
  }
  /// Unit direction of the view's ray through wsPos, travelling away from the
  /// view: from the eye for perspective views, along forward for orthographic ones.
  [[nodiscard]] glm::dvec3 rayDirection(const glm::dvec3& wsPos) const {
    if (kind == ProjectionKind::Orthographic) return basis.forward;
    const glm::dvec3 d = wsPos - wsEye;
    const double len = glm::length(d);
    return len > 0.0 ? d / len : basis.forward;
  }
  /// World size of one texel at wsPos: texelFootprint(viewDepth(wsPos)) for
  /// perspective and orthographic views; for General views the longer side of the
  /// texel's footprint on the plane through wsPos perpendicular to the texel's ray
  /// (1 / the smaller singular value of d(ss)/d(wsPos) on that plane).
  [[nodiscard]] double texelWorldSize(const glm::dvec3& wsPos) const;
  /// Whether wsPos lies in the view's depth range as shadow kernels test it:
  /// viewDepth(wsPos) > nearPlane (perspective, orthographic); 0 <= z <= w with w > 0
  /// in clip space (General).
  [[nodiscard]] bool inDepthRange(const glm::dvec3& wsPos) const;
};

/// A General view from its projective map. `wsEye` and `basis` define its linear
/// depth (viewDepth); `clipFromWorld` must map every point the view is meant to hold
/// into the clip volume with d = z / w decreasing along basis.forward.
RasterView makeGeneralView(const glm::dmat4& clipFromWorld, const glm::dvec3& wsEye, const Basis& basis, int width,
                           int height);

/// The sub-rectangle [x0, x1] x [y0, y1] (screen space of `base`) of a view as a view
/// of its own at width x height: an orthographic view for an orthographic base (a
/// shifted, narrower box), otherwise a General view whose clip x, y are those of the
/// base scaled and shifted (depth unchanged). Cascades and adaptive pages use it.
RasterView cropView(const RasterView& base, double x0, double y0, double x1, double y1, int width, int height);

/// The camera's view, with an automatic near plane (1e-4 x scene diameter) if the
/// camera's is 0.
RasterView makeCameraView(const Camera& camera, const WorldGeometry& world);

/// The light's map view: eye at the light's centre, forward along its normal, image
/// up from its up hint. Perspective maps use map.fovDeg vertically (and the map's
/// aspect ratio horizontally); orthographic maps use map.extent, or fit the scene.
/// Directional lights: makeDirectionalView fitted to the scene's bounds.
RasterView makeLightView(const Light& light, const WorldGeometry& world);

/// A directional light's uniform map: orthographic along the light's travel
/// direction (forward), image axes from its basis, fitted in x and y to the light-space
/// bounding box of `wsFocus` (with a margin of `marginTexels` texels on each side) and
/// in depth from the scene bounds' nearest point towards the light to the farthest
/// focus point, so every caster between the light and a focus point is inside. The
/// eye plane lies 1e-3 scene diameters before the nearest point of the scene. An
/// empty focus fits the scene's bounds.
RasterView makeDirectionalView(const Light& light, const WorldGeometry& world, std::span<const glm::dvec3> wsFocus,
                               int width, int height, double marginTexels = 2.0);
/// The same in a given frame (basis.forward: the light's travel direction).
RasterView makeDirectionalView(const Basis& basis, const WorldGeometry& world, std::span<const glm::dvec3> wsFocus,
                               int width, int height, double marginTexels = 2.0);

}  // namespace penumbra
