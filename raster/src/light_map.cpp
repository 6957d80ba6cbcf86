#include "penumbra/raster/light_map.h"

#include <algorithm>
#include <cstring>
#include <vector>

#include "penumbra/core/error.h"

namespace penumbra {

namespace {
/// Linear depths of one row of a General view's tile. Along a texel's line the world
/// point is h / h.w with h = Minv (nx, ny, d, 1) = H(nx, ny) + c2 d, so its depth is
/// (F . (H + c2 d).xyz) / (H + c2 d).w - F . eye: two affine functions per texel
/// instead of a 4 x 4 product (the same value up to rounding as viewDepthAt).
void generalDepthRow(const RasterView& v, int x0, int y, int count, const float* d, float* dst) {
  const glm::dmat4& m = v.worldFromClip;
  const glm::dvec3 F = v.basis.forward;
  const double ny = 1.0 - 2.0 * (y + 0.5) / v.height;
  const glm::dvec4 row = m[1] * ny + m[3];  // H at nx = 0
  const double numRow = glm::dot(F, glm::dvec3(row)), numX = glm::dot(F, glm::dvec3(m[0])),
               numD = glm::dot(F, glm::dvec3(m[2]));
  const double denRow = row.w, denX = m[0].w, denD = m[2].w, eye = glm::dot(F, v.wsEye);
  for (int i = 0; i < count; ++i) {
    if (!(d[i] > 0.0f)) {
      dst[i] = std::numeric_limits<float>::infinity();
      continue;
    }
    const double nx = 2.0 * (x0 + i + 0.5) / v.width - 1.0;
    const double num = numRow + numX * nx + numD * d[i], den = denRow + denX * nx + denD * d[i];
    dst[i] = static_cast<float>(num / den - eye);
  }
}
}  // namespace

void LightDepthResolver::resolveTile(const TileView& tile) {
  const RasterView& v = out_.view;
  if (v.kind == ProjectionKind::General) {
    for (int y = 0; y < tile.height; ++y)
      generalDepthRow(v, tile.x0, tile.y0 + y, tile.width, tile.depth + static_cast<std::size_t>(y) * tile.stride,
                      out_.lsDepth.data() + static_cast<std::size_t>(tile.y0 + y) * v.width + tile.x0);
    return;
  }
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

void LightSecondDepthResolver::resolveTile(const TileView& tile) {
  PENUMBRA_CHECK(tile.depth2 != nullptr, "second depth requested but the pass kept none");
  const RasterView& v = out_.view;
  for (int y = 0; y < tile.height; ++y) {
    const float* d = tile.depth2 + static_cast<std::size_t>(y) * tile.stride;
    float* dst = out_.lsDepth2.data() + static_cast<std::size_t>(tile.y0 + y) * v.width + tile.x0;
    if (v.kind == ProjectionKind::General) {
      generalDepthRow(v, tile.x0, tile.y0 + y, tile.width, d, dst);
      continue;
    }
    // The first layer's float expressions (LightDepthResolver), so equal d give equal depths.
    const float nearF = static_cast<float>(v.nearPlane), farF = static_cast<float>(v.farPlane),
                rangeF = static_cast<float>(v.farPlane - v.nearPlane);
    const bool perspective = v.kind == ProjectionKind::Perspective;
    for (int x = 0; x < tile.width; ++x)
      dst[x] = !(d[x] > 0.0f) ? std::numeric_limits<float>::infinity() : perspective ? nearF / d[x] : farF - d[x] * rangeF;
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
  out.lsDepth2.resize(config.secondDepth ? n : 0);
  LightDepthResolver depth(out);
  if (!payloads.triIds && payloads.extra.empty() && !config.secondDepth) {
    rasterizer.draw(lightView, wsPositions, triangles, config, depth);
    return;
  }
  LightTriIdResolver tri(out);
  LightSecondDepthResolver second(out);
  std::vector<TileResolver*> parts{&depth};
  if (payloads.triIds) parts.push_back(&tri);
  if (config.secondDepth) parts.push_back(&second);
  parts.insert(parts.end(), payloads.extra.begin(), payloads.extra.end());
  CompositeResolver all(parts);
  rasterizer.draw(lightView, wsPositions, triangles, config, all);
}

}  // namespace penumbra
