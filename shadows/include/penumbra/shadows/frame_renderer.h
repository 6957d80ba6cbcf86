// One frame, end to end:
//   scene at frame F -> world geometry -> camera view samples (tiled raster)
//   -> per light: light view + depth map (tiled raster) -> map post-process
//   -> shadow algorithm -> visibility -> shading.
// All buffers live in the FrameRenderer and are reused from frame to frame.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/raster/light_map.h"
#include "penumbra/raster/rasterizer.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/shadows/algorithm.h"

namespace penumbra {

struct RenderOptions {
  int tileSize = 32;        // pixels, 4..256, for both camera and light passes
  int threads = 0;          // worker threads; 0 = all hardware threads
  CullMode cull = CullMode::None;  // back-face culling for both passes
  std::uint64_t seed = 0;   // base seed handed to the algorithm
};

/// Wall-clock milliseconds. light_raster, map_build and shadow are summed over lights.
struct FrameTimings {
  double worldBuild = 0.0, viewRaster = 0.0, lightRaster = 0.0, mapBuild = 0.0, shadow = 0.0, shade = 0.0,
         total = 0.0;
};

struct FrameOutput {
  int frame = 0;
  Scene scene;  // the scene evaluated at `frame`
  WorldGeometry world;
  RasterView camera;
  ViewSampleBuffer view;
  RasterStats viewStats;
  std::vector<LightDepthMap> maps;  // one per light
  std::vector<RasterStats> lightStats;
  std::vector<std::vector<float>> visibility;  // one buffer per light
  std::vector<std::vector<std::pair<std::string, double>>> counters;  // algorithm counters per light
  std::vector<SampleMasks> masks;  // per light, when the algorithm produced them (else empty)
  std::vector<double> shadowMsPerLight, mapBuildMsPerLight;  // per-light parts of timings
  std::vector<glm::vec3> linearRgb;
  FrameTimings timings;
};

class FrameRenderer {
 public:
  explicit FrameRenderer(const RenderOptions& options);
  ~FrameRenderer();

  /// Renders `frame` of `scene` with `algorithm`. The returned reference stays
  /// valid until the next call. Throws InputError for a bad frame or tile size, or
  /// when the algorithm cannot handle the scene. A non-empty `progressLabel` shows
  /// progress of each light's shadow pass on stderr.
  const FrameOutput& render(const Scene& scene, int frame, ShadowAlgorithm& algorithm,
                            const std::string& progressLabel = "");

  [[nodiscard]] int threads() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace penumbra
