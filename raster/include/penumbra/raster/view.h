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
#pragma once

#include <algorithm>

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

  [[nodiscard]] double viewDepth(const glm::dvec3& wsPos) const { return glm::dot(wsPos - wsEye, basis.forward); }
  /// Homogeneous clip coordinates (see the conventions above).
  [[nodiscard]] glm::dvec4 toClip(const glm::dvec3& wsPos) const;
  /// (ssX, ssY, viewDepth). Only meaningful for viewDepth > 0 in perspective.
  [[nodiscard]] glm::dvec3 project(const glm::dvec3& wsPos) const;
  /// View depth from reversed depth d in (0, 1].
  [[nodiscard]] double viewDepthFromD(double d) const {
    return kind == ProjectionKind::Perspective ? nearPlane / d : farPlane - d * (farPlane - nearPlane);
  }
  /// The ray through screen point (ssX, ssY): from the eye (perspective) or from the
  /// eye plane (orthographic), along the view direction.
  [[nodiscard]] Ray ray(double ssX, double ssY) const;
  /// World-space width of one pixel at the given view depth.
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
};

/// The camera's view, with an automatic near plane (1e-4 x scene diameter) if the
/// camera's is 0.
RasterView makeCameraView(const Camera& camera, const WorldGeometry& world);

/// The light's map view: eye at the light's centre, forward along its normal, image
/// up from its up hint. Perspective maps use map.fovDeg vertically (and the map's
/// aspect ratio horizontally); orthographic maps use map.extent, or fit the scene.
RasterView makeLightView(const Light& light, const WorldGeometry& world);

}  // namespace penumbra
