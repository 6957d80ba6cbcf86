#include "penumbra/render/shading.h"

#include <algorithm>
#include <cmath>

#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"

namespace penumbra {

namespace {

float emitterTerm(const Light& l, const glm::vec3& fromLight) {
  const float c = glm::dot(fromLight, l.wsNormal);
  switch (l.shape) {
    case LightShape::Rect:
    case LightShape::Disk: return std::max(0.0f, c);
    case LightShape::Point:
      if (l.spotFovDeg > 0.0f) return c >= std::cos(glm::radians(0.5f * l.spotFovDeg)) ? 1.0f : 0.0f;
      return c > 0.0f ? 1.0f : 0.0f;
    case LightShape::Directional: return 1.0f;  // lights every point (from -wsNormal)
  }
  return 0.0f;
}

}  // namespace

void shadeFrame(const Scene& scene, const ViewSampleBuffer& view, std::span<const std::span<const float>> visibility,
                LargeVector<glm::vec3>& rgb) {
  PENUMBRA_CHECK(visibility.size() == scene.lights.size(), "visibility buffers ", visibility.size(), " lights ",
                 scene.lights.size());
  const std::size_t n = static_cast<std::size_t>(view.width) * view.height;
  rgb.resize(n);
  parallelFor(0, static_cast<std::size_t>(view.height), 1, [&](std::size_t yy) {
    const int y = static_cast<int>(yy);
    for (int x = 0; x < view.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * view.width + x;
      const ViewSample& s = view.samples[i];
      if (!s.covered()) {
        rgb[i] = scene.background;
        continue;
      }
      glm::vec3 sum(scene.ambient);
      for (std::size_t li = 0; li < scene.lights.size(); ++li) {
        const Light& l = scene.lights[li];
        if (l.directional()) {
          const float lambert = std::max(0.0f, -glm::dot(s.wsNormal, l.wsNormal));
          sum += l.intensity * (lambert * visibility[li][i]);
          continue;
        }
        const glm::vec3 d = l.wsPosition - s.wsPos;
        const float len = glm::length(d);
        if (!(len > 0.0f)) continue;
        const glm::vec3 toLight = d / len;
        const float lambert = std::max(0.0f, glm::dot(s.wsNormal, toLight));
        sum += l.intensity * (lambert * emitterTerm(l, -toLight) * visibility[li][i]);
      }
      rgb[i] = scene.objects[s.objectId].albedo * sum;
    }
  });
}

void unshadowedLuminance(const Scene& scene, const ViewSampleBuffer& view, std::size_t light, std::vector<float>& out) {
  PENUMBRA_CHECK(light < scene.lights.size(), "light ", light, " of ", scene.lights.size());
  const Light& l = scene.lights[light];
  const float y = 0.2126f * l.intensity.x + 0.7152f * l.intensity.y + 0.0722f * l.intensity.z;
  out.assign(view.samples.size(), 0.0f);
  parallelFor(0, view.samples.size(), 4096, [&](std::size_t i) {
    const ViewSample& s = view.samples[i];
    if (!s.covered()) return;
    const glm::vec3 d = l.wsPosition - s.wsPos;
    const float len = glm::length(d);
    if (!(len > 0.0f)) return;
    const glm::vec3 toLight = d / len;
    out[i] = y * std::max(0.0f, glm::dot(s.wsNormal, toLight)) * emitterTerm(l, -toLight);
  });
}

std::uint8_t linearToSrgb8(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  const float s = v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
  return static_cast<std::uint8_t>(std::lround(s * 255.0f));
}

}  // namespace penumbra
