// `hard`: hard shadow mapping, the minimal algorithm (docs/adding-an-algorithm.md
// walks through this file). The method and its bias are documented with the kernel
// in penumbra/shadows/hard.h.
#include "penumbra/shadows/hard.h"

#include <cmath>
#include <limits>

#include "penumbra/shadows/registry.h"

namespace penumbra {

double slopeTangent(const ViewSample& s, const RasterView& lv, double cosThetaToLight) {
  const glm::dvec3 n(s.wsGeomNormal);
  double c;
  if (lv.kind == ProjectionKind::Orthographic) {
    c = std::abs(glm::dot(n, lv.basis.forward));
  } else if (lv.kind == ProjectionKind::Perspective) {
    const glm::dvec3 toEye = lv.wsEye - glm::dvec3(s.wsPos);  // (the expression the bias always used)
    const double dist = glm::length(toEye);
    c = dist > 0.0 ? std::abs(glm::dot(n, toEye) / dist) : 1.0;
  } else {
    c = std::abs(cosThetaToLight);
  }
  return c > 0.0 ? std::sqrt(std::max(0.0, 1.0 - c * c)) / c : std::numeric_limits<double>::infinity();
}

float hardShadowVisibility(const ViewSample& s, const LightCentre& light, const LightDepthMap& map,
                           const HardShadowParams& p) {
  if (!s.covered()) return 1.0f;
  const glm::dvec3 wsPos(s.wsPos);
  const glm::dvec3 toLight = light.toLight(wsPos);
  const double dist = glm::length(toLight);
  const double cosTheta = dist > 0.0 ? glm::dot(glm::dvec3(s.wsGeomNormal), toLight) / dist : 1.0;
  if (cosTheta <= 0.0) return 0.0f;
  const RasterView& lv = map.view;
  const glm::dvec3 ls = lv.project(wsPos);  // (ssX, ssY, lsDepth)
  if (!lv.inDepthRange(wsPos)) return 1.0f;
  if (!(ls.x >= 0.0 && ls.x < lv.width && ls.y >= 0.0 && ls.y < lv.height)) return 1.0f;
  const int tx = static_cast<int>(ls.x), ty = static_cast<int>(ls.y);
  const double tanTheta = slopeTangent(s, lv, cosTheta);
  const double bias =
      lv.texelWorldSize(wsPos) * (p.constantBias + p.slopeBias * std::min(tanTheta, static_cast<double>(p.maxSlope)));
  return ls.z - bias <= map.depthAt(tx, ty) ? 1.0f : 0.0f;
}

namespace {

// The default light-pass plan (one map from the light's settings) is what hard
// shadows need, so only computeVisibility is overridden.
class HardShadows final : public ShadowAlgorithm {
 public:
  explicit HardShadows(const HardShadowParams& p) : p_(p) {}
  [[nodiscard]] AlgorithmMemory estimateMemory(const MemoryEstimateContext& ctx) const override {
    return {ctx.allMaps(), false, 0, 0};  // reads the map only
  }
  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const LightCentre light = in.light.centre();
    forEachRow(in.view, vis, [&](int y, std::span<float> row) {
      for (int x = 0; x < in.view.width; ++x) row[x] = hardShadowVisibility(in.view.at(x, y), light, in.map(), p_);
    });
  }

 private:
  HardShadowParams p_;
};

}  // namespace

AlgorithmInfo hardAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "hard";
  info.summary = "hard shadow mapping, nearest texel, constant + slope-scaled bias";
  info.reference = "L. Williams, Casting curved shadows on curved surfaces, SIGGRAPH 1978";
  info.params = {
      {"bias", ParamType::Float, "0.5", "texels", "constant depth bias, in texel footprints at the receiver", {}, 0.0, 1e4},
      {"slope_bias", ParamType::Float, "1", "texels", "slope-scaled bias: texel footprints per unit tan(theta)", {}, 0.0, 1e4},
      {"max_slope", ParamType::Float, "10", "", "clamp on tan(theta) in the slope term", {}, 0.0, 1e6},
  };
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    HardShadowParams p;
    p.constantBias = static_cast<float>(ps.getFloat("bias"));
    p.slopeBias = static_cast<float>(ps.getFloat("slope_bias"));
    p.maxSlope = static_cast<float>(ps.getFloat("max_slope"));
    return std::make_unique<HardShadows>(p);
  };
  return info;
}

}  // namespace penumbra
