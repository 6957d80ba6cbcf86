// The one interface every shadow algorithm implements.
//
// Given the view samples, one light and that light's maps, an algorithm returns a
// visibility buffer: V in [0, 1] per camera pixel, where 1 means the whole light is
// visible (fully lit) and 0 means none of it is (umbra). Background pixels (no
// surface) must hold 1. Pixels outside the light's map frustum have no shadow
// information; map-based algorithms return 1 there.
//
// Threading: kernels are pure functions of their inputs. The only parallel loop
// shadow algorithms use is forEachRow below (TBB over image rows), so results
// never depend on the thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "penumbra/raster/light_map.h"
#include "penumbra/raster/view_samples.h"
#include "penumbra/shadows/params.h"
#include "penumbra/shadows/progress.h"

namespace penumbra {

/// What an algorithm sees once per frame, before any light.
struct FrameContext {
  const Scene& scene;  // evaluated at the frame
  const WorldGeometry& world;
  int frame = 0;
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
  [[nodiscard]] std::span<std::uint64_t> pixel(std::size_t p) {
    return {bits.data() + p * wordsPerPixel, static_cast<std::size_t>(wordsPerPixel)};
  }
  [[nodiscard]] std::span<const std::uint64_t> pixel(std::size_t p) const {
    return {bits.data() + p * wordsPerPixel, static_cast<std::size_t>(wordsPerPixel)};
  }
};

struct ShadowInputs {
  const ViewSampleBuffer& view;
  const RasterView& camera;
  const WorldGeometry& world;
  const Light& light;          // evaluated at the current frame
  std::size_t lightIndex = 0;
  const LightDepthMap& map;    // the light's depth map
  std::uint64_t seed = 0;      // base seed for any random numbers (see docs/architecture.md)
  Progress* progress = nullptr;  // optional; forEachRow advances it by one per row
};

class ShadowAlgorithm {
 public:
  virtual ~ShadowAlgorithm() = default;
  /// Once per frame, before the lights: per-frame set-up such as building or
  /// refitting an acceleration structure. Timed as part of `map_build`. Throws
  /// InputError if the algorithm cannot handle the scene.
  virtual void beginFrame(const FrameContext& /*frame*/) {}
  /// Map post-processing for this light (moments, prefiltered maps, ...), run after
  /// the light's map is rendered and timed separately as `map_build`.
  virtual void buildMaps(const ShadowInputs& /*in*/) {}
  /// Writes V for every pixel; `visibility` has view.width * view.height entries.
  virtual void computeVisibility(const ShadowInputs& in, std::span<float> visibility) = 0;
  /// Counters of the last computeVisibility call (e.g. rays traced), for stats.json.
  [[nodiscard]] virtual std::vector<std::pair<std::string, double>> counters() const { return {}; }
  /// Per-sample occlusion masks of the last computeVisibility call, when the
  /// algorithm produced them (e.g. reference with dump_masks=true).
  [[nodiscard]] virtual const SampleMasks* sampleMasks() const { return nullptr; }
};

struct AlgorithmInfo {
  std::string name;       // as given to --algo
  std::string summary;    // one line
  std::string reference;  // the paper it implements
  std::vector<ParamSpec> params;
  std::function<std::unique_ptr<ShadowAlgorithm>(const ParamSet&)> create;
};

/// All algorithms, in a fixed order.
const std::vector<AlgorithmInfo>& algorithmRegistry();
/// Throws InputError listing the known names if `name` is unknown.
const AlgorithmInfo& findAlgorithm(const std::string& name);

/// An algorithm instance together with its effective parameters.
struct ConfiguredAlgorithm {
  const AlgorithmInfo* info = nullptr;
  ParamSet params;
  std::unique_ptr<ShadowAlgorithm> algorithm;
};
/// Creates `name` with `raw` parameters (key=value without the "name." prefix).
ConfiguredAlgorithm makeAlgorithm(const std::string& name,
                                  const std::vector<std::pair<std::string, std::string>>& raw);

/// Runs fn(y, rowSpan) for every image row in parallel; rowSpan is the row's slice
/// of `visibility`. This is the single level of parallelism for per-pixel kernels.
void forEachRow(const ViewSampleBuffer& view, std::span<float> visibility,
                const std::function<void(int y, std::span<float> row)>& fn, Progress* progress = nullptr);

}  // namespace penumbra
