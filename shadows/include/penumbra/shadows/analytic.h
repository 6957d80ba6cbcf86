// `analytic`: exact visibility for a rectangular light facing straight down (-y)
// above axis-aligned rectangles parallel to it (the built-in `analytic` scenes).
//
// For a receiver p at height h_p, an occluder [x0, x1] x [z0, z1] at height h_o
// (h_p < h_o < h_L) projects from p onto the light's plane y = h_L as the rectangle
//   [p.x + s (x0 - p.x), p.x + s (x1 - p.x)] x [p.z + s (z0 - p.z), p.z + s (z1 - p.z)],
//   s = (h_L - h_p) / (h_o - h_p),
// and the visible fraction is V = 1 - area(light ∩ ∪ projections) / area(light). The
// union's area is computed exactly by coordinate compression over the projected
// edges (no inclusion-exclusion blow-up, any number of occluders). A receiver whose
// surface faces away from the light (geometric normal pointing down) gets V = 0,
// matching the reference's horizon rule.
//
// beginFrame throws InputError when any object is not a horizontal axis-aligned
// rectangle, computeVisibility when the light is not an axis-aligned rect facing -y.
#pragma once

#include <span>
#include <string>

#include <glm/glm.hpp>

#include "penumbra/shadows/algorithm.h"

namespace penumbra {

struct AxisRect {
  double x0 = 0, x1 = 0, z0 = 0, z1 = 0;  // x0 < x1, z0 < z1
  double y = 0;                             // height of the (horizontal) rectangle
  [[nodiscard]] double area() const { return (x1 - x0) * (z1 - z0); }
};

/// Pure kernel: the exact visible fraction of `light` from p.
double analyticVisibility(const AxisRect& light, std::span<const AxisRect> occluders, const glm::dvec3& p);

/// Area of the union of rectangles (exact up to rounding).
double unionArea(std::span<const AxisRect> rects);


}  // namespace penumbra
