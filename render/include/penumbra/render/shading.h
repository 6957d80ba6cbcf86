// Direct-light shading of the view samples, for looking at results (metrics
// always use the visibility buffers, never these colours).
//
//   L(p) = albedo * (ambient + sum_i intensity_i * max(0, n . l_i) * E_i(p) * V_i(p))
//
// n is the shading normal, l_i the unit direction to light i's centre, and E_i the
// emitter term: for rect and disk lights the cosine at the emitter,
// max(0, -l_i . n_light) (a one-sided Lambertian emitter); for spot lights 1 inside
// the cone and 0 outside; for point lights 1 in front of the light's plane; for
// directional lights l_i = -(travel direction) everywhere and E_i = 1. There is
// no distance falloff. Pixels with no surface get the scene's background colour.
// Tone mapping clamps linear values to [0, 1] and applies the sRGB transfer curve.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/raster/view_samples.h"
#include "penumbra/scenes/scene.h"

namespace penumbra {

/// Linear RGB per pixel. `visibility[i]` is light i's visibility buffer.
void shadeFrame(const Scene& frameScene, const ViewSampleBuffer& view, std::span<const std::span<const float>> visibility,
                LargeVector<glm::vec3>& linearRgb);

/// Light `light`'s unshadowed direct contribution per pixel, as a luminance:
///   Y(intensity) * max(0, n . l) * E(p)   (Rec. 709 weights; no albedo, no V),
/// 0 for background pixels. These are the weights of the combined visibility of
/// several lights (eval/metrics.h, combinedVisibility).
void unshadowedLuminance(const Scene& frameScene, const ViewSampleBuffer& view, std::size_t light,
                         std::vector<float>& out);

/// Linear [0, inf) to 8-bit sRGB, clamped.
std::uint8_t linearToSrgb8(float linear);

}  // namespace penumbra
