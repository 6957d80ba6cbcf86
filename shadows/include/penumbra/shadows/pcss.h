// `pcss`: percentage-closer soft shadows (R. Fernando, "Percentage-Closer Soft
// Shadows", SIGGRAPH 2005 sketch), with the filters of the mobile study.
//
// For a receiver at light-space depth z (distance from the light's plane along its
// axis, scene units) and a light of world size w_L along each map axis:
//  1. Blocker search. Blockers of p lie inside the cone from p to the light; at depth
//     z_b the cone is w_L (z - z_b) / z wide and projects into the map (from the light
//     centre) as w_L (1/z_b - 1/z) in tan units. The search region is that projection
//     at z_b = z_min, the nearest depth in the whole map, which bounds every possible
//     blocker; Fernando used the near plane instead, which over-enlarges the region.
//     With the min-max pyramid the region is then tightened once to the nearest depth
//     inside it, which still bounds every blocker in it.
//     `search` x `search` taps (default 7, as in the study) read the nearest texel and
//     average the depths that are in front of the receiver's plane and (departure,
//     `cone_test`, on by default) inside the cone at their own depth: a texel at depth
//     d can only block light if it lies within w_L (1/d - 1/z) / 2 of the receiver in
//     tan units. Without it, Fernando's region test counts near geometry that the
//     cone misses, and in scenes with many depths (Sponza) the penumbra estimate and
//     with it the darkening grow far beyond the truth.
//  2. Penumbra estimate, in world units at the receiver: w = (z - z_blocker) / z_blocker * w_L.
//  3. Filtering over the penumbra's projection into the map, w / texelWorldSize(z)
//     texels wide (at least `min_filter`), with
//       pcf: `filter_taps` x `filter_taps` PCF taps (default 5), or
//       vsm / esm: the mean moments or exponentials over the same box, from
//       `filter_taps`^2 bilinear samples (the study's method) or, with `sat=true`,
//       exactly from a summed-area table (Lauritzen 2007: kernel size chosen per pixel).
// No blockers -> V = 1 (the filter region lies inside the search region, so this is
// exact up to sampling). A min-max depth pyramid decides lit regions (no texel of the
// search region in front of the receiver) and, for the PCF filter, umbrae (every
// texel any kernel can read in front of it) without reading taps, and culls taps
// (BlockerSearch); every shortcut returns exactly what the taps would. Kernels are
// square for pcf (the mean of the two axes) and rectangular for SAT filters. Point lights (w_L = 0) reduce to PCF of `min_filter`.
// Directional lights (suns of angular diameter theta, orthographic maps): the
// blocker cone at depth z_b is 2 tan(theta / 2) (z - z_b) wide, and the penumbra
// w = (z - z_blocker) 2 tan(theta / 2).
#pragma once

#include "penumbra/shadows/algorithm.h"
#include "penumbra/shadows/filtering.h"
#include "penumbra/shadows/pcf.h"

namespace penumbra {

struct PcssEstimate {
  bool blockers = false;
  double searchHalf[2] = {0, 0};     // half-width of the search region, texels
  double zBlocker = 0.0;          // average blocker depth, scene units
  double penumbraWorld[2] = {0, 0};  // w along the map's x and y axes, scene units
  double filterTexels[2] = {0, 0};   // filter width along x and y, texels
};

/// Steps 1 and 2 for one receiver (pure). `lightSize` is w_L along the map's x and y.
/// With a min-max pyramid, a search region without any texel in front of the receiver
/// returns "no blockers" without reading the taps (the taps would find none).
/// `directional`: a sun of angular diameter theta on an orthographic map; pass
/// w_L = 2 tan(theta / 2) z (the light's size as a finite light at the receiver's
/// depth would need to be), which makes the search and cone widths exact, and the
/// penumbra is then (z - z_blocker) 2 tan(theta / 2) = (z - z_blocker) / z w_L.
PcssEstimate pcssEstimate(const LightDepthMap& map, const ReceiverLookup& r, const double (&lightSize)[2],
                          double zMin, int searchTaps, double minFilter, const MinMaxPyramid* pyramid = nullptr,
                          bool coneTest = true, bool directional = false);

/// pcssEstimate for the receivers of one map, with the map's constants computed once
/// (a view of the map and the built pyramid, which must outlive it and not be rebuilt
/// while it is used; pure, no threads). The same result as pcssEstimate bit for bit.
/// With a pyramid, taps at least 16 texels apart are culled by their 16 x 16-texel
/// block minima first (the coarsest level, on maps too small for that): a tap is read
/// only if its block's nearest depth is in front of the tap's compare depth and within
/// the depth bounds of the cone, since a tap whose block fails those cannot count.
class BlockerSearch {
 public:
  static constexpr int kMaxTaps = 64;  // taps per side; more are clamped to this
  BlockerSearch(const LightDepthMap& map, int searchTaps, const MinMaxPyramid* pyramid = nullptr,
                bool coneTest = true, bool directional = false);
  [[nodiscard]] PcssEstimate estimate(const ReceiverLookup& r, const double (&lightSize)[2], double zMin,
                                      double minFilter) const;

 private:
  const LightDepthMap* map_;
  const MinMaxPyramid* pyramid_;  // nullptr: none (or not built)
  bool persp_ = true, coneTest_ = true, directional_ = false;
  int m_ = 1, cullLevel_ = 0;
  double texelsPerTan_[2] = {0, 0};
  double frac_[kMaxTaps] = {};  // tap i's offset from the receiver, in search half-widths
};

}  // namespace penumbra
