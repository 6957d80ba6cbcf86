// Embree 3 scene over Penumbra's world geometry, for shadow rays.
//
// One triangle geometry holds every world triangle, so Embree's primID equals the
// global triangle id of WorldGeometry (and of ViewSample::triId). The scene is
// built with RTC_BUILD_QUALITY_HIGH for static frames; `update` refits the same
// buffers for the next animation frame when the topology is unchanged.
//
// Embree's ray conventions apply: a ray is origin + t * dir for t in [tnear, tfar];
// `occluded` reports any hit in that interval, from either side of a triangle.
#pragma once

#include <memory>
#include <span>

#include <glm/glm.hpp>

#include "penumbra/scenes/scene.h"

struct RTCSceneTy;

namespace penumbra {

class EmbreeScene {
 public:
  EmbreeScene();
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  /// (Re)builds the acceleration structure for `world`. When the vertex and
  /// triangle counts match the previous build, the buffers are updated in place
  /// and the BVH is refit instead of rebuilt.
  void build(const WorldGeometry& world);

  /// True if anything intersects the segment origin + t * dir, t in [tnear, tfar].
  [[nodiscard]] bool occluded(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar) const;

  /// Nearest hit along the ray: returns the triangle id or kNoHit, and sets t.
  static constexpr unsigned kNoHit = 0xffffffffu;
  [[nodiscard]] unsigned intersect(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar,
                                   float& tHit) const;

  [[nodiscard]] bool refitted() const { return refitted_; }
  /// The committed Embree scene, for packet and stream queries (shadow_rays.cpp).
  [[nodiscard]] RTCSceneTy* handle() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool refitted_ = false;
};

}  // namespace penumbra
