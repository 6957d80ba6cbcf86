// The experiment layer's one run function, without file I/O: render a frame with
// an algorithm (repeat times, for timings), and measure the result against a
// ground truth. `penumbra render`, `compare`, `study`, the benchmarks and the
// tests all go through it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/eval/aliasing.h"
#include "penumbra/eval/metrics.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

/// Median and minimum of one timing over the repetitions of a run.
struct TimingStats {
  double median = 0.0, min = 0.0;
};
TimingStats timingStats(std::vector<double> values);

struct LightRun {
  std::string name;
  std::vector<float> visibility;
  SampleMasks masks;
  std::vector<Aov> aovs;
  Counters counters;
  std::vector<LightPassOutput> passes;
  std::vector<float> unshadowed;  // render/shading.h unshadowedLuminance, the combined-metric weights
  std::vector<float> texelFootprint;  // RenderOptions::texelFootprint: pixels per texel side, 0 where no map decides
  TimingStats shadowMs, mapBuildMs, lightPlanMs, lightRasterMs;
};

/// What one run produced (the first repetition's output; every repetition is
/// identical, only timings differ). The raster stats' stage times (viewStats.ms*,
/// each pass's stats.ms* and ms) are medians over the repetitions; their counters
/// are exact and the same in every repetition; threadBusyMs and msTileWall are the
/// first one's.
struct RunResult {
  int width = 0, height = 0;
  std::vector<std::uint8_t> covered;  // 1 where the camera sees a surface
  std::vector<std::uint8_t> receiver; // 1 where it sees a receiver plane (scenes.md); empty if the scene has none
  std::vector<LightRun> lights;
  RasterStats viewStats;
  TimingStats worldBuildMs, viewRasterMs, shadeMs, totalMs;
  /// Frame totals: every light's passes; begin-frame work (BVH refits) plus every
  /// light's map post-processing; every light's shadow pass.
  TimingStats lightRasterMs, mapBuildMs, shadowMs;
  /// Per repetition the sum of the three (every light's shadow work: what a shadow
  /// budget covers), then its median and minimum.
  TimingStats shadowStagesMs;
  double cpuUse = 0.0;     // process CPU time / wall time over the repetitions
  int threads = 0;         // worker threads used
  int repeat = 1;
  std::size_t triangles = 0;
};

/// Renders `frame` of `scene` with `algorithm` `repeat` times on `renderer`.
/// `progressLabel` non-empty shows progress on stderr. Throws InputError.
RunResult runRender(FrameRenderer& renderer, const Scene& scene, int frame, ShadowAlgorithm& algorithm, int repeat,
                    const std::string& progressLabel = "");

/// The ground truth of one frame, as the metrics need it.
struct TruthData {
  int width = 0, height = 0;
  std::vector<std::uint8_t> covered;
  std::vector<std::vector<float>> visibility;   // per light
  std::vector<SampleMasks> masks;               // per light; empty unless kept
  std::vector<std::vector<std::uint8_t>> overlap;  // per light: 1 where >= 2 occluders' shadows overlap; empty if not computed
  std::vector<std::vector<float>> weights;      // per light: unshadowed luminance (combined metric)
  std::vector<std::uint8_t> receiver;           // 1 on receiver-plane pixels; empty if the scene has none
};
/// The truth of run `r` (its visibility, coverage, masks, weights, receiver pixels)
/// into `t`, reusing `t`'s buffers' capacity.
void truthFrom(const RunResult& r, TruthData& t);

/// Temporal instability (eval/metrics.h) of each light between a cell's visibility `v`
/// and the previous frame's `vPrev` of its series, against their truths; empty when
/// the two frames differ in size or light count.
std::vector<double> temporalPerLight(const std::vector<std::vector<float>>& v,
                                     const std::vector<std::vector<float>>& vPrev, const TruthData& truth,
                                     const TruthData& truthPrev);

/// For each light, the pixels in the shadow of at least two distinct objects other
/// than the receiver's own: object k shadows pixel p when a segment from p (ray
/// origin offset as in rt/shadow_rays.h) to some sample of an `samples`-sample set
/// above p's horizon hits object k alone. Needs the FrameOutput of the truth run.
std::vector<std::vector<std::uint8_t>> overlapRegions(const FrameOutput& frame, int samples, std::uint64_t seed);

struct MetricSettings {
  float artifactThreshold = 0.1f;
  int artifactMinPixels = 4;
};

/// Metrics of one light.
struct LightMetrics {
  VisibilityMetrics m;
  ArtifactCount artifacts;
  std::optional<ErrorStats> overlap;      // when the truth has overlap regions
  std::optional<double> sampleAgreement;  // when both keep masks over the same samples
  AliasingMetrics aliasing;               // binary mismatch against the truth (no footprint: see renderMeta)
  std::optional<VisibilityMetrics> receiver;  // the same metrics over the receiver-plane pixels, when there are any
};
struct CellMetrics {
  std::vector<LightMetrics> lights;
  ErrorStats combined;  // the light-weighted visibility of all lights
};
CellMetrics evaluate(const RunResult& run, const TruthData& truth, const MetricSettings& settings);
/// The same from stored buffers (no masks: agreement stays empty).
CellMetrics evaluate(const std::vector<std::vector<float>>& visibility, const TruthData& truth,
                     const MetricSettings& settings);

}  // namespace penumbra
