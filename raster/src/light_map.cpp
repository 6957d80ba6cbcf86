#include "penumbra/raster/light_map.h"

#include <cstring>
#include <vector>

namespace penumbra {

void LightDepthResolver::resolveTile(const TileView& tile) {
  const RasterView& v = out_.view;
  const bool perspective = v.kind == ProjectionKind::Perspective;
  const float nearF = static_cast<float>(v.nearPlane);
  const float farF = static_cast<float>(v.farPlane), rangeF = static_cast<float>(v.farPlane - v.nearPlane);
  constexpr float kEmpty = std::numeric_limits<float>::infinity();
  for (int y = 0; y < tile.height; ++y) {
    const std::size_t row = static_cast<std::size_t>(tile.y0 + y) * v.width + tile.x0;
    const float* d = tile.depth + static_cast<std::size_t>(y) * tile.stride;
    float* dst = out_.lsDepth.data() + row;
    // Branch-free loops so the compiler vectorises them. Empty texels have d = 0:
    // near / 0 is +inf in IEEE arithmetic, which is exactly the empty value.
    if (perspective) {
      for (int x = 0; x < tile.width; ++x) dst[x] = nearF / d[x];
    } else {
      for (int x = 0; x < tile.width; ++x) dst[x] = d[x] > 0.0f ? farF - d[x] * rangeF : kEmpty;
    }
  }
}

void LightTriIdResolver::resolveTile(const TileView& tile) {
  for (int y = 0; y < tile.height; ++y)
    std::memcpy(out_.triId.data() + static_cast<std::size_t>(tile.y0 + y) * out_.view.width + tile.x0,
                tile.prim + static_cast<std::size_t>(y) * tile.stride,
                sizeof(std::uint32_t) * static_cast<std::size_t>(tile.width));
}

void renderLightMap(TileRasterizer& rasterizer, const RasterView& lightView, const WorldGeometry& world,
                    const RasterConfig& config, LightDepthMap& out, const LightMapPayloads& payloads) {
  out.view = lightView;
  const std::size_t n = static_cast<std::size_t>(lightView.width) * lightView.height;
  out.lsDepth.resize(n);
  out.triId.resize(payloads.triIds ? n : 0);
  LightDepthResolver depth(out);
  if (!payloads.triIds && payloads.extra.empty()) {
    rasterizer.draw(lightView, world.wsPositions, world.triangles, config, depth);
    return;
  }
  LightTriIdResolver tri(out);
  std::vector<TileResolver*> parts{&depth};
  if (payloads.triIds) parts.push_back(&tri);
  parts.insert(parts.end(), payloads.extra.begin(), payloads.extra.end());
  CompositeResolver all(parts);
  rasterizer.draw(lightView, world.wsPositions, world.triangles, config, all);
}

}  // namespace penumbra
