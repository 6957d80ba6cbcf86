// Tile-based software rasterizer, organised like a mobile tiled GPU.
//
//   1. Vertex transform to clip space (parallel over vertices).
//   2. Clipping and triangle setup (parallel over fixed chunks of triangles):
//      near plane, far plane, and a guard band of +-32768 pixels; triangles fully
//      outside the viewport are culled; optional back/front-face culling.
//   3. Binning: each triangle is appended to the list of every screen tile its
//      pixel bounds overlap, in submission order.
//   4. Per-tile rasterization: one task per tile owns a tile-local depth and
//      primitive-id buffer (at most 256x256; depth alone when the resolver reads no
//      ids, as a shadow map's does), rasterizes the tile's list in order,
//      then hands the finished tile to a TileResolver, which copies whatever it
//      needs into full-frame buffers (G-buffer, light map payloads, ...).
//
// Rasterization rules
//  * Vertices snap to 8 sub-pixel bits (1/256 px). Edge functions are evaluated
//    exactly in 64-bit integers at pixel centres (i + 0.5, j + 0.5).
//  * Fill rule: top-left (y down). A pixel centre exactly on an edge belongs to the
//    triangle only if that edge is a top edge (horizontal, interior below) or a left
//    edge (interior to its right), so triangles that share an edge cover each pixel
//    exactly once (watertight).
//  * Conservative mode covers every pixel whose closed square [i, i+1] x [j, j+1]
//    intersects the closed (snapped) triangle. This is exact: the separating-axis
//    test over the square's two axes (the bounding-box test) and the triangle's three
//    edge normals (each edge function shifted by half the pixel's extent along it).
//    Depth is the triangle's plane at the pixel centre clamped to the triangle's
//    depth range. Zero-area triangles cover nothing in either mode.
//  * Depth is float reversed depth d = z/w (see view.h): the test is d > stored, the
//    clear value is 0, and on equal depth the earlier-submitted triangle wins.
//    With RasterConfig::secondDepth the tile also keeps the second-nearest depth
//    (the largest d below the nearest one, or equal to it for a later triangle at the
//    same depth; 0 if the pixel has fewer than two fragments), for mid-point shadow
//    maps (Woo 1992), in the same pass: no re-rasterization. The one-layer path is a
//    separate instantiation of the tile loop and is not slowed by it. d is
//    evaluated per pixel from the triangle's screen-space plane with the same
//    expression in every tile, so results never depend on the tile size.
//  * Determinism: outputs are bit-identical for any thread count and tile size:
//    clipping/setup are per-triangle pure functions, bin order is submission order,
//    and each tile is written by exactly one task.
//  * SIMD: the depth loops run scalar, four pixels at a time (SSE2; also triangles
//    at most 8 pixels wide in the tile, whose every candidate pixel is edge-tested
//    in int32 when the edge values fit) or eight (AVX2: likewise for triangles at
//    most 32 pixels wide in the tile, and every span of the others), as
//    core/simd.h selects (PENUMBRA_SIMD). Every path does the same integer edge
//    tests and the same IEEE single-precision operations per pixel, so depth,
//    primitive ids and fragment counts are bit-identical across paths.
//
// Memory: every buffer is owned by the TileRasterizer and reused across draws, so
// drawing the same scene every frame does not allocate after the first frame.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/raster/view.h"

namespace penumbra {

inline constexpr std::uint32_t kNoPrim = 0xffffffffu;

enum class CullMode { None, Back, Front };  // front faces are counter-clockwise seen from the eye

/// A pixel rectangle [x0, x1) x [y0, y1) of an image.
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  [[nodiscard]] int width() const { return x1 - x0; }
  [[nodiscard]] int height() const { return y1 - y0; }
  [[nodiscard]] bool empty() const { return x1 <= x0 || y1 <= y0; }
  [[nodiscard]] std::size_t pixels() const {
    return empty() ? 0 : static_cast<std::size_t>(width()) * static_cast<std::size_t>(height());
  }
  [[nodiscard]] bool contains(int x, int y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
  friend bool operator==(const PixelRect&, const PixelRect&) = default;
};

/// The frame pipeline's default tile widths (square tiles), pixels: the camera
/// pass's and the light passes' (render/frame_renderer.h, RenderOptions, which says
/// how they were chosen). RasterConfig's own default stays 32.
inline constexpr int kDefaultViewTile = 128, kDefaultLightTile = 128;

struct RasterConfig {
  int tileSize = 32;              // tile width in pixels, 4..256 (and its height unless tileHeight is set)
  CullMode cull = CullMode::None;
  bool conservative = false;      // every pixel the triangle touches at all
  bool secondDepth = false;       // also keep the second-nearest depth (TileView::depth2)
  /// The scissor test (as in OpenGL): only pixels inside the rectangle (clamped to
  /// the image) are rasterized, and only the tiles meeting it are handed to the
  /// resolver, each clipped to it. Unset = the whole image. Coverage and depth of a
  /// pixel inside the scissor are the same as without it (tiles stay on the
  /// image's grid), so a scissored draw is the unscissored one restricted to it.
  std::optional<PixelRect> scissor;
  /// Tile height in pixels, 4..256; 0 (the default) = tileSize, square tiles.
  /// Non-square tiles (32x8 as in Intel's Masked Occlusion Culling, 64x16) give the
  /// same output bits as any other tile shape.
  int tileHeight = 0;

  [[nodiscard]] int tileWidth() const { return tileSize; }
  [[nodiscard]] int tileRows() const { return tileHeight ? tileHeight : tileSize; }
};

/// Triangles-per-tile histogram: bin 0 counts tiles with no triangle, bin k >= 1
/// tiles with [2^(k-1), 2^k - 1] triangles; the last bin is open (>= 2^(kTileHistogramBins-2)).
inline constexpr int kTileHistogramBins = 20;

/// What one draw did. Every integer is exact and identical for any thread count
/// (counted per tile by the tile's own task and summed in tile order after the
/// parallel loop); only the ms* fields and threadBusyMs are timings.
///
/// Triangle accounting (of set-up triangles; a triangle that needed clipping is
/// counted once in `clipped` and its pieces are counted below): without clipping,
///   trianglesIn = culledFrustum + culledFace + degenerate + culledNoPixel + trianglesBinned.
struct RasterStats {
  std::uint64_t trianglesIn = 0;
  std::uint64_t culledFace = 0;       // back/front-face culling
  std::uint64_t culledFrustum = 0;    // entirely outside one clip plane (input triangles)
  std::uint64_t clipped = 0;          // needed polygon clipping (near/far/guard band)
  std::uint64_t degenerate = 0;       // zero area after snapping
  std::uint64_t culledNoPixel = 0;    // covers no pixel centre of the image (or scissor): between pixel centres
  std::uint64_t trianglesBinned = 0;  // set-up triangles (after clipping) that reached a tile
  std::uint64_t binEntries = 0;       // (triangle, tile) pairs
  int width = 0, height = 0;          // the image, pixels
  int tilesX = 0, tilesY = 0;
  int tileWidth = 0, tileHeight = 0;  // pixels
  std::uint64_t tilesDrawn = 0;       // tiles rasterized and resolved (those meeting the scissor, else all)
  double overlapFactor = 0.0;         // binEntries / trianglesBinned (0 with no triangle binned)
  double meanTrisPerTile = 0.0;       // binEntries / (tilesX tilesY)
  std::uint32_t maxTrisPerTile = 0;
  /// Over the drawn tiles: the number of tiles whose bin holds n triangles, n in the
  /// power-of-two bins of kTileHistogramBins.
  std::uint64_t trisPerTileHistogram[kTileHistogramBins] = {};
  // Fragments: pixel centres covered by a binned triangle inside a drawn tile (each
  // one depth test), and the tests it won (nearest-layer writes). written / pixels
  // is the overdraw an immediate-mode GPU would pay in depth and colour writes.
  std::uint64_t fragmentsTested = 0, fragmentsWritten = 0;
  std::uint64_t maxTileFragments = 0;  // fragments tested in the busiest tile
  /// maxTileFragments / (fragmentsTested / tilesDrawn): the largest tile's work
  /// against the mean tile's (1 = even; 0 when nothing was tested).
  double tileImbalance = 0.0;
  std::uint64_t binBytes = 0;         // bytes of the bins: 8 per entry + tile offsets and counting cells
  std::uint64_t tileBufferBytes = 0;  // bytes of one tile's local buffers: depth [+ prim, unless the resolver
                                      // needs none] [+ depth2]
  // Wall-clock milliseconds per stage. Rasterization and resolve run interleaved
  // inside each tile task; their wall time is split in proportion to the
  // CPU time measured for each inside the tasks.
  double msTransformSetup = 0.0, msBinning = 0.0, msRaster = 0.0, msResolve = 0.0;
  /// Timings: per worker slot that ran tiles (in slot order), the summed time of its
  /// tile tasks in ms, and the tile stage's wall time msTileWall (= msRaster +
  /// msResolve of the same draw): busy / wall = 1 for a thread that never waited.
  std::vector<double> threadBusyMs;
  double msTileWall = 0.0;
};

/// A finished tile handed to a TileResolver (clipped to the scissor, if any).
/// Row-major, `stride` values per row.
struct TileView {
  int x0 = 0, y0 = 0;          // top-left pixel of the tile
  int width = 0, height = 0;   // may be smaller than the tile size at the image border
  int stride = 0;
  const float* depth = nullptr;          // reversed depth d, 0 where nothing was drawn
  const std::uint32_t* prim = nullptr;   // triangle index, kNoPrim where nothing was drawn; null when the
                                         // resolver keeps none (TileResolver::needsPrimitiveIds)
  const float* depth2 = nullptr;         // with RasterConfig::secondDepth: second-nearest d, 0 if none; else null
};

/// Receives finished tiles. resolveTile is called concurrently for distinct tiles
/// and must only write the pixels of the tile it is given.
class TileResolver {
 public:
  virtual ~TileResolver() = default;
  virtual void resolveTile(const TileView& tile) = 0;
  /// Whether resolveTile reads TileView::prim. A resolver that does not (depth
  /// only) is drawn by a pass that keeps no primitive ids: its tile buffer is depth
  /// alone (RasterStats::tileBufferBytes) and TileView::prim is null. Depth and the
  /// fragment counts do not depend on it.
  [[nodiscard]] virtual bool needsPrimitiveIds() const { return true; }
};

class TileRasterizer {
 public:
  TileRasterizer();
  ~TileRasterizer();
  TileRasterizer(const TileRasterizer&) = delete;
  TileRasterizer& operator=(const TileRasterizer&) = delete;

  /// Rasterizes `triangles` (indices into `wsPositions`) into `view`'s image and
  /// hands every tile of the image (of the scissor, if set) to `resolver`. Prim ids are indices into
  /// `triangles`. Runs in the calling thread's TBB arena.
  void draw(const RasterView& view, std::span<const glm::vec3> wsPositions,
            std::span<const glm::uvec3> triangles, const RasterConfig& config, TileResolver& resolver);

  [[nodiscard]] const RasterStats& stats() const { return stats_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  RasterStats stats_;
};

}  // namespace penumbra
