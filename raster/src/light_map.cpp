#include "penumbra/raster/light_map.h"

#include <algorithm>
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
    const float* d = tile.depth + static_cast<std::size_t>(y) * tile.stride;
    float* dst = out_.lsDepth.data() + out_.index(tile.x0, tile.y0 + y);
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
    std::memcpy(out_.triId.data() + out_.index(tile.x0, tile.y0 + y),
                tile.prim + static_cast<std::size_t>(y) * tile.stride,
                sizeof(std::uint32_t) * static_cast<std::size_t>(tile.width));
}

void renderLightMap(TileRasterizer& rasterizer, const RasterView& lightView, const WorldGeometry& world,
                    const RasterConfig& config, LightDepthMap& out, const LightMapPayloads& payloads) {
  renderLightMap(rasterizer, lightView, world.wsPositions, world.triangles, config, out, payloads);
}

void renderLightMap(TileRasterizer& rasterizer, const RasterView& lightView, std::span<const glm::vec3> wsPositions,
                    std::span<const glm::uvec3> triangles, const RasterConfig& config, LightDepthMap& out,
                    const LightMapPayloads& payloads) {
  out.view = lightView;
  out.window = PixelRect{0, 0, lightView.width, lightView.height};
  if (config.scissor) {
    // The same clamping as the rasterizer's, so every stored texel is resolved.
    out.window.x0 = std::clamp(config.scissor->x0, 0, lightView.width);
    out.window.x1 = std::clamp(config.scissor->x1, out.window.x0, lightView.width);
    out.window.y0 = std::clamp(config.scissor->y0, 0, lightView.height);
    out.window.y1 = std::clamp(config.scissor->y1, out.window.y0, lightView.height);
  }
  const std::size_t n = out.window.pixels();
  out.lsDepth.resize(n);
  out.triId.resize(payloads.triIds ? n : 0);
  LightDepthResolver depth(out);
  if (!payloads.triIds && payloads.extra.empty()) {
    rasterizer.draw(lightView, wsPositions, triangles, config, depth);
    return;
  }
  LightTriIdResolver tri(out);
  std::vector<TileResolver*> parts{&depth};
  if (payloads.triIds) parts.push_back(&tri);
  parts.insert(parts.end(), payloads.extra.begin(), payloads.extra.end());
  CompositeResolver all(parts);
  rasterizer.draw(lightView, wsPositions, triangles, config, all);
}

}  // namespace penumbra
