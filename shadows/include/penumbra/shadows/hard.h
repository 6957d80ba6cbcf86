// Hard shadow mapping (Williams 1978, "Casting curved shadows on curved surfaces").
//
// A receiver point p is lit when its light-space depth, minus a bias, is not
// behind the depth stored in the nearest texel of the light's map:
//     lit  <=>  lsDepth(p) - bias <= map[texel(p)]
// The bias is expressed in texel footprints, so it scales with the map resolution
// and with distance from the light instead of with the scene's units:
//     bias = texelFootprint(lsDepth(p)) * (constant + slope * min(tan(theta), maxSlope))
// where theta is the angle between the receiver's geometric normal and the map's
// ray through p: the direction to the light's centre for a perspective map, the
// light's normal for an orthographic one (its rays are parallel). The slope term is
// the depth change across one texel of a plane tilted by theta, which is what
// causes acne when unbiased; the footprint is the larger side of a texel
// (orthographic maps fitted to the scene have non-square texels). Both used to
// take the perspective case for orthographic maps (the angle to the light's centre,
// the texel's width only): far from the light's axis the bias came out too small,
// and 19.6% of two_objects' pixels were over-darkened by acne with an
// orthographic map.
//
// Receivers facing away from the light (cos(theta) <= 0 to the light's centre, or
// to a directional light's direction) are in their own shadow: V = 0. Receivers
// outside the map's frustum (behind its near plane or projecting outside the image)
// get V = 1. Any map view works: for General (warped) views the texel size is
// RasterView::texelWorldSize at the receiver and theta is measured to the light
// (their rays are neither parallel nor through one eye in world space).
#pragma once

#include "penumbra/shadows/algorithm.h"

namespace penumbra {

struct HardShadowParams {
  float constantBias = 0.5f;  // texel footprints, default 0.5
  float slopeBias = 1.0f;     // texel footprints per unit tan(theta), default 1
  float maxSlope = 10.0f;     // clamp on tan(theta), default 10
};

/// tan(theta) of the slope term: theta between the sample's geometric normal and
/// the map's ray through it (RasterView::rayDirection) for perspective and
/// orthographic views; for General views, the angle whose cosine is
/// `cosThetaToLight` (to the light's centre or a sun's direction). +inf for a ray
/// along the surface. Shared by every map-based algorithm's bias.
double slopeTangent(const ViewSample& s, const RasterView& lightView, double cosThetaToLight);

/// Pure kernel: visibility of one view sample.
float hardShadowVisibility(const ViewSample& s, const LightCentre& light, const LightDepthMap& map,
                           const HardShadowParams& p);


}  // namespace penumbra
