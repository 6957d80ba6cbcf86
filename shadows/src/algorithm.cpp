#include "penumbra/shadows/algorithm.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"

namespace penumbra {

// Margin of a fitted directional map: the filtered methods' kernels (up to the study's
// 7 x 7 prefilter plus a bilinear tap, 4 texels) stay inside the map at its border,
// where clamped texels would otherwise bias the mean depth on sloped receivers.
constexpr double kDirectionalMarginTexels = 4.0;

LightPass defaultLightPass(const LightPassContext& ctx) {
  LightPass p;
  p.label = "map";
  if (ctx.light.directional() && ctx.light.map.fit == MapFit::View)
    p.view = makeDirectionalView(ctx.light, ctx.world, coveredPositions(ctx.view), ctx.light.map.width,
                                 ctx.light.map.height, kDirectionalMarginTexels);
  else
    p.view = makeLightView(ctx.light, ctx.world);
  p.raster = ctx.raster;
  return p;
}

std::uint64_t MemoryEstimateContext::largestMap() const {
  std::uint64_t m = 0;
  for (const auto& s : lightMaps) m = std::max<std::uint64_t>(m, static_cast<std::uint64_t>(s.x) * s.y);
  return m;
}

std::uint64_t MemoryEstimateContext::allMaps() const {
  std::uint64_t m = 0;
  for (const auto& s : lightMaps) m += static_cast<std::uint64_t>(s.x) * s.y;
  return m;
}

std::vector<glm::dvec3> coveredPositions(const ViewSampleBuffer& view) {
  std::vector<glm::dvec3> out;
  out.reserve(view.samples.size());
  for (const ViewSample& s : view.samples)
    if (s.covered()) out.emplace_back(s.wsPos);
  return out;
}

std::string lightTypesText(unsigned types) {
  std::vector<std::string> names;
  if (types & kAreaLights) names.emplace_back("area (rect, disk)");
  if (types & kPointLights) names.emplace_back("point (spot, point)");
  if (types & kDirectionalLights) names.emplace_back("directional");
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i)
    s += (i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + names[i];
  return s;
}

void requireLightTypes(const FrameContext& frame, const std::string& algorithm, unsigned types) {
  for (const Light& l : frame.scene.lights) {
    const unsigned t = l.directional() ? kDirectionalLights : l.shape == LightShape::Point ? kPointLights : kAreaLights;
    if (!(types & t))
      inputError(algorithm, ": light '", l.name, "' is a ", l.typeName(), " light; ", algorithm, " supports ",
                 lightTypesText(types), " lights");
  }
}

void ShadowAlgorithm::mapOfPixels(const ShadowInputs& in, std::span<std::int32_t> mapIndex) const {
  const std::size_t n = in.view.samples.size();
  PENUMBRA_CHECK(mapIndex.size() == n, "mapIndex ", mapIndex.size(), " pixels ", n);
  parallelFor(0, n, 4096, [&](std::size_t p) {
    const ViewSample& s = in.view.samples[p];
    mapIndex[p] = -1;
    if (!s.covered()) return;
    const glm::dvec3 ws(s.wsPos);
    for (std::size_t m = 0; m < in.maps.size(); ++m) {
      const RasterView& v = in.maps[m].view;
      if (!v.inDepthRange(ws)) continue;
      const glm::dvec3 q = v.project(ws);
      if (q.x >= 0.0 && q.x < v.width && q.y >= 0.0 && q.y < v.height) {
        mapIndex[p] = static_cast<std::int32_t>(m);
        return;
      }
    }
  });
}
nlohmann::json ShadowAlgorithm::frameReport() const { return nullptr; }

void forEachRow(const ViewSampleBuffer& view, std::span<float> visibility,
                const std::function<void(int y, std::span<float> row)>& fn, Progress* progress) {
  PENUMBRA_CHECK(visibility.size() == static_cast<std::size_t>(view.width) * view.height, "visibility size ",
                 visibility.size(), " for ", view.width, "x", view.height);
  parallelFor(0, static_cast<std::size_t>(view.height), 1, [&](std::size_t y) {
    fn(static_cast<int>(y), visibility.subspan(y * view.width, view.width));
    if (progress) progress->advance(1);
  });
}

}  // namespace penumbra
