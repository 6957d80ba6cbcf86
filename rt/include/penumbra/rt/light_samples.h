// Light-sample sets: the N points on a light's surface that every sampling
// algorithm (the Embree reference, occlusion bitmaps, sample-based visibility)
// shares, so that their answers can be compared light sample by light sample.
//
// A set is defined in the light's canonical square (u, v) in [0, 1)^2 and mapped to
// the emitter:
//   rect:  wsPos = centre + (u - 1/2) * width * right + (v - 1/2) * height * up
//   disk:  Shirley-Chiu concentric map of (u, v) to the unit disk, times the radius,
//          in the (right, up) plane; it preserves area, so uniform (u, v) strata
//          stay uniform by area.
//   point: every sample is the centre.
// `right` and `up` are the light's basis (scene.h). Sample i lies in stratum
// (i mod kx, i div kx) of a kx x ky grid: kx = ky = sqrt(N) for square counts, and
// 16 x 8 for N = 128.
//
// Patterns (all stratified, all deterministic):
//   jittered: one uniform point per stratum; u and v both depend on (i, j).
//   grid:     u depends only on the column and v only on the row (each column and
//             row jittered once), so the set is a tensor product of two 1-D sets.
//             Occlusion bitmaps use this to turn a rectangle into two range masks.
//   centres:  stratum centres, no randomness.
// The jitter is a pure function of (seed, light index, sample index, dimension).
// An optional per-pixel Cranley-Patterson rotation (u, v) -> frac((u, v) + r(pixel))
// decorrelates pixels; it is off by default because it makes the set per-pixel.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/scenes/scene.h"

namespace penumbra {

enum class SamplePattern { Jittered, Grid, Centres };

struct LightSampleSettings {
  int count = 256;                       // N: 1, 16, 64, 128, 256, 1024 or 4096
  SamplePattern pattern = SamplePattern::Jittered;
  std::uint64_t seed = 0;
  bool rotatePerPixel = false;           // Cranley-Patterson rotation by a hash of the pixel
};

/// Throws InputError unless N is one of the supported counts.
void validateSampleCount(int count, const std::string& context);
SamplePattern parseSamplePattern(const std::string& name);  // "jittered", "grid", "centres"
const char* samplePatternName(SamplePattern p);

class LightSampleSet {
 public:
  LightSampleSet() = default;
  LightSampleSet(const LightSampleSettings& settings, std::size_t lightIndex);

  [[nodiscard]] int count() const { return static_cast<int>(uv_.size()); }
  [[nodiscard]] int columns() const { return cols_; }  // kx
  [[nodiscard]] int rows() const { return rows_; }     // ky
  [[nodiscard]] const LightSampleSettings& settings() const { return settings_; }
  /// Canonical (u, v) of sample i, before any per-pixel rotation.
  [[nodiscard]] std::span<const glm::vec2> uv() const { return uv_; }
  /// For the grid pattern: the u of column c and the v of row r.
  [[nodiscard]] std::span<const float> gridU() const { return gridU_; }
  [[nodiscard]] std::span<const float> gridV() const { return gridV_; }

  /// World positions of all samples on `light`, with the rotation of `pixel`
  /// applied when rotatePerPixel is set. `out` must hold count() entries.
  void worldPositions(const Light& light, std::uint64_t pixel, std::span<glm::vec3> out) const;
  /// Same, without rotation (the set shared by every pixel).
  [[nodiscard]] std::vector<glm::vec3> worldPositions(const Light& light) const;

  /// Maps a canonical (u, v) to the light's surface.
  static glm::dvec3 mapToLight(const Light& light, const glm::dvec2& uv);
  /// The same point in the light's plane coordinates: offsets along right and up
  /// from the light's centre, in scene units.
  static glm::dvec2 mapToLightPlane(const Light& light, const glm::dvec2& uv);
  /// Order-sensitive hash of (N, pattern, seed, rotation, light index): two sets with
  /// the same hash hold the same samples, so their masks can be compared bit by bit.
  [[nodiscard]] std::uint64_t signature() const;

 private:
  LightSampleSettings settings_;
  std::size_t lightIndex_ = 0;
  int cols_ = 1, rows_ = 1;
  std::vector<glm::vec2> uv_;
  std::vector<float> gridU_, gridV_;
};

}  // namespace penumbra
