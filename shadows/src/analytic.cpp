#include "penumbra/shadows/analytic.h"

#include "penumbra/shadows/registry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "penumbra/core/error.h"

namespace penumbra {

double unionArea(std::span<const AxisRect> rects) {
  std::vector<double> xs, zs;
  for (const auto& r : rects) {
    if (!(r.x1 > r.x0 && r.z1 > r.z0)) continue;
    xs.insert(xs.end(), {r.x0, r.x1});
    zs.insert(zs.end(), {r.z0, r.z1});
  }
  std::sort(xs.begin(), xs.end());
  std::sort(zs.begin(), zs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  zs.erase(std::unique(zs.begin(), zs.end()), zs.end());
  double area = 0.0;
  for (std::size_t i = 0; i + 1 < xs.size(); ++i)
    for (std::size_t j = 0; j + 1 < zs.size(); ++j) {
      const double cx = 0.5 * (xs[i] + xs[i + 1]), cz = 0.5 * (zs[j] + zs[j + 1]);
      for (const auto& r : rects)
        if (cx > r.x0 && cx < r.x1 && cz > r.z0 && cz < r.z1) {
          area += (xs[i + 1] - xs[i]) * (zs[j + 1] - zs[j]);
          break;
        }
    }
  return area;
}

double analyticVisibility(const AxisRect& light, std::span<const AxisRect> occluders, const glm::dvec3& p) {
  if (!(p.y < light.y)) return 0.0;  // at or above the light's plane: not lit
  std::vector<AxisRect> proj;
  proj.reserve(occluders.size());
  for (const AxisRect& o : occluders) {
    if (!(o.y > p.y && o.y < light.y)) continue;
    const double s = (light.y - p.y) / (o.y - p.y);
    AxisRect r;
    r.x0 = std::max(light.x0, p.x + s * (o.x0 - p.x));
    r.x1 = std::min(light.x1, p.x + s * (o.x1 - p.x));
    r.z0 = std::max(light.z0, p.z + s * (o.z0 - p.z));
    r.z1 = std::min(light.z1, p.z + s * (o.z1 - p.z));
    if (r.x1 > r.x0 && r.z1 > r.z0) proj.push_back(r);
  }
  const double v = 1.0 - unionArea(proj) / light.area();
  return std::clamp(v, 0.0, 1.0);
}

namespace {

class Analytic final : public MaplessShadowAlgorithm {
 public:
  static bool supported(const Light& l) {
    const Basis b = l.basis();
    const bool axisAligned = (std::abs(std::abs(b.right.x) - 1.0) < 1e-9 || std::abs(std::abs(b.right.z) - 1.0) < 1e-9);
    return l.shape == LightShape::Rect && std::abs(l.wsNormal.y + 1.0f) <= 1e-6f && axisAligned;
  }
  static AxisRect lightRect(const Light& l) {
    const Basis b = l.basis();
    if (!supported(l))
      inputError("analytic: light '", l.name,
                 "' must be a rect light facing straight down (-y) with axis-aligned edges");
    const glm::dvec3 c(l.wsPosition);
    const glm::dvec3 half = glm::abs(b.right) * (0.5 * l.size.x) + glm::abs(b.up) * (0.5 * l.size.y);
    return {c.x - half.x, c.x + half.x, c.z - half.z, c.z + half.z, c.y};
  }

  void beginFrame(const FrameContext& f) override {
    // Named by the scene file and the light's place in it, as every scene error is.
    for (std::size_t i = 0; i < f.scene.lights.size(); ++i)
      if (!supported(f.scene.lights[i]))
        fileError(f.scene.path.empty() ? f.scene.name : f.scene.path.string(), "/lights/" + std::to_string(i),
                  "the analytic truth needs a rect light facing straight down (-y) with axis-aligned edges; '",
                  f.scene.lights[i].name, "' is a ", f.scene.lights[i].typeName(),
                  f.scene.lights[i].shape == LightShape::Rect ? " light facing elsewhere or turned" : " light");
    const WorldGeometry& w = f.world;
    const std::size_t nObj = f.scene.objects.size();
    rects_.assign(nObj, AxisRect{});
    std::vector<double> lo(nObj * 2, std::numeric_limits<double>::max()), hi(nObj * 2, -std::numeric_limits<double>::max());
    std::vector<double> areaSum(nObj, 0.0), height(nObj, std::numeric_limits<double>::quiet_NaN());
    std::vector<bool> ok(nObj, true);
    for (std::size_t t = 0; t < w.triangles.size(); ++t) {
      const std::uint32_t o = w.triObject[t];
      const glm::uvec3 tri = w.triangles[t];
      for (int k = 0; k < 3; ++k) {
        const glm::dvec3 v(w.wsPositions[tri[k]]);
        if (std::isnan(height[o])) height[o] = v.y;
        if (v.y != height[o]) ok[o] = false;
        lo[o * 2] = std::min(lo[o * 2], v.x);
        hi[o * 2] = std::max(hi[o * 2], v.x);
        lo[o * 2 + 1] = std::min(lo[o * 2 + 1], v.z);
        hi[o * 2 + 1] = std::max(hi[o * 2 + 1], v.z);
      }
      const glm::dvec3 a(w.wsPositions[tri.x]), b(w.wsPositions[tri.y]), c(w.wsPositions[tri.z]);
      areaSum[o] += 0.5 * glm::length(glm::cross(b - a, c - a));
    }
    for (std::size_t o = 0; o < nObj; ++o) {
      AxisRect& r = rects_[o];
      r = {lo[o * 2], hi[o * 2], lo[o * 2 + 1], hi[o * 2 + 1], height[o]};
      // The triangles must tile their bounding rectangle exactly once.
      if (!ok[o] || std::abs(areaSum[o] - r.area()) > 1e-9 * std::max(1.0, r.area()))
        inputError("analytic: object '", f.scene.objects[o].name,
                   "' is not a horizontal axis-aligned rectangle; analytic visibility applies only to scenes "
                   "built from such rectangles under a rect light facing -y (the built-in `analytic` scenes)");
    }
  }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const AxisRect light = lightRect(in.light);
    forEachRow(
        in.view, vis,
        [&](int y, std::span<float> row) {
          for (int x = 0; x < in.view.width; ++x) {
            const ViewSample& s = in.view.at(x, y);
            if (!s.covered()) {
              row[x] = 1.0f;
              continue;
            }
            if (s.wsGeomNormal.y <= 0.0f) {
              row[x] = 0.0f;  // faces away from the light
              continue;
            }
            const glm::dvec3 p(s.wsPos.x, rects_[s.objectId].y, s.wsPos.z);
            row[x] = static_cast<float>(analyticVisibility(light, rects_, p));
          }
        },
        in.progress);
  }

 private:
  std::vector<AxisRect> rects_;  // one per object
};

}  // namespace

AlgorithmInfo analyticAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "analytic";
  info.summary = "exact visibility of a -y facing rect light over axis-aligned parallel rectangles";
  info.reference = "closed-form projected-area visibility; union area by coordinate compression";
  info.lights = kAreaLights;  // rect lights facing -y only (checked in beginFrame)
  info.create = [](const ParamSet&) -> std::unique_ptr<ShadowAlgorithm> { return std::make_unique<Analytic>(); };
  return info;
}

}  // namespace penumbra
