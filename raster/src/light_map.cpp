#include "penumbra/raster/light_map.h"

#include <vector>

namespace penumbra {

void LightDepthResolver::resolveTile(const TileView& tile) {
  const RasterView& v = out_.view;
  constexpr float kEmpty = std::numeric_limits<float>::infinity();
  for (int y = 0; y < tile.height; ++y) {
    const std::size_t row = static_cast<std::size_t>(tile.y0 + y) * v.width + tile.x0;
    const float* d = tile.depth + static_cast<std::size_t>(y) * tile.stride;
    const std::uint32_t* p = tile.prim + static_cast<std::size_t>(y) * tile.stride;
    float* dst = out_.lsDepth.data() + row;
    std::uint32_t* tri = out_.triId.data() + row;
    for (int x = 0; x < tile.width; ++x) {
      dst[x] = p[x] == kNoPrim ? kEmpty : static_cast<float>(v.viewDepthFromD(d[x]));
      tri[x] = p[x];
    }
  }
}

void renderLightMap(TileRasterizer& rasterizer, const RasterView& lightView, const WorldGeometry& world,
                    const RasterConfig& config, LightDepthMap& out, std::span<TileResolver* const> extraPayloads) {
  out.view = lightView;
  const std::size_t n = static_cast<std::size_t>(lightView.width) * lightView.height;
  out.lsDepth.resize(n);
  out.triId.resize(n);
  LightDepthResolver depth(out);
  if (extraPayloads.empty()) {
    rasterizer.draw(lightView, world.wsPositions, world.triangles, config, depth);
    return;
  }
  std::vector<TileResolver*> parts{&depth};
  parts.insert(parts.end(), extraPayloads.begin(), extraPayloads.end());
  CompositeResolver all(parts);
  rasterizer.draw(lightView, world.wsPositions, world.triangles, config, all);
}

}  // namespace penumbra
