// `bitmask`: occlusion bitmaps by backprojection (Schwarz & Stamminger, "Bitmask
// Soft Shadows", EG 2007).
//
// For each view sample p and light:
//  1. The region of the light's depth map that can hold occluders is the PCSS
//     blocker-search region (pcss.h): the projection of the cone from p to the light at
//     the nearest depth in the map, tightened once with the min-max pyramid.
//  2. Every texel there in front of p's tangent plane (the receiver-plane depth with
//     the bias of filtering.h) and inside the cone at its own depth is a micropatch:
//     the texel's footprint at its depth, parallel to the light.
//  3. The micropatch is backprojected from p onto the light's plane: a parallel
//     rectangle maps to an axis-aligned rectangle. Every light sample of the shared
//     LightSampleSet inside it is ORed into an N-bit mask. With the grid pattern the
//     rectangle becomes a column range and a row range, and the mask is the AND of two
//     precomputed 1-D range masks; otherwise the rectangle's half-planes are tested
//     per sample (four at a time), limited to the strata it overlaps.
//  4. V = 1 - popcount / N.
//
// Blocks of the min-max pyramid whose nearest depth is not in front of p's plane, or
// whose texels are all outside the cone, are skipped whole; a full mask stops early.
//
// Gaps (`gaps=microquads`): micropatches of a sloped occluder, each flat at its own
// depth, leave slits between them through which light leaks. Microquads connect the
// centres of each 2 x 2 block of neighbouring texels (at their depths) into a quad,
// split into two triangles that are backprojected like micropatches, when the four
// depths lie within `gap_threshold` texel footprints of each other (so that separate
// surfaces are not joined). Departure from the paper: the paper's micro-quads replace
// the micropatches; here they are added to them, which closes the same gaps.
#pragma once

#include "penumbra/shadows/algorithm.h"

namespace penumbra {

AlgorithmInfo bitmaskAlgorithmInfo();

}  // namespace penumbra
