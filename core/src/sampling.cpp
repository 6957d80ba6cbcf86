#include "penumbra/core/sampling.h"

#include <array>
#include <cmath>
#include <numbers>

#include "penumbra/core/error.h"
#include "penumbra/core/random.h"

namespace penumbra {

namespace {
constexpr std::uint64_t kPixelRotation = 0xffffffffull;  // "sample index" used for the per-pixel rotation
}

constexpr std::array<int, 7> kCounts = {1, 16, 64, 128, 256, 1024, 4096};

std::span<const int> supportedSampleCounts() { return kCounts; }

bool isSupportedSampleCount(int count) {
  for (int n : kCounts)
    if (count == n) return true;
  return false;
}

bool parseSamplePattern(const std::string& name, SamplePattern& out) {
  if (name == "jittered") out = SamplePattern::Jittered;
  else if (name == "grid") out = SamplePattern::Grid;
  else if (name == "centres") out = SamplePattern::Centres;
  else return false;
  return true;
}

void horizonMask(const glm::vec3& n, const glm::vec3& p, const float* x, const float* y, const float* z, int count,
                 std::span<std::uint64_t> mask) {
  int i = 0;
#if defined(__SSE2__)
  for (; i + 4 <= count; i += 4) {
    const __m128 above = aboveHorizon4(n, p, _mm_loadu_ps(x + i), _mm_loadu_ps(y + i), _mm_loadu_ps(z + i));
    const std::uint64_t below = static_cast<std::uint64_t>(_mm_movemask_ps(above)) ^ 0xfull;
    mask[static_cast<std::size_t>(i) >> 6] |= below << (i & 63);
  }
#endif
  for (; i < count; ++i)
    if (!aboveHorizon(n, p, {x[i], y[i], z[i]})) mask[static_cast<std::size_t>(i) >> 6] |= 1ull << (i & 63);
}

const char* samplePatternName(SamplePattern p) {
  switch (p) {
    case SamplePattern::Jittered: return "jittered";
    case SamplePattern::Grid: return "grid";
    case SamplePattern::Centres: return "centres";
  }
  return "?";
}

LightSampleSet::LightSampleSet(const LightSampleSettings& s, std::size_t lightIndex)
    : settings_(s), lightIndex_(lightIndex) {
  PENUMBRA_CHECK(isSupportedSampleCount(s.count), "light-sample count ", s.count);
  if (s.count == 128) {
    cols_ = 16;
    rows_ = 8;
  } else {
    cols_ = rows_ = static_cast<int>(std::lround(std::sqrt(static_cast<double>(s.count))));
  }
  const int kx = cols_, ky = rows_;
  const std::uint64_t L = lightIndex;
  gridU_.resize(kx);
  gridV_.resize(ky);
  // Grid pattern: one jitter per column (dimension 2) and per row (dimension 3).
  const bool grid = s.pattern == SamplePattern::Grid;
  for (int c = 0; c < kx; ++c)
    gridU_[c] = (static_cast<float>(c) + (grid ? randomFloat(s.seed, 0, L, static_cast<std::uint64_t>(c), 2) : 0.5f)) /
                static_cast<float>(kx);
  for (int r = 0; r < ky; ++r)
    gridV_[r] = (static_cast<float>(r) + (grid ? randomFloat(s.seed, 0, L, static_cast<std::uint64_t>(r), 3) : 0.5f)) /
                static_cast<float>(ky);
  uv_.resize(static_cast<std::size_t>(kx) * ky);
  for (int i = 0; i < kx * ky; ++i) {
    const int col = i % kx, row = i / kx;
    glm::vec2 uv;
    if (s.pattern == SamplePattern::Jittered) {
      uv.x = (static_cast<float>(col) + randomFloat(s.seed, 0, L, static_cast<std::uint64_t>(i), 0)) / static_cast<float>(kx);
      uv.y = (static_cast<float>(row) + randomFloat(s.seed, 0, L, static_cast<std::uint64_t>(i), 1)) / static_cast<float>(ky);
    } else {
      uv = {gridU_[col], gridV_[row]};
    }
    if (s.count == 1) uv = {0.5f, 0.5f};  // N = 1 is the light's centre
    uv_[i] = uv;
  }
}

std::uint64_t LightSampleSet::signature() const {
  return hashCombine(static_cast<std::uint64_t>(settings_.count), static_cast<std::uint64_t>(settings_.pattern),
                     settings_.seed, settings_.rotatePerPixel ? 1 : 0, lightIndex_);
}

namespace {
/// Shirley & Chiu 1997, concentric mapping of [0, 1)^2 to the unit disk (area
/// preserving), as polar (r, phi); r may be negative (the map's convention).
glm::dvec2 concentricPolar(const glm::dvec2& uv) {
  const double a = 2.0 * uv.x - 1.0, bb = 2.0 * uv.y - 1.0;
  double r = 0.0, phi = 0.0;
  if (a == 0.0 && bb == 0.0) {
    r = 0.0;
  } else if (std::abs(a) > std::abs(bb)) {
    r = a;
    phi = std::numbers::pi / 4.0 * (bb / a);
  } else {
    r = bb;
    phi = std::numbers::pi / 2.0 - std::numbers::pi / 4.0 * (a / bb);
  }
  return {r, phi};
}
/// The disk of radius `radius` (the expression order of the original disk map).
glm::dvec2 concentricDisk(const glm::dvec2& uv, double radius) {
  const glm::dvec2 rp = concentricPolar(uv);
  const double R = radius * rp.x;
  return {R * std::cos(rp.y), R * std::sin(rp.y)};
}
}  // namespace

glm::dvec2 LightSampleSet::mapToLightPlane(const Emitter& light, const glm::dvec2& uv) {
  if (light.directional()) return concentricDisk(uv, light.size.x);
  const glm::dvec3 p = mapToLight(light, uv) - light.wsCentre;
  return {glm::dot(p, light.right), glm::dot(p, light.up)};
}

glm::dvec3 LightSampleSet::mapToLight(const Emitter& light, const glm::dvec2& uv) {
  const Emitter& b = light;
  const glm::dvec3 c = light.wsCentre;
  switch (light.shape) {
    case EmitterShape::Rect:
      return c + b.right * ((uv.x - 0.5) * light.size.x) + b.up * ((uv.y - 0.5) * light.size.y);
    case EmitterShape::Disk: {
      const glm::dvec2 q = concentricDisk(uv, light.size.x);
      return c + b.right * q.x + b.up * q.y;
    }
    case EmitterShape::Point: return c;
    case EmitterShape::Directional: {
      const glm::dvec2 q = concentricDisk(uv, light.size.x);
      return glm::normalize(light.wsToLight + b.right * q.x + b.up * q.y);
    }
  }
  return c;
}

void LightSampleSet::worldPositions(const Emitter& light, std::uint64_t pixel, std::span<glm::vec3> out) const {
  PENUMBRA_CHECK(out.size() == uv_.size(), "out ", out.size(), " samples ", uv_.size());
  glm::vec2 rot(0.0f);
  if (settings_.rotatePerPixel) {
    rot.x = randomFloat(settings_.seed, pixel, lightIndex_, kPixelRotation, 0);
    rot.y = randomFloat(settings_.seed, pixel, lightIndex_, kPixelRotation, 1);
  }
  for (std::size_t i = 0; i < uv_.size(); ++i) {
    glm::vec2 uv = uv_[i] + rot;
    uv -= glm::floor(uv);
    out[i] = glm::vec3(mapToLight(light, glm::dvec2(uv)));
  }
}

std::vector<glm::vec3> LightSampleSet::worldPositions(const Emitter& light) const {
  std::vector<glm::vec3> out(uv_.size());
  for (std::size_t i = 0; i < uv_.size(); ++i) out[i] = glm::vec3(mapToLight(light, glm::dvec2(uv_[i])));
  return out;
}

}  // namespace penumbra
