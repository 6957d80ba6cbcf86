#include "penumbra/shadows/algorithm.h"

#include <nlohmann/json.hpp>

#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"

namespace penumbra {

LightPass defaultLightPass(const LightPassContext& ctx) {
  LightPass p;
  p.label = "map";
  p.view = makeLightView(ctx.light, ctx.world);
  p.raster = ctx.raster;
  return p;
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
