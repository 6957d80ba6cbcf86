#include "penumbra/raster/light_map.h"

#include <cstring>
#include <vector>

#include "penumbra/core/error.h"

namespace penumbra {

namespace {
/// Linear depth of texel (x, y) of a General view from its reversed depth d.
inline float generalDepth(const RasterView& v, int x, int y, float d) {
  if (!(d > 0.0f)) return std::numeric_limits<float>::infinity();
  return static_cast<float>(v.viewDepthAt(x + 0.5, y + 0.5, d));
}
}  // namespace

void LightDepthResolver::resolveTile(const TileView& tile) {
  const RasterView& v = out_.view;
  if (v.kind == ProjectionKind::General) {
    for (int y = 0; y < tile.height; ++y) {
      const float* d = tile.depth + static_cast<std::size_t>(y) * tile.stride;
      float* dst = out_.lsDepth.data() + static_cast<std::size_t>(tile.y0 + y) * v.width + tile.x0;
      for (int x = 0; x < tile.width; ++x) dst[x] = generalDepth(v, tile.x0 + x, tile.y0 + y, d[x]);
    }
    return;
  }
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

void LightSecondDepthResolver::resolveTile(const TileView& tile) {
  PENUMBRA_CHECK(tile.depth2 != nullptr, "second depth requested but the pass kept none");
  const RasterView& v = out_.view;
  for (int y = 0; y < tile.height; ++y) {
    const float* d = tile.depth2 + static_cast<std::size_t>(y) * tile.stride;
    float* dst = out_.lsDepth2.data() + static_cast<std::size_t>(tile.y0 + y) * v.width + tile.x0;
    for (int x = 0; x < tile.width; ++x) {
      if (!(d[x] > 0.0f)) dst[x] = std::numeric_limits<float>::infinity();
      else if (v.kind == ProjectionKind::General) dst[x] = generalDepth(v, tile.x0 + x, tile.y0 + y, d[x]);
      else dst[x] = static_cast<float>(v.viewDepthFromD(d[x]));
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
  out.lsDepth2.resize(config.secondDepth ? n : 0);
  LightDepthResolver depth(out);
  if (!payloads.triIds && payloads.extra.empty() && !config.secondDepth) {
    rasterizer.draw(lightView, world.wsPositions, world.triangles, config, depth);
    return;
  }
  LightTriIdResolver tri(out);
  LightSecondDepthResolver second(out);
  std::vector<TileResolver*> parts{&depth};
  if (payloads.triIds) parts.push_back(&tri);
  if (config.secondDepth) parts.push_back(&second);
  parts.insert(parts.end(), payloads.extra.begin(), payloads.extra.end());
  CompositeResolver all(parts);
  rasterizer.draw(lightView, world.wsPositions, world.triangles, config, all);
}

}  // namespace penumbra
