// Light-space maps (shadow maps), rendered with the same tiled rasterizer.
//
// Conventions
//  * Texel (i, j) covers [i, i+1) x [j, j+1) of the light's image and its centre is
//    (i + 0.5, j + 0.5); row 0 is the top row (the light's +up side).
//  * lsDepth is the *linear* depth of the nearest surface at the texel centre: its
//    distance from the light's plane along the light's forward axis, in scene units
//    (for perspective maps this is the view-space z, not the distance to the light
//    centre). A texel where nothing was drawn holds +infinity. General (warped,
//    cropped) views unproject each texel centre at its d (view.h).
//  * lsDepth2 (only when the pass's RasterConfig::secondDepth is set): the linear
//    depth of the second-nearest surface at the texel centre, +infinity where fewer
//    than two surfaces cover it (mid-point shadow maps).
//  * The payload is pluggable: renderLightMap runs extra TileResolvers on every
//    finished tile, so later algorithms can add channels (moments, ...) in the same
//    pass instead of re-rasterizing.
//  * A pass drawn with a scissor (RasterConfig::scissor) stores only the scissor's
//    texels: `window` is that rectangle of the image and the buffers hold
//    window.width() x window.height() values, row-major from the window's top-left.
//    Without a scissor the window is the whole image and the buffers are indexed
//    y * width() + x, as every map-based algorithm does. depthAt/triIdAt take image
//    coordinates inside the window in both cases.
//  * The view need not be a light's: the pipeline also draws passes of an
//    algorithm's own geometry from the camera (shadows/algorithm.h, LightPass).
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "penumbra/core/large_buffer.h"
#include "penumbra/raster/rasterizer.h"
#include "penumbra/raster/view.h"

namespace penumbra {

struct LightDepthMap {
  RasterView view;
  PixelRect window;                    // the stored texels: the whole image, or the pass's scissor within it
  LargeVector<float> lsDepth;          // window.width() * window.height(), row-major (the whole image: width * height)
  LargeVector<std::uint32_t> triId;    // nearest triangle per texel (kNoPrim if none); empty unless requested
  LargeVector<float> lsDepth2;         // second-nearest surface per texel (+inf if none); empty unless requested

  [[nodiscard]] int width() const { return view.width; }
  [[nodiscard]] int height() const { return view.height; }
  [[nodiscard]] std::size_t index(int x, int y) const {
    return static_cast<std::size_t>(y - window.y0) * static_cast<std::size_t>(window.width()) +
           static_cast<std::size_t>(x - window.x0);
  }
  /// (x, y) in image coordinates, inside `window`.
  [[nodiscard]] float depthAt(int x, int y) const { return lsDepth[index(x, y)]; }
  [[nodiscard]] std::uint32_t triIdAt(int x, int y) const { return triId[index(x, y)]; }
};

/// Writes lsDepth2 of each finished tile (needs TileView::depth2).
class LightSecondDepthResolver final : public TileResolver {
 public:
  explicit LightSecondDepthResolver(LightDepthMap& out) : out_(out) {}
  void resolveTile(const TileView& tile) override;
  [[nodiscard]] bool needsPrimitiveIds() const override { return false; }

 private:
  LightDepthMap& out_;
};

/// Writes lsDepth of each finished tile.
class LightDepthResolver final : public TileResolver {
 public:
  explicit LightDepthResolver(LightDepthMap& out) : out_(out) {}
  void resolveTile(const TileView& tile) override;
  [[nodiscard]] bool needsPrimitiveIds() const override { return false; }

 private:
  LightDepthMap& out_;
};

/// Optional payload: the nearest triangle id of each texel, into map.triId.
class LightTriIdResolver final : public TileResolver {
 public:
  explicit LightTriIdResolver(LightDepthMap& out) : out_(out) {}
  void resolveTile(const TileView& tile) override;

 private:
  LightDepthMap& out_;
};

/// Runs several resolvers on each tile, in order.
class CompositeResolver final : public TileResolver {
 public:
  explicit CompositeResolver(std::span<TileResolver* const> parts) : parts_(parts) {}
  void resolveTile(const TileView& tile) override {
    for (TileResolver* r : parts_) r->resolveTile(tile);
  }
  [[nodiscard]] bool needsPrimitiveIds() const override {
    return std::any_of(parts_.begin(), parts_.end(), [](const TileResolver* r) { return r->needsPrimitiveIds(); });
  }

 private:
  std::span<TileResolver* const> parts_;
};

struct LightMapPayloads {
  bool triIds = false;                        // also fill LightDepthMap::triId
  std::span<TileResolver* const> extra = {};  // further per-tile payloads, run after depth
};

/// Renders the light's depth map (and any extra payloads) for `lightView`; with
/// config.secondDepth also lsDepth2.
void renderLightMap(TileRasterizer& rasterizer, const RasterView& lightView, const WorldGeometry& world,
                    const RasterConfig& config, LightDepthMap& out, const LightMapPayloads& payloads = {});
/// The same for any triangles (indices into `wsPositions`): the map of a pass that
/// draws an algorithm's own geometry; triId then indexes `triangles`.
void renderLightMap(TileRasterizer& rasterizer, const RasterView& view, std::span<const glm::vec3> wsPositions,
                    std::span<const glm::uvec3> triangles, const RasterConfig& config, LightDepthMap& out,
                    const LightMapPayloads& payloads = {});

}  // namespace penumbra
