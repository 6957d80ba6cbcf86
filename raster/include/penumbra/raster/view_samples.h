// View samples: the camera's G-buffer, one sample per pixel, consumed by every
// shadow algorithm.
//
// For a covered pixel the sample is the camera ray through the pixel centre
// intersected with the plane of the visible triangle (in double precision), with
// the barycentrics clamped to the triangle, so wsPos lies on the visible surface
// rather than on the snapped, rasterized approximation of it.
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/core/large_buffer.h"

#include "penumbra/raster/rasterizer.h"
#include "penumbra/scenes/scene.h"

namespace penumbra {

inline constexpr std::uint32_t kNoObject = 0xffffffffu;

struct ViewSample {
  glm::vec3 wsPos{0.0f};         // world-space position on the visible triangle
  float viewDepth = std::numeric_limits<float>::infinity();  // along the camera's forward axis; +inf = background
  glm::vec3 wsNormal{0.0f};      // unit shading normal (interpolated vertex normals, else the face normal)
  std::uint32_t objectId = kNoObject;
  glm::vec3 wsGeomNormal{0.0f};  // unit face normal
  std::uint32_t triId = kNoPrim;  // index into WorldGeometry::triangles

  [[nodiscard]] bool covered() const { return triId != kNoPrim; }
};
// Both normals are turned towards the camera (two-sided surfaces): the geometric
// normal satisfies dot(wsGeomNormal, eye - wsPos) >= 0, and the shading normal is
// flipped together with it.

/// Row-major, row 0 at the top, width * height samples.
struct ViewSampleBuffer {
  int width = 0, height = 0;
  LargeVector<ViewSample> samples;  // huge pages (core/large_buffer.h): 48 B a pixel

  [[nodiscard]] const ViewSample& at(int x, int y) const { return samples[static_cast<std::size_t>(y) * width + x]; }
  void resize(int w, int h) {
    width = w;
    height = h;
    samples.resize(static_cast<std::size_t>(w) * h);
  }
};

/// Computes the view sample for pixel (px, py) covered by triangle `tri`.
ViewSample computeViewSample(const RasterView& camera, const WorldGeometry& world, std::uint32_t tri, int px, int py,
                             float reversedDepth);

/// Resolver that writes view samples for every pixel of each finished tile.
class ViewSampleResolver final : public TileResolver {
 public:
  ViewSampleResolver(const RasterView& camera, const WorldGeometry& world, ViewSampleBuffer& out)
      : camera_(camera), world_(world), out_(out) {}
  void resolveTile(const TileView& tile) override;

 private:
  const RasterView& camera_;
  const WorldGeometry& world_;
  ViewSampleBuffer& out_;
};

/// Rasterizes the scene from the camera into `out` (resized to the camera's image).
void renderViewSamples(TileRasterizer& rasterizer, const RasterView& camera, const WorldGeometry& world,
                       const RasterConfig& config, ViewSampleBuffer& out);

}  // namespace penumbra
