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
#include <utility>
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
  int tileSize = kDefaultViewTile;         // camera pass tile width, pixels, 4..256
  int threads = 0;                         // worker threads; 0 = all hardware threads
  CullMode cull = CullMode::None;          // back-face culling for every pass
  std::uint64_t seed = 0;                  // base seed handed to the algorithm
  std::optional<glm::ivec2> resolution;    // camera image override, pixels, 1..16384 each; unset = the scene's
  std::optional<glm::ivec2> mapSize;       // every light's map override, texels, 1..16384 each; unset = the scene's
  double sizeScale = 1.0;                  // multiplies the camera resolution and every map size, after the
                                           // overrides (quick runs of a study); results rounded, at least 1
  bool aovs = false;                       // ask the algorithm for its AOVs (LightOutput::aovs)
  /// Compute the shadow pass only for camera rows [x, y) (a band of a sharded
  /// render, `render --shard`); other rows come out as background (V = 1). The
  /// view pass, the light passes and buildMaps still see the whole frame, so a
  /// band's rows are bit-identical to the same rows of a whole render.
  std::optional<glm::ivec2> rows;
  std::uint64_t maxMemory = 0;             // bytes the run may use (checkMemoryLimit, SceneLoadOptions); 0 = defaultMemoryLimit()
  bool texelFootprint = false;             // also compute LightOutput::texelFootprint (aliasing metrics)
  int tileHeight = 0;                      // camera pass tile height, pixels, 4..256; 0 = tileSize (square)
  /// Tile of every light pass (each algorithm's maps take it from LightPassContext),
  /// pixels, 4..256 each; height 0 = lightTileSize. Both defaults are 128 (they were
  /// 32): on the four bench scenes, 2 threads, the 2048^2 light passes take 13-31%
  /// less time at 128 than at 32 and the 1280 x 720 camera passes 0-10% less
  /// (bench/README.md, "one default tile per pass"). They are separate settings
  /// because the best tile is a property of the pass (its size and triangle density).
  /// Output bits do not depend on either tile.
  int lightTileSize = kDefaultLightTile;
  int lightTileHeight = 0;
  /// Sets the light passes' tile (height 0 or = width: square).
  void setLightTile(int width, int height = 0) {
    lightTileSize = width;
    lightTileHeight = height == width ? 0 : height;
  }
  /// Sets the camera and the light tiles to the same size (a tile sweep, `--tile-size`).
  void setAllTiles(int width, int height = 0) {
    setLightTile(width, height);
    tileSize = lightTileSize;
    tileHeight = lightTileHeight;
  }
  /// The raster settings these options give the camera pass and the light passes
  /// (their tile and the culling; the other fields at their defaults).
  [[nodiscard]] RasterConfig cameraRaster() const { return tiled(tileSize, tileHeight); }
  [[nodiscard]] RasterConfig lightRaster() const { return tiled(lightTileSize, lightTileHeight); }

 private:
  [[nodiscard]] RasterConfig tiled(int width, int height) const {
    RasterConfig c{width, cull, false};
    c.tileHeight = height;
    return c;
  }
};

/// Rows [first, end) of shard `index` of `count` over an image `height` rows high.
glm::ivec2 shardRows(int height, int index, int count);

/// Largest worker-thread count a run may ask for.
inline constexpr int kMaxThreads = 1024;

/// Throws an InputError option error (tile_size, threads, resolution, map_size,
/// scale) for a setting out of range.
void validateRenderOptions(const RenderOptions& options);

/// A run's peak memory, estimated before anything large is allocated, by part
/// (bytes). Parts: "loaded" (the process's resident memory when the estimate is
/// made: libraries and the loaded scene), "view samples", "frame buffers"
/// (visibility, colour and mask copies per light), "rasterizer", "world geometry",
/// "light maps", "algorithms" (ShadowAlgorithm::estimateMemory, summed over the
/// run's algorithm instances, which keep their buffers between frames), "outputs"
/// (the images and files being encoded), and whatever a front end adds.
struct MemoryEstimate {
  std::vector<std::pair<std::string, std::uint64_t>> parts;
  void add(const std::string& part, std::uint64_t bytes);
  [[nodiscard]] std::uint64_t total() const;
  /// "view samples 12 GiB, light maps 8.0 MiB, ..." (largest first).
  [[nodiscard]] std::string describe() const;
};

/// The estimate for rendering `scene` (at any of its frames: sizes do not animate)
/// with the run's options, once with each of `algorithms` (compare renders a ground
/// truth and every entry with one FrameRenderer).
MemoryEstimate estimateRunMemory(const Scene& scene, const RenderOptions& options,
                                 const std::vector<const ShadowAlgorithm*>& algorithms);

/// The run's memory limit: options.maxMemory, or defaultMemoryLimit() (core/memory.h).
std::uint64_t memoryLimit(const RenderOptions& options);

/// Throws the option error max_memory=<limit>: "the run needs about <total> (<parts>)..."
/// when estimate.total() exceeds limit.
void checkMemoryLimit(const MemoryEstimate& estimate, std::uint64_t limit);

/// The scene at `frame` with the options' overrides applied (camera resolution,
/// light map sizes). Throws InputError for a frame out of range.
Scene sceneForRun(const Scene& scene, int frame, const RenderOptions& options);

/// Wall-clock milliseconds. light_plan, light_raster, map_build and shadow are summed
/// over lights; light_plan is the algorithms' planning and refinement of their passes.
/// total leaves out the texel footprint (RenderOptions::texelFootprint), a measurement.
struct FrameTimings {
  double worldBuild = 0.0, viewRaster = 0.0, lightPlan = 0.0, lightRaster = 0.0, mapBuild = 0.0, shadow = 0.0,
         shade = 0.0, total = 0.0;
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
  LargeVector<float> visibility;         // V per pixel (huge pages: core/large_buffer.h)
  Counters counters;                     // the algorithm's counters
  SampleMasks masks;                     // when the algorithm produced them (else empty)
  std::vector<Aov> aovs;                 // when RenderOptions::aovs is set and the algorithm has any
  /// With RenderOptions::texelFootprint: per pixel, the side in pixels of the square
  /// with the screen area of one texel of the map that decides it (texelFootprintPixels,
  /// raster/footprint.h); 0 where no map does (background, outside every map, mapless
  /// algorithms). Else empty.
  std::vector<float> texelFootprint;
  double lightPlanMs = 0.0, lightRasterMs = 0.0, mapBuildMs = 0.0, shadowMs = 0.0;
};

struct FrameOutput {
  int frame = 0;
  Scene scene;  // the scene evaluated at `frame`, overrides applied
  WorldGeometry world;
  RasterView camera;
  ViewSampleBuffer view;
  RasterStats viewStats;
  std::vector<LightOutput> lights;  // one per scene light
  LargeVector<glm::vec3> linearRgb;  // huge pages (core/large_buffer.h)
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
  /// algorithm cannot handle the scene, and Interrupted (core/interrupt.h) after
  /// SIGINT/SIGTERM; discard the renderer then. A non-empty `progressLabel` shows
  /// progress of each light's shadow pass on stderr.
  const FrameOutput& render(const Scene& scene, int frame, ShadowAlgorithm& algorithm,
                            const std::string& progressLabel = "");

  /// The output of the last render() call (valid until the next one).
  [[nodiscard]] const FrameOutput& last() const;
  [[nodiscard]] const RenderOptions& options() const;
  /// Worker threads actually used.
  [[nodiscard]] int threads() const;
  /// The raster settings of the camera pass.
  [[nodiscard]] RasterConfig rasterConfig() const;
  /// The run's raster settings for light passes (LightPassContext::raster): the
  /// light tile, the same culling.
  [[nodiscard]] RasterConfig lightRasterConfig() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace penumbra
