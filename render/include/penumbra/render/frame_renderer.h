// The frame pipeline: one frame, end to end.
//
//   scene at frame F (+ the run's overrides) -> world geometry
//   -> camera view samples (tiled raster)
//   -> per light: the algorithm plans its light passes -> each pass rasterized into
//      a LightDepthMap -> buildMaps (payloads) -> computeVisibility -> V
//   -> shading.
//
// The FrameRenderer is the only owner of the rasterizer, the thread pool and the
// timing of a run: algorithms say what to rasterize (shadows/algorithm.h), the
// pipeline does it and measures every stage the same way for every algorithm. All
// buffers live in the renderer and are reused from frame to frame.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "penumbra/core/counters.h"
#include "penumbra/raster/light_map.h"
#include "penumbra/raster/rasterizer.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/shadows/algorithm.h"

namespace penumbra {

/// Settings of a run, shared by every frame. Overrides replace the scene file's
/// values for this run only (studies sweep them without editing scene files).
struct RenderOptions {
  int tileSize = 32;                       // pixels, 4..256, for the camera pass and the default light passes
  int threads = 0;                         // worker threads; 0 = all hardware threads
  CullMode cull = CullMode::None;          // back-face culling for every pass
  std::uint64_t seed = 0;                  // base seed handed to the algorithm
  std::optional<glm::ivec2> resolution;    // camera image override, pixels, 1..16384 each; unset = the scene's
  std::optional<glm::ivec2> mapSize;       // every light's map override, texels, 1..16384 each; unset = the scene's
};

/// Throws an InputError option error (tile_size, threads, resolution, map_size)
/// for a setting out of range.
void validateRenderOptions(const RenderOptions& options);

/// The scene at `frame` with the options' overrides applied (camera resolution,
/// light map sizes). Throws InputError for a frame out of range.
Scene sceneForRun(const Scene& scene, int frame, const RenderOptions& options);

/// Wall-clock milliseconds. light_raster, map_build and shadow are summed over lights.
struct FrameTimings {
  double worldBuild = 0.0, viewRaster = 0.0, lightRaster = 0.0, mapBuild = 0.0, shadow = 0.0, shade = 0.0,
         total = 0.0;
};

/// One rasterized light pass.
struct LightPassOutput {
  std::string label;  // LightPass::label
  RasterConfig raster;
  RasterStats stats;
  double ms = 0.0;    // wall time of the pass
};

/// Everything the pipeline produced for one light.
struct LightOutput {
  std::vector<LightDepthMap> maps;       // one per planned pass, in plan order (empty if none planned)
  std::vector<LightPassOutput> passes;   // the same passes' statistics
  std::vector<float> visibility;         // V per pixel
  Counters counters;                     // the algorithm's counters
  SampleMasks masks;                     // when the algorithm produced them (else empty)
  double lightRasterMs = 0.0, mapBuildMs = 0.0, shadowMs = 0.0;
};

struct FrameOutput {
  int frame = 0;
  Scene scene;  // the scene evaluated at `frame`, overrides applied
  WorldGeometry world;
  RasterView camera;
  ViewSampleBuffer view;
  RasterStats viewStats;
  std::vector<LightOutput> lights;  // one per scene light
  std::vector<glm::vec3> linearRgb;
  FrameTimings timings;
  nlohmann::json algorithmReport;  // ShadowAlgorithm::frameReport() of this frame (null if none)
};

class FrameRenderer {
 public:
  /// Throws InputError (see validateRenderOptions).
  explicit FrameRenderer(const RenderOptions& options);
  ~FrameRenderer();

  /// Renders `frame` of `scene` with `algorithm`. The returned reference stays
  /// valid until the next call. Throws InputError for a bad frame, or when the
  /// algorithm cannot handle the scene. A non-empty `progressLabel` shows progress
  /// of each light's shadow pass on stderr.
  const FrameOutput& render(const Scene& scene, int frame, ShadowAlgorithm& algorithm,
                            const std::string& progressLabel = "");

  [[nodiscard]] const RenderOptions& options() const;
  /// Worker threads actually used.
  [[nodiscard]] int threads() const;
  /// The raster settings of the camera pass (and of the default light pass).
  [[nodiscard]] RasterConfig rasterConfig() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace penumbra
