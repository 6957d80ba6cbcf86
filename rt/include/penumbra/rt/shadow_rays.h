// Shadow rays from one receiver point to every sample of a light, with Embree.
//
// Ray set-up rules (shared with every algorithm that claims to agree with the
// reference sample by sample):
//  * Horizon: a light sample s with dot(n_g, s - p) <= 0 lies behind the receiver's
//    own tangent plane (n_g is the geometric normal, turned towards the camera), so
//    it is occluded by the receiver itself and no ray is traced.
//  * Origin: p is moved off its surface along n_g by a few hundred float ulps per
//    coordinate (Waechter & Binder, "A Fast and Robust Method for Avoiding
//    Self-Intersection", Ray Tracing Gems, ch. 6, 2019): offsetRayOrigin. An offset
//    in ulps scales with |p|, so it works for any scene units, unlike a fixed
//    epsilon; near the world origin a small absolute offset takes over. p is on the
//    true triangle to within a float rounding (see view_samples.h), far less than the
//    offset, so a receiver never shadows itself through round-off.
//  * Segment: origin + t (s - origin) for t in [1e-7, 1 - 1e-4]; geometry within 0.01%
//    of the distance from the light sample does not count (a light embedded in a
//    surface is not occluded by that surface), nor a contact within 1e-7 of the
//    origin: at a concave crease whose other face contains the normal's direction, a
//    receiver on the shared edge keeps its offset origin in that face's plane, and a
//    hit at t = 0 blackened it (afsm's slab clip, z < o.z (1 - 1e-7), is the same rule).
//  * Directional lights: each sample is a unit direction omega towards the light (a
//    point at infinity; core/sampling.h). The ray is origin + t omega for t in
//    [1e-7 max(|origin|_inf, 1/32), +inf): everything beyond the receiver towards the
//    light counts, however far.
//    The horizon rule takes a = omega (aboveHorizon(n, 0, omega)).
//  * A sample is visible iff Embree reports no hit (RTC_SCENE_FLAG_ROBUST, so rays
//    do not leak through shared edges).
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/rt/embree_scene.h"

namespace penumbra {

enum class RayQuery {
  Single,    // rtcOccluded1 per sample
  Packet16,  // rtcOccluded16 over groups of 16 samples
  Stream,    // rtcOccluded1M over all samples of the receiver, coherent flag
};

struct ShadowRayCounts {
  std::uint64_t traced = 0;        // rays given to Embree
  std::uint64_t belowHorizon = 0;  // samples occluded by the receiver's own plane
};

/// The offset ray origin for surface point p with unit normal n. (Inline: afsm makes
/// it for every pixel to split the receivers by the light's plane, and step 1 again.)
inline glm::vec3 offsetRayOrigin(const glm::vec3& p, const glm::vec3& n) {
  // Constants from Waechter & Binder (2019): 256 ulps, and an absolute 1/65536
  // within 1/32 of the origin where ulps become too small.
  constexpr float kOrigin = 1.0f / 32.0f, kFloatScale = 1.0f / 65536.0f, kIntScale = 256.0f;
  glm::vec3 out;
  for (int a = 0; a < 3; ++a) {
    const auto offI = static_cast<std::int32_t>(kIntScale * n[a]);
    const std::int32_t bits = std::bit_cast<std::int32_t>(p[a]) + (p[a] < 0.0f ? -offI : offI);
    const float pi = std::bit_cast<float>(bits);
    out[a] = std::abs(p[a]) < kOrigin ? p[a] + kFloatScale * n[a] : pi;
  }
  return out;
}

/// The segment's end before the light sample, as a fraction of it (the rules above).
inline constexpr float kShadowRayTFar = 1.0f - 1e-4f;
/// tnear of a shadow ray from origin o: 1e-7 of the segment, or for a direction
/// (t in scene units) 1e-7 of max(|o|_inf, 1/32) (the rules above).
float shadowRayTNear(const glm::vec3& o, bool direction);

/// One shadow ray of the rules above, from the offset origin o to light sample s (a
/// point, or with `direction` a unit direction towards a sun), traced in `scene`:
/// whether it is occluded. For callers that trace samples one by one against scenes
/// of their own (the study's per-object occlusion); the horizon rule is the caller's.
bool shadowRayOccluded(const EmbreeScene& scene, const glm::vec3& o, const glm::vec3& s, bool direction);

/// World positions of a light's samples, in both layouts: AoS, and SoA padded to a
/// multiple of 16 for filling ray packets with vector loads.
struct SamplePositions {
  std::vector<glm::vec3> aos;
  std::vector<float> x, y, z;  // size: count rounded up to 16; padding repeats the last sample
  bool directions = false;     // the samples are unit directions of a directional light (points at infinity)
  void assign(std::span<const glm::vec3> positions, bool areDirections = false);
  [[nodiscard]] int count() const { return static_cast<int>(aos.size()); }
};

/// Occlusion of every sample for one receiver. Bit i of `mask` (64 samples per
/// word, mask.size() >= ceil(N/64), zeroed here) is set when sample i is occluded.
/// Returns the number of visible samples. All query kinds give identical masks.
int traceReceiver(const EmbreeScene& scene, const glm::vec3& wsPos, const glm::vec3& wsGeomNormal,
                  const SamplePositions& samples, RayQuery query, std::span<std::uint64_t> mask,
                  ShadowRayCounts& counts);
/// Convenience overload (converts the layout on every call).
int traceReceiver(const EmbreeScene& scene, const glm::vec3& wsPos, const glm::vec3& wsGeomNormal,
                  std::span<const glm::vec3> wsSamples, RayQuery query, std::span<std::uint64_t> mask,
                  ShadowRayCounts& counts);

}  // namespace penumbra
