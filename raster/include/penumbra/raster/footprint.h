// The texel footprint: how large one light-map texel appears on the screen at a
// receiver, the quantity that warping and partitioning redistribute (perspective
// aliasing: Stamminger & Drettakis 2002; Lloyd et al. 2008 call its inverse the
// sampling rate).
//
// For the camera pixel (px, py) whose view sample s lies on a surface with geometric
// normal n: the four camera rays through the pixel-centre offsets (+-1/2, 0) and
// (0, +-1/2) (screen space, pixels; view.h) meet s's tangent plane; their map texel
// coordinates give the Jacobian J = d(texel) / d(pixel) by central differences. One
// texel covers 1 / |det J| pixels of screen area; the footprint is the side of the
// square with that area,
//     footprint = 1 / sqrt(|det J|)   [pixels per texel side].
// footprint > 1: one texel spans more than a pixel (undersampling: jagged shadow
// edges); < 1: several texels per pixel (oversampling). It depends only on the
// camera, the map's view and the receiver's position and plane, not on the scene's
// other geometry. Rays parallel to the plane, or points the map cannot project,
// give +infinity.
#pragma once

#include "penumbra/raster/view.h"
#include "penumbra/raster/view_samples.h"

namespace penumbra {

/// The texel footprint in pixels at the covered sample `s` of camera pixel (px, py).
double texelFootprintPixels(const RasterView& camera, const RasterView& map, const ViewSample& s, std::size_t px,
                            std::size_t py);

}  // namespace penumbra
