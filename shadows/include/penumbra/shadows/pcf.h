// `pcf`: percentage-closer filtering (Reeves, Salesin & Cook, "Rendering
// antialiased shadows with depth maps", SIGGRAPH 1987).
//
// V is the fraction of depth comparisons, over a kernel of taps around the
// receiver's projection, in which the receiver is not behind the map:
//  * grid: taps x taps taps at the centres of equal cells of a kernel `taps * spacing`
//    texels wide (3x3, 5x5, 7x7 as in the mobile study, or any size);
//  * poisson: taps^2 points of a fixed Poisson-disk pattern (best-candidate, a pure
//    function of the seed) in a disk of the same width, rotated per pixel by an angle
//    that is a hash of (seed, pixel, light), trading banding for noise;
//  * bilinear: each tap compares the four texels around it and weights the four
//    results bilinearly (hardware PCF), instead of the nearest texel;
//  * early out: the outer ring of the grid (the first third of the Poisson taps) is
//    evaluated first; if all of it is lit or all of it shadowed, that is the answer
//    (a heuristic that misses features smaller than the kernel).
//
// Departures from the 1987 paper: the comparison depth is the receiver's tangent
// plane evaluated at each texel centre (receiver-plane depth bias, Isidoro 2006)
// plus the constant and slope bias of hard.h; the paper used one biased depth for all
// taps, which causes acne on tilted receivers once kernels grow. `receiver_plane=false`
// restores that. With taps = 1, bilinear = false and receiver_plane = false, pcf is
// exactly `hard`.
#pragma once

#include <cstdint>

#include "penumbra/shadows/algorithm.h"
#include "penumbra/shadows/filtering.h"

namespace penumbra {

enum class PcfSampling { Grid, Poisson };

struct PcfKernel {
  int taps = 5;                 // taps per side (grid) ; the Poisson disk has taps^2 points
  PcfSampling sampling = PcfSampling::Grid;
  bool bilinear = true;
  bool earlyOut = false;
};

/// Smallest kernel (taps per side) for which pcfFilter consults the pyramid. The
/// query reads up to 2 x 2 blocks of one level's min and max, and the compare depths
/// at the region's corners; for fewer taps that costs more than the taps it can save,
/// for more it pays (bench/README.md, "pcf's pyramid only for kernels of 7 x 7 taps":
/// in Sponza pcf 1 tap 32.4 ms with it, 26.5 without; 3 x 3 44.8 against 41.5; 5 x 5
/// 68 against 66, the bunny's pcf 5 x 5 frame 47.0 against 43.3; 7 x 7, in a build
/// that skipped it for every kernel, 98 against 103).
inline constexpr int kPcfPyramidMinTaps = 7;
/// Whether pcfFilter consults a pyramid for kernel k (callers build one only then).
[[nodiscard]] inline bool pcfUsesPyramid(const PcfKernel& k) { return k.taps >= kPcfPyramidMinTaps; }

/// Fraction of lit comparisons for a kernel `width` texels wide centred on the
/// receiver. `rotation` (radians) turns the Poisson pattern. Pure function. With a
/// min-max pyramid of the map and at least kPcfPyramidMinTaps taps per side, kernels
/// whose every readable texel is lit (or, inside the map, shadowed) return 1 (or 0)
/// at once: the same value the taps would give, since bilinear weights of all-equal
/// results sum to exactly 1. (So the pyramid changes only the time, never a value.)
double pcfFilter(const LightDepthMap& map, const ReceiverLookup& r, double width, const PcfKernel& k, double rotation,
                 const MinMaxPyramid* pyramid = nullptr);
/// 1 (all lit), 0 (all shadowed) or -1 (undecided) for the texels a kernel of
/// `width` can read, from the pyramid.
int pcfEarlyOut(const LightDepthMap& map, const ReceiverLookup& r, double width, const MinMaxPyramid& pyramid);

/// The fixed Poisson-disk pattern in the unit disk used for `n` taps.
const std::vector<glm::dvec2>& poissonDisk(int n);


/// Parameters shared by pcf and pcss (bias, receiver plane, kernel sampling).
std::vector<ParamSpec> pcfCommonParams();
DepthBias depthBiasFrom(const ParamSet& ps);

}  // namespace penumbra
