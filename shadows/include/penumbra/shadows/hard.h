// Hard shadow mapping (Williams 1978, "Casting curved shadows on curved surfaces").
//
// A receiver point p is lit when its light-space depth, minus a bias, is not
// behind the depth stored in the nearest texel of the light's map:
//     lit  <=>  lsDepth(p) - bias <= map[texel(p)]
// The bias is expressed in texel footprints, so it scales with the map resolution
// and with distance from the light instead of with the scene's units:
//     bias = texelWorldSize(lsDepth(p)) * (constant + slope * min(tan(theta), maxSlope))
// where theta is the angle between the receiver's geometric normal and the
// direction to the light's centre. The slope term is the depth change across one
// texel of a plane tilted by theta, which is what causes acne when unbiased.
//
// Receivers facing away from the light (cos(theta) <= 0) are in their own shadow:
// V = 0. Receivers outside the map's frustum (behind its near plane or projecting
// outside the image) get V = 1. For a directional light theta is measured to the
// light's direction; any map view works (General warped maps too: the texel size is
// RasterView::texelWorldSize at the receiver).
#pragma once

#include "penumbra/shadows/algorithm.h"

namespace penumbra {

struct HardShadowParams {
  float constantBias = 0.5f;  // texel footprints, default 0.5
  float slopeBias = 1.0f;     // texel footprints per unit tan(theta), default 1
  float maxSlope = 10.0f;     // clamp on tan(theta), default 10
};

/// Pure kernel: visibility of one view sample.
float hardShadowVisibility(const ViewSample& s, const LightCentre& light, const LightDepthMap& map,
                           const HardShadowParams& p);


}  // namespace penumbra
