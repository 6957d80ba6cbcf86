// The one interface every shadow algorithm implements.
//
// Given the view samples, one light and the light-space maps it asked for, an
// algorithm returns a visibility buffer: V in [0, 1] per camera pixel, where 1 means
// the whole light is visible (fully lit) and 0 means none of it is (umbra).
// Background pixels (no surface) must hold 1. Pixels outside every map's frustum
// have no shadow information; map-based algorithms return 1 there.
//
// Lifecycle, per frame (render/frame_renderer.h runs it; nothing else should):
//   beginFrame(frame)                            once, before the lights
//   for each light:
//     planLightPasses(light, camera, view, ...)  which light-space maps to rasterize
//     <the pipeline rasterizes each planned pass into a LightDepthMap>
//     refineLightPasses(..., maps so far)        more passes after looking at the maps
//     <rasterized, and refine asked again, until it plans none> (adaptive maps)
//     buildMaps(inputs)                          payloads from those maps (timed as map_build)
//     computeVisibility(inputs, V)               the shadow pass (timed as shadow)
//
// The pipeline owns the rasterizer, the thread pool and all timing. An algorithm
// decides *what* is rasterized (views, resolutions, raster settings, payloads) but
// never rasterizes or times anything itself, so every algorithm's map cost is
// measured the same way. The default plan is one pass from the light's map settings
// (LightMapSettings in scenes/scene.h, after the run's map-size override); an
// algorithm that reads no map (Embree rays, analytic visibility) plans none and is
// charged nothing for it, and a cascaded method plans one pass per cascade. A pass
// may also draw the algorithm's own triangles instead of the scene (LightPass::
// geometry), from any view: projection shadows draw their shadow polygons from the
// camera onto the receiver planes, scissored to the shadows' screen bounds.
//
// Threading: kernels are pure functions of their inputs. Per-pixel work runs through
// forEachRow below, and anything else through core/parallel.h; an algorithm never
// starts threads of its own, so results never depend on the thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "penumbra/core/counters.h"
#include "penumbra/core/error.h"
#include "penumbra/core/progress.h"
#include "penumbra/raster/light_map.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/shadows/params.h"

namespace penumbra {

/// What an algorithm sees once per frame, before any light.
struct FrameContext {
  const Scene& scene;  // evaluated at the frame, with the run's overrides applied
  const WorldGeometry& world;
  int frame = 0;
  std::uint64_t seed = 0;  // the run's base seed, as in ShadowInputs::seed
};

/// Per-sample occlusion of one light: for pixel p, bit i of the words
/// [p * wordsPerPixel, (p + 1) * wordsPerPixel) is 1 when light sample i is
/// occluded (64 samples per word, sample i in word i / 64, bit i % 64). Background
/// pixels have no bits set.
struct SampleMasks {
  int width = 0, height = 0, samples = 0, wordsPerPixel = 0;
  std::uint64_t sampleSet = 0;  // LightSampleSet::signature(): masks compare only if equal
  std::vector<std::uint64_t> bits;

  void resize(int w, int h, int n) {
    width = w;
    height = h;
    samples = n;
    wordsPerPixel = (n + 63) / 64;
    bits.assign(static_cast<std::size_t>(w) * h * wordsPerPixel, 0ull);
  }
  [[nodiscard]] bool empty() const { return bits.empty(); }
  [[nodiscard]] std::span<std::uint64_t> pixel(std::size_t p) {
    return {bits.data() + p * wordsPerPixel, static_cast<std::size_t>(wordsPerPixel)};
  }
  [[nodiscard]] std::span<const std::uint64_t> pixel(std::size_t p) const {
    return {bits.data() + p * wordsPerPixel, static_cast<std::size_t>(wordsPerPixel)};
  }
};

/// Triangles a pass draws instead of the scene: world-space positions and index
/// triples into them. The pass's map then holds, per texel, the depth of and
/// (with triIds) the index into `triangles` of the nearest of them.
struct PassGeometry {
  std::vector<glm::vec3> wsPositions;
  std::vector<glm::uvec3> triangles;
};

/// One pass an algorithm asks the pipeline to rasterize for a light.
struct LightPass {
  std::string label = "map";  // names the pass in stats.json ("map", "cascade 0", ...)
  RasterView view;            // usually light-space; its width x height is the map's resolution
  RasterConfig raster;        // tile size, culling, coverage, second depth layer and scissor of this pass
  bool triIds = false;        // also keep the nearest triangle of every texel (LightDepthMap::triId)
  /// null: the pass draws the scene (WorldGeometry), as every shadow map does. Set:
  /// it draws these triangles instead, e.g. shadow polygons seen from the camera.
  /// Such a pass is not a map of the scene, so the frustum rule (pixels outside
  /// every map are lit) is not about it.
  std::shared_ptr<const PassGeometry> geometry;
};

/// What an algorithm may look at when it plans a light's passes.
struct LightPassContext {
  const Light& light;  // at the frame; its map settings include the run's map-size override
  std::size_t lightIndex = 0;
  const RasterView& camera;
  const ViewSampleBuffer& view;  // the camera's view samples (rendered before any light pass)
  const WorldGeometry& world;
  const RasterConfig& raster;    // the run's raster settings for light passes (the light tile, culling)
  std::span<const LightDepthMap> rendered = {};  // refineLightPasses only: the passes rendered so far
  /// The camera pass's raster settings (its tile), for passes drawn in the camera's
  /// image (projection shadows) rather than from the light.
  RasterConfig cameraRaster = {};
};

/// The default plan: one pass of the light's own map (makeLightView) with the run's
/// raster settings. A directional light's map is orthographic, fitted to the
/// receivers (its map's `fit`: the covered view samples, with a margin of 4 texels,
/// or the scene's bounds) and extruded towards the light to the scene's bounds
/// (makeDirectionalView).
LightPass defaultLightPass(const LightPassContext& ctx);

/// World positions of the covered view samples, in pixel order (the receivers that
/// light views are fitted to).
std::vector<glm::dvec3> coveredPositions(const ViewSampleBuffer& view);

/// Light types an algorithm supports (AlgorithmInfo::lights): area lights (rect,
/// disk), point lights (spot, point) and directional lights (suns).
enum LightTypes : unsigned { kAreaLights = 1u, kPointLights = 2u, kDirectionalLights = 4u, kAllLights = 7u };
/// "area, point and directional", for messages and documentation.
std::string lightTypesText(unsigned types);
/// Throws a one-line InputError if a light of `frame` is of a type not in `types`:
/// "<algorithm>: light '<name>' is a <type> light; <algorithm> supports <list> lights".
void requireLightTypes(const FrameContext& frame, const std::string& algorithm, unsigned types);

struct ShadowInputs {
  const ViewSampleBuffer& view;
  const RasterView& camera;
  const WorldGeometry& world;
  const Light& light;                   // evaluated at the current frame
  std::size_t lightIndex = 0;
  std::span<const LightDepthMap> maps;  // the planned passes, rendered, in plan order
  std::uint64_t seed = 0;               // base seed for any random numbers (docs/architecture.md)
  Progress* progress = nullptr;         // optional; forEachRow advances it by one per row

  /// The first (for most algorithms the only) planned map.
  [[nodiscard]] const LightDepthMap& map() const {
    PENUMBRA_CHECK(!maps.empty(), "the algorithm read a light map but planned no light pass");
    return maps[0];
  }
};

/// An arbitrary output variable: a named per-pixel intermediate buffer that shows
/// *why* an algorithm gets a pixel wrong (PCSS's average blocker depth and filter
/// width, VSM's variance, afsm's pair tests). One value per camera pixel, NaN where
/// it does not apply (background, outside the map, not computed).
struct Aov {
  std::string name;         // snake_case, unique per algorithm ("blocker_depth")
  std::string unit;         // "scene units", "texels", "" ...
  std::string description;  // one line
  std::vector<float> values;
};

/// What a run's memory estimate knows before anything is rendered (the scene at
/// frame 0 with the run's overrides): see ShadowAlgorithm::estimateMemory.
struct MemoryEstimateContext {
  int viewWidth = 0, viewHeight = 0;              // camera pixels
  std::uint64_t triangles = 0, vertices = 0;      // world geometry
  std::vector<glm::ivec2> lightMaps;              // per light: its map's width x height (LightMapSettings)

  [[nodiscard]] std::uint64_t pixels() const { return static_cast<std::uint64_t>(viewWidth) * viewHeight; }
  /// Texels of the largest light map, and of all of them.
  [[nodiscard]] std::uint64_t largestMap() const;
  [[nodiscard]] std::uint64_t allMaps() const;
};

/// An algorithm's part of a run's peak memory.
struct AlgorithmMemory {
  /// Texels of the light maps the pipeline rasterizes for it per frame, over all
  /// lights (they are all kept in the frame's LightOutputs), and whether they keep
  /// triangle ids (4 more bytes per texel).
  std::uint64_t mapTexels = 0;
  bool triIds = false;
  /// 64-bit words per pixel of per-sample masks the algorithm returns from
  /// sampleMasks(), which the pipeline copies into every light's LightOutput.
  std::uint64_t maskWords = 0;
  /// Bytes the algorithm itself holds at its peak: payloads, prefilter scratch,
  /// tables, pyramids, per-sample masks, acceleration structures. Buffers reused
  /// from light to light count once, at the largest light.
  std::uint64_t bytes = 0;
};

class ShadowAlgorithm {
 public:
  /// This algorithm's part of the run's memory, for the estimate that refuses runs
  /// over the memory limit before they allocate (render/frame_renderer.h,
  /// estimateRunMemory; docs/cli.md --max-memory). Estimate from above, within a
  /// factor of about 1.5: too low lets a run die of std::bad_alloc half-way, too
  /// high refuses runs that fit. The default suits a map-based algorithm that keeps
  /// two float images per texel of its largest map (a payload and a scratch copy)
  /// and plans the default passes (one map per light); MaplessShadowAlgorithm's
  /// default plans no map and holds nothing. Override it when an algorithm holds
  /// more (summed-area tables, masks, ray-tracing structures) or plans other passes.
  [[nodiscard]] virtual AlgorithmMemory estimateMemory(const MemoryEstimateContext& ctx) const {
    return {ctx.allMaps(), false, 0, 8 * ctx.largestMap()};
  }

  virtual ~ShadowAlgorithm() = default;
  /// Once per frame, before the lights: per-frame set-up such as building or
  /// refitting an acceleration structure. Timed as part of `map_build`. Throws
  /// InputError if the algorithm cannot handle the scene.
  virtual void beginFrame(const FrameContext& /*frame*/) {}
  /// The light-space passes this algorithm needs for one light (default: one, from
  /// the light's map settings). Must be a pure function of the context, the
  /// algorithm's parameters and what beginFrame computed for this frame (projection
  /// shadows build their polygons there, where it is timed). An empty list means no
  /// map is drawn for this light.
  [[nodiscard]] virtual std::vector<LightPass> planLightPasses(const LightPassContext& ctx) const {
    return {defaultLightPass(ctx)};
  }
  /// Further passes after the planned ones are rendered (ctx.rendered holds every
  /// pass of this light so far, in order): asked again after each round until it
  /// returns none. For methods that refine where the maps show they must (adaptive
  /// shadow maps). Must be a pure function of the context and the parameters. The
  /// default plans no refinement.
  [[nodiscard]] virtual std::vector<LightPass> refineLightPasses(const LightPassContext& /*ctx*/) const { return {}; }
  /// Map post-processing for this light (moments, prefiltered maps, pyramids...),
  /// run after the planned maps are rendered and timed separately as `map_build`.
  virtual void buildMaps(const ShadowInputs& /*in*/) {}
  /// Writes V for every pixel; `visibility` has view.width * view.height entries.
  virtual void computeVisibility(const ShadowInputs& in, std::span<float> visibility) = 0;
  /// Counters of the last computeVisibility call (e.g. rays traced), for stats.json.
  [[nodiscard]] virtual Counters counters() const { return {}; }
  /// Per-sample occlusion masks of the last computeVisibility call, when the
  /// algorithm produced them (e.g. reference with dump_masks=true).
  [[nodiscard]] virtual const SampleMasks* sampleMasks() const { return nullptr; }
  /// AOVs: the pipeline calls enableAovs(true) before a frame when they are wanted;
  /// aovs() then returns the last computeVisibility call's buffers. Computing them
  /// must not change the visibility.
  virtual void enableAovs(bool /*on*/) {}
  [[nodiscard]] virtual std::span<const Aov> aovs() const { return {}; }
  /// The map (index into in.maps) whose texels decide each pixel, -1 where none does
  /// (background, outside every map), for the texel-footprint metric. Default: the
  /// first map, in plan order, whose frustum holds the receiver. Algorithms that
  /// select maps otherwise (cascades by depth, adaptive pages by level) override it.
  virtual void mapOfPixels(const ShadowInputs& in, std::span<std::int32_t> mapIndex) const;
  /// Structured output of the last frame, for data that is not a flat counter (the
  /// shadow entities of projection shadows: outlines, bounds, velocities, tiers).
  /// Called once per frame after the last light; stats.json writes it as
  /// `algorithm_report`. null (the default) writes nothing.
  [[nodiscard]] virtual nlohmann::json frameReport() const;
};

/// An algorithm plans no light passes: every other default. Algorithms that read no
/// map (reference, afsm, analytic) derive from this.
class MaplessShadowAlgorithm : public ShadowAlgorithm {
 public:
  [[nodiscard]] std::vector<LightPass> planLightPasses(const LightPassContext&) const override { return {}; }
  [[nodiscard]] AlgorithmMemory estimateMemory(const MemoryEstimateContext&) const override { return {}; }
};

/// Runs fn(y, rowSpan) for every image row in parallel; rowSpan is the row's slice
/// of `visibility`. This is the single level of parallelism for per-pixel kernels.
void forEachRow(const ViewSampleBuffer& view, std::span<float> visibility,
                const std::function<void(int y, std::span<float> row)>& fn, Progress* progress = nullptr);

}  // namespace penumbra
