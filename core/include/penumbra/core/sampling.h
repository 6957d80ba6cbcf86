// Sampling shared by every algorithm that answers "which light samples does this
// point see": the Embree reference (rt/), occlusion bitmaps and sample-based
// visibility (shadows/). Two things must agree bit for bit between them, so they are
// defined once, here:
//  * the light-sample sets, so that answers can be compared sample by sample;
//  * the horizon rule (below), so that all three occlude the same samples behind a
//    receiver's own tangent plane.
//
// Light-sample sets: the N points on a light's surface.
//
// A set is defined in the light's canonical square (u, v) in [0, 1)^2 and mapped to
// the emitter:
//   rect:  wsPos = centre + (u - 1/2) * width * right + (v - 1/2) * height * up
//   disk:  Shirley-Chiu concentric map of (u, v) to the unit disk, times the radius,
//          in the (right, up) plane; it preserves area, so uniform (u, v) strata
//          stay uniform by area.
//   point: every sample is the centre.
//   directional (a sun of angular diameter theta): the sample is a *direction*, the
//          unit vector towards the light through the point q of the concentric disk
//          of radius tan(theta / 2) in the tangent plane at unit distance:
//            omega = normalize(towards + q.x * right + q.y * up),
//          i.e. the disk map above applied to the sun's tangent plane. (Uniform in q,
//          not exactly in solid angle; for the sun's 0.53 degrees the two differ by
//          less than 1e-5 relative.) A directional sample is a point at infinity.
// `right` and `up` are the emitter's in-plane axes (the light's basis, scenes/scene.h). Sample i lies in stratum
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

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace penumbra {

enum class EmitterShape { Rect, Disk, Point, Directional };

/// A light's emitting surface in world space (scenes' Light::emitter() builds it).
struct Emitter {
  EmitterShape shape = EmitterShape::Point;
  glm::dvec3 wsCentre{0.0};                // unused for directional lights
  glm::dvec3 right{1, 0, 0}, up{0, 1, 0};  // unit in-plane axes
  glm::dvec2 size{0.0};  // rect: width along right, height along up; disk: x = radius;
                         // directional: x = tan(angular radius), the disk radius at unit distance
  glm::dvec3 wsToLight{0, 0, 1};  // directional only: unit direction towards the light (minus its travel direction)

  [[nodiscard]] bool directional() const { return shape == EmitterShape::Directional; }
};

/// The horizon rule. A light sample s is behind the tangent plane of a receiver at
/// p with unit geometric normal n (turned towards the camera) when
///     (n.x a.x + n.y a.y) + n.z a.z <= 0,   a = s - p,
/// in float, evaluated in exactly this order (-ffp-contract=off keeps it unfused).
/// Such a sample is occluded by the receiver itself, and no ray is traced for it.
/// For a directional light the sample is a direction omega (a point at infinity) and
/// a = omega: the rule is aboveHorizon(n, 0, omega), whose s - 0 is exact, so it is
/// the same expression in the same order.
[[nodiscard]] inline bool aboveHorizon(const glm::vec3& n, const glm::vec3& p, const glm::vec3& s) {
  const glm::vec3 a = s - p;
  return (n.x * a.x + n.y * a.y) + n.z * a.z > 0.0f;
}

#if defined(__SSE2__)
/// aboveHorizon for four samples (SoA x, y, z), lane k set when sample k is above;
/// the same IEEE operations in the same order as the scalar rule.
[[nodiscard]] inline __m128 aboveHorizon4(const glm::vec3& n, const glm::vec3& p, __m128 sx, __m128 sy, __m128 sz) {
  const __m128 h = _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(n.x), _mm_sub_ps(sx, _mm_set1_ps(p.x))),
                                         _mm_mul_ps(_mm_set1_ps(n.y), _mm_sub_ps(sy, _mm_set1_ps(p.y)))),
                              _mm_mul_ps(_mm_set1_ps(n.z), _mm_sub_ps(sz, _mm_set1_ps(p.z))));
  return _mm_cmpgt_ps(h, _mm_setzero_ps());
}
#endif

/// Sets bit i of `mask` (64 samples per word) for every sample i of the SoA arrays
/// (`count` samples; x, y, z padded to a multiple of 4) that is below the horizon.
void horizonMask(const glm::vec3& n, const glm::vec3& p, const float* x, const float* y, const float* z, int count,
                 std::span<std::uint64_t> mask);

enum class SamplePattern { Jittered, Grid, Centres };

struct LightSampleSettings {
  int count = 256;                       // N: 1, 16, 64, 128, 256, 1024 or 4096
  SamplePattern pattern = SamplePattern::Jittered;
  std::uint64_t seed = 0;
  bool rotatePerPixel = false;           // Cranley-Patterson rotation by a hash of the pixel
};

/// The supported counts N, ascending.
std::span<const int> supportedSampleCounts();
[[nodiscard]] bool isSupportedSampleCount(int count);
/// "jittered", "grid" or "centres"; false for anything else.
bool parseSamplePattern(const std::string& name, SamplePattern& out);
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
  /// applied when rotatePerPixel is set. `out` must hold count() entries. For a
  /// directional light these are the samples' unit directions towards the light.
  void worldPositions(const Emitter& light, std::uint64_t pixel, std::span<glm::vec3> out) const;
  /// Same, without rotation (the set shared by every pixel).
  [[nodiscard]] std::vector<glm::vec3> worldPositions(const Emitter& light) const;

  /// Maps a canonical (u, v) to the light's surface (directional: to the unit
  /// direction towards the light).
  static glm::dvec3 mapToLight(const Emitter& light, const glm::dvec2& uv);
  /// The same point in the light's plane coordinates: offsets along right and up
  /// from the light's centre, in scene units. Directional: the offsets q in the
  /// tangent plane at unit distance (tan units), omega ~ towards + q.x right + q.y up.
  static glm::dvec2 mapToLightPlane(const Emitter& light, const glm::dvec2& uv);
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
