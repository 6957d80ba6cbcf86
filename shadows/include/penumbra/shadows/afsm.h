// `afsm`: sample-based visibility with alias-free shadow maps (Sintorn, Eisemann &
// Assarsson, "Sample Based Visibility for Soft Shadows using Alias-free Shadow
// Maps", EGSR 2008; for N = 1, the alias-free shadow map of Aila & Laine 2004).
//
// It computes the same thing as the `reference` (which light samples of the shared
// LightSampleSet each view sample sees), by rasterization from the light instead of
// ray tracing:
//  1. Build. Every view sample is placed in a grid over the light's image plane
//     (projective coordinates (x/z, y/z) in the light's frame; G x G cells, G =
//     sqrt(receivers)): a count per cell, an exclusive prefix sum, then a compact
//     array, as in the slides. The grid spans the grid_quantile and 1 - grid_quantile
//     quantiles of the receivers' positions, not the shadow map's frustum; receivers
//     beyond fall into the border cells, whose tiles extend to infinity.
//  2. Influence regions. A triangle can only block light for receivers behind it, and
//     a receiver at depth z sees a triangle point at depth z_t shifted in the image by
//     at most (light half-extent) x (1/z_t - 1/z). Each triangle's image bounding box,
//     widened by that amount for the largest receiver depth of each 8 x 8-cell tile,
//     is binned into tiles (in submission order); a tile whose deepest receiver is not
//     behind the triangle's nearest point is skipped. Departure, for "deep" triangles
//     (depth range > 5% of the nearest depth: floors, walls, anything crossing the
//     light's plane, whose widened box is loose or unbounded), two exact culls per tile
//     and again per receiver: all receivers strictly on the light's side of the
//     triangle's plane, or the triangle strictly outside one side plane of the pyramid
//     from the receivers to the light's rectangle (over a tile: at all 8 corners of its
//     receivers' frustum piece, as the expressions are linear in the receiver). The
//     region stays conservative: it contains every receiver the triangle can shadow.
//     (`region_scale` < 1 shrinks it, only to show that the tests catch a miss.)
//  3. Test. For each receiver in the region's cells, the triangle is clipped to the
//     slab between the light's plane and the receiver (0 < z < z_receiver, the only
//     part a receiver-to-light segment can meet) and projected from the receiver's ray
//     origin onto the light's plane; a light sample is blocked iff it falls inside that
//     convex polygon (closed edges). This is the edge-plane test of the slides: each
//     projected edge is where an edge plane through the origin meets the light's
//     plane, and the slab clip stands in for the triangle's own plane. Two kernels:
//       exact: the polygon's 3 to 5 line tests evaluated for every candidate sample, 4
//              samples per SSE2 instruction; only samples in strata that overlap the
//              projection's bounding box are tested;
//       lut:   each line (angle, offset) indexes a precomputed table of the samples on
//              its positive side (Sintorn et al.); the masks are ANDed per triangle and
//              ORed into the receiver's mask. Departure: the angle is the "diamond
//              angle" and the offset is normalised by the L1 length of the line's
//              normal, so a lookup needs no atan2 or square root.
//  4. Resolve: V = fraction of unblocked samples.
//
// Shared with the reference so that the two agree sample by sample: the same light
// samples, the horizon rule (samples behind the receiver's geometric tangent plane
// are occluded) and the ray origin offset of rt/shadow_rays.h. Receivers behind the
// light's plane are handled by the same procedure in the mirrored half-space.
// Receivers stop testing once their mask is full (umbra). A triangle of a closed,
// consistently wound object whose plane has the entire light behind it is skipped: a
// segment from outside the object to the light enters it through a triangle facing
// that light point, so such a triangle can never be the first hit (exact for closed
// objects and receivers outside them; open meshes are never skipped).
#pragma once

#include "penumbra/shadows/algorithm.h"

namespace penumbra {

AlgorithmInfo afsmAlgorithmInfo();

}  // namespace penumbra
