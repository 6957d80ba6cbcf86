#include "penumbra/rt/light_samples.h"

#include <cmath>
#include <numbers>

#include "penumbra/rt/random.h"
#include "penumbra/scenes/error.h"

namespace penumbra {

namespace {
constexpr std::uint64_t kPixelRotation = 0xffffffffull;  // "sample index" used for the per-pixel rotation
}

void validateSampleCount(int count, const std::string& context) {
  for (int n : {1, 16, 64, 128, 256, 1024, 4096})
    if (count == n) return;
  inputError(context, ": light-sample count must be 1, 16, 64, 128, 256, 1024 or 4096, got ", count);
}

SamplePattern parseSamplePattern(const std::string& name) {
  if (name == "jittered") return SamplePattern::Jittered;
  if (name == "grid") return SamplePattern::Grid;
  if (name == "centres") return SamplePattern::Centres;
  inputError("sample pattern '", name, "': expected jittered, grid or centres");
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
  validateSampleCount(s.count, "light samples");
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

glm::dvec2 LightSampleSet::mapToLightPlane(const Light& light, const glm::dvec2& uv) {
  const glm::dvec3 p = mapToLight(light, uv) - glm::dvec3(light.wsPosition);
  const Basis b = light.basis();
  return {glm::dot(p, b.right), glm::dot(p, b.up)};
}

glm::dvec3 LightSampleSet::mapToLight(const Light& light, const glm::dvec2& uv) {
  const Basis b = light.basis();
  const glm::dvec3 c(light.wsPosition);
  switch (light.shape) {
    case LightShape::Rect:
      return c + b.right * ((uv.x - 0.5) * light.size.x) + b.up * ((uv.y - 0.5) * light.size.y);
    case LightShape::Disk: {
      // Shirley & Chiu 1997, concentric mapping (area preserving).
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
      const double R = light.size.x * r;
      return c + b.right * (R * std::cos(phi)) + b.up * (R * std::sin(phi));
    }
    case LightShape::Point: return c;
  }
  return c;
}

void LightSampleSet::worldPositions(const Light& light, std::uint64_t pixel, std::span<glm::vec3> out) const {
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

std::vector<glm::vec3> LightSampleSet::worldPositions(const Light& light) const {
  std::vector<glm::vec3> out(uv_.size());
  for (std::size_t i = 0; i < uv_.size(); ++i) out[i] = glm::vec3(mapToLight(light, glm::dvec2(uv_[i])));
  return out;
}

}  // namespace penumbra
