// Determinism: every product is bit-identical for any tile size and thread count,
// on a real mesh (the built-in `bunny` scene: the 69k-triangle Stanford bunny).
#include <gtest/gtest.h>

#include <array>
#include <string>

#include "penumbra/core/parallel.h"

#include "penumbra/raster/light_map.h"
#include "penumbra/shadows/registry.h"
#include "penumbra/render/frame_renderer.h"
#include "test_support.h"

namespace penumbra {
namespace {

struct Hashes {
  std::uint64_t view = 0, depth = 0, vis = 0, rgb = 0;
  bool operator==(const Hashes&) const = default;
};

template <typename T, typename A>
std::uint64_t hashVec(const std::vector<T, A>& v) {
  return fnv1a64(v.data(), v.size() * sizeof(T));
}

Hashes hashFrame(const FrameOutput& f) {
  Hashes h;
  h.view = hashVec(f.view.samples);
  for (const auto& l : f.lights) for (const auto& m : l.maps) h.depth = fnv1a64(m.lsDepth.data(), m.lsDepth.size() * sizeof(float), h.depth ^ 1);
  for (const auto& l : f.lights) h.vis ^= hashVec(l.visibility);
  h.rgb = hashVec(f.linearRgb);
  return h;
}

TEST(Determinism, FrameIsIdenticalAcrossTileSizesAndThreadCounts) {
  PENUMBRA_REQUIRE_MESHES();
  const Scene scene = loadScene(test::builtinScene("bunny"));
  ConfiguredAlgorithm hard = makeAlgorithm("hard", {});
  std::optional<Hashes> first;
  int covered = 0;
  // Counters that do not depend on the tile shape: the fragments a pass tests and
  // writes are the same pixels whatever tiles partition them.
  std::optional<std::array<std::uint64_t, 6>> firstCounts;
  for (int threads : {1, 2, 4})
    for (auto [tile, tileHeight] : {std::pair{4, 0}, {16, 0}, {32, 0}, {64, 0}, {256, 0}, {32, 8}, {64, 16}, {0, 0}}) {
      // Every pass at the same tile, then (tile 0) the camera and the light passes at
      // different ones.
      RenderOptions o;
      o.threads = threads;
      if (tile) {
        o.setAllTiles(tile, tileHeight);
      } else {
        o.tileSize = 16;
        o.lightTileSize = 64;
        o.lightTileHeight = 16;
      }
      FrameRenderer renderer(o);
      const FrameOutput& f = renderer.render(scene, 0, *hard.algorithm);
      const Hashes h = hashFrame(f);
      const RasterStats& ls = f.lights.at(0).passes.at(0).stats;
      // Each pass was drawn with its own setting's tile.
      EXPECT_EQ(f.viewStats.tileWidth, o.tileSize);
      EXPECT_EQ(ls.tileWidth, o.lightTileSize);
      EXPECT_EQ(ls.tileHeight, o.lightTileHeight ? o.lightTileHeight : o.lightTileSize);
      const std::array<std::uint64_t, 6> counts = {f.viewStats.fragmentsTested, f.viewStats.fragmentsWritten,
                                                   f.viewStats.trianglesBinned, ls.fragmentsTested,
                                                   ls.fragmentsWritten, ls.trianglesBinned};
      if (!first) {
        first = h;
        firstCounts = counts;
        for (const auto& s : f.view.samples) covered += s.covered();
        EXPECT_GT(counts[0], 0u);
        EXPECT_GT(counts[3], 0u);
        continue;
      }
      const std::string at = " at tile " + std::to_string(o.tileSize) + "x" + std::to_string(o.tileHeight ? o.tileHeight : o.tileSize) +
                             " (lights " + std::to_string(o.lightTileSize) + "x" +
                             std::to_string(o.lightTileHeight ? o.lightTileHeight : o.lightTileSize) + ")" +
                             " threads " + std::to_string(threads);
      EXPECT_EQ(h.view, first->view) << "view samples differ" << at;
      EXPECT_EQ(h.depth, first->depth) << "light depth differs" << at;
      EXPECT_EQ(h.vis, first->vis) << "visibility differs" << at;
      EXPECT_EQ(h.rgb, first->rgb) << "image differs" << at;
      EXPECT_EQ(counts, *firstCounts) << "fragment counters differ" << at;
    }
  EXPECT_EQ(covered, 640 * 480);  // the room encloses the camera: every pixel has a surface
}

/// The built-in bunny scene's world geometry and its first light's view at
/// lightSize x lightSize, and its camera view.
struct BunnyViews {
  WorldGeometry world;
  RasterView light, camera;
};
BunnyViews bunnyViews(int lightSize) {
  const Scene scene = loadScene(test::builtinScene("bunny"));
  BunnyViews b;
  buildWorldGeometry(scene.atFrame(0), b.world);
  b.light = makeLightView(scene.lights[0], b.world);
  b.light.width = b.light.height = lightSize;
  b.camera = makeCameraView(scene.camera, b.world);
  return b;
}

TEST(Determinism, ConservativeLightMapIsIdenticalAcrossTileSizesAndThreadCounts) {
  PENUMBRA_REQUIRE_MESHES();
  const BunnyViews bunny = bunnyViews(512);
  std::optional<test::DrawDigest> first;
  for (int threads : {1, 2, 4})
    for (auto [tile, tileHeight] : {std::pair{4, 0}, {16, 0}, {64, 0}, {256, 0}, {32, 8}, {64, 16}}) {
      ThreadPool arena(threads);
      test::DrawDigest h;
      RasterConfig cfg{tile, CullMode::None, true};  // (outside the lambda: clang 14 cannot capture bindings)
      cfg.tileHeight = tileHeight;
      arena.execute([&] { h = test::drawDigest(bunny.light, bunny.world.wsPositions, bunny.world.triangles, cfg); });
      if (!first) first = h;
      EXPECT_EQ(h.hash, first->hash) << "tile " << tile << " threads " << threads;
    }
}

TEST(Determinism, EverySimdPathGivesTheSameDepthPrimitivesAndCounters) {
  // The rasterizer's span loops run scalar, four pixels at a time (SSE2) or eight
  // (AVX2), and narrow triangles' per-pixel loop runs
  // scalar, on SSE2 (at most 8 pixels wide) or on AVX2 (at most 32) (core/simd.h). Every path must give the same depth bits, primitive
  // ids and fragment counts: the light view (mostly small bunny triangles, many
  // narrow) and the camera view (larger triangles, long spans), at a tile of 4
  // (every triangle narrow within a tile) and of 128.
  PENUMBRA_REQUIRE_MESHES();
  const BunnyViews bunny = bunnyViews(1024);
  for (const RasterView* view : std::array<const RasterView*, 2>{&bunny.light, &bunny.camera})
    for (int tile : {4, 128})
      test::expectSameDigestOnEverySimdPath(
          std::string(view == &bunny.light ? "light" : "camera") + " view, tile " + std::to_string(tile), *view,
          bunny.world.wsPositions, bunny.world.triangles, RasterConfig{tile, CullMode::None, false});
}

TEST(Determinism, ADepthOnlyPassGivesTheDepthsAndCountsOfAPassThatKeepsPrimitiveIds) {
  // A light map without triangle ids is drawn by a pass that keeps no primitive ids
  // (TileResolver::needsPrimitiveIds): its own instantiation of every depth loop.
  // Its depths, second depths and fragment counts must be those of the same pass
  // with ids, on every SIMD path, one and two layers, narrow and wide triangles,
  // and its tile buffer 4 bytes a pixel smaller.
  PENUMBRA_REQUIRE_MESHES();
  const BunnyViews bunny = bunnyViews(512);
  for (const char* path : test::supportedSimdPaths())
    for (const RasterView* view : std::array<const RasterView*, 2>{&bunny.light, &bunny.camera})
      for (int tile : {4, 128})
        for (bool twoLayers : {false, true}) {
          const std::string what = std::string(view == &bunny.light ? "light" : "camera") + " view, tile " +
                                   std::to_string(tile) + (twoLayers ? ", two layers" : "") + ", " + path;
          RasterConfig cfg{tile, CullMode::None, false};
          cfg.secondDepth = twoLayers;
          auto draw = [&](bool ids) {
            return test::withSimd(path, [&] {
              TileRasterizer r;
              LightDepthMap map;
              renderLightMap(r, *view, bunny.world.wsPositions, bunny.world.triangles, cfg, map, LightMapPayloads{ids});
              return std::pair{std::move(map), r.stats()};
            });
          };
          const auto [withIds, sIds] = draw(true);
          const auto [depthOnly, sDepth] = draw(false);
          ASSERT_EQ(withIds.triId.size(), withIds.lsDepth.size());
          EXPECT_TRUE(depthOnly.triId.empty());
          EXPECT_EQ(hashVec(depthOnly.lsDepth), hashVec(withIds.lsDepth)) << what;
          EXPECT_EQ(hashVec(depthOnly.lsDepth2), hashVec(withIds.lsDepth2)) << what;
          EXPECT_EQ(depthOnly.lsDepth2.size(), twoLayers ? depthOnly.lsDepth.size() : 0u) << what;
          EXPECT_EQ(sDepth.fragmentsTested, sIds.fragmentsTested) << what;
          EXPECT_EQ(sDepth.fragmentsWritten, sIds.fragmentsWritten) << what;
          EXPECT_GT(sIds.fragmentsTested, sIds.fragmentsWritten) << what << ": the pass must overdraw";
          const std::uint64_t tilePixels = static_cast<std::uint64_t>(tile) * tile;
          EXPECT_EQ(sIds.tileBufferBytes, tilePixels * (twoLayers ? 12u : 8u)) << what;
          EXPECT_EQ(sDepth.tileBufferBytes, tilePixels * (twoLayers ? 8u : 4u)) << what;
        }
}

TEST(Determinism, RepeatedFramesReuseBuffersAndGiveTheSameResult) {
  PENUMBRA_REQUIRE_MESHES();
  const Scene scene = loadScene(test::builtinScene("dynamic"));
  ConfiguredAlgorithm hard = makeAlgorithm("hard", {});
  FrameRenderer a(test::tiledOptions(16, 2));
  FrameRenderer b(test::tiledOptions(64, 1));
  // Render frames in different orders: the output of a frame depends only on the frame.
  const Hashes a10 = hashFrame(a.render(scene, 10, *hard.algorithm));
  const Hashes a30 = hashFrame(a.render(scene, 30, *hard.algorithm));
  const Hashes b30 = hashFrame(b.render(scene, 30, *hard.algorithm));
  const Hashes b10 = hashFrame(b.render(scene, 10, *hard.algorithm));
  EXPECT_EQ(a10, b10);
  EXPECT_EQ(a30, b30);
  EXPECT_NE(a10.vis, a30.vis);  // the frames really differ
}

}  // namespace
}  // namespace penumbra
