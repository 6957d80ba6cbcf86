// Internal: one Embree ray from glm vectors (not a public header).
#pragma once

#include <embree3/rtcore.h>

#include <glm/glm.hpp>

namespace penumbra::detail {

/// The ray origin + t dir, t in [tnear, tfar], all masks enabled.
inline RTCRay makeEmbreeRay(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar) {
  RTCRay r{};
  r.org_x = origin.x;
  r.org_y = origin.y;
  r.org_z = origin.z;
  r.dir_x = dir.x;
  r.dir_y = dir.y;
  r.dir_z = dir.z;
  r.tnear = tnear;
  r.tfar = tfar;
  r.mask = 0xffffffffu;
  return r;
}

}  // namespace penumbra::detail
