// The tiled-GPU memory model (raster/tiled_gpu.h, docs/tiled-gpu.md) on two
// full-screen quads, whose traffic is worked out by hand from the model's terms.
#include <gtest/gtest.h>

#include "penumbra/core/error.h"
#include "penumbra/raster/tiled_gpu.h"
#include "test_support.h"

namespace penumbra {
namespace {

using test::pixelAlignedOrthoView;
using test::screenToWorld;

// Two full-screen quads (four triangles) over a 32x32 image, 8x8 tiles (16 of
// them): each triangle's bounds cover every tile, so 64 bin entries; every pixel
// is covered once by each quad, so 2048 fragments are tested. Far quad first:
// every fragment wins (2048 written); near quad first: only its 1024.
RasterStats twoQuads(bool nearFirst) {
  const RasterView view = pixelAlignedOrthoView(32, 32);
  std::vector<glm::vec3> pos;
  std::vector<glm::uvec3> tris;
  for (float z : nearFirst ? std::vector<float>{-1.0f, -2.0f} : std::vector<float>{-2.0f, -1.0f}) {
    const auto b = static_cast<unsigned>(pos.size());
    for (auto [x, y] : {std::pair{0, 0}, std::pair{32, 0}, std::pair{32, 32}, std::pair{0, 32}}) {
      glm::vec3 p = screenToWorld(view, x, y);
      p.z = z;
      pos.push_back(p);
    }
    tris.push_back({b, b + 1, b + 2});
    tris.push_back({b, b + 2, b + 3});
  }
  TileRasterizer r;
  test::CaptureResolver cap(32, 32);
  r.draw(view, pos, tris, RasterConfig{8, CullMode::None, false}, cap);
  return r.stats();
}

TEST(TiledGpuModel, TwoFullScreenQuadsDepthMap) {
  const RasterStats s = twoQuads(false);
  ASSERT_EQ(s.binEntries, 64u);
  ASSERT_EQ(s.trianglesBinned, 4u);
  ASSERT_EQ(s.fragmentsTested, 2048u);
  ASSERT_EQ(s.fragmentsWritten, 2048u);
  const PassTraffic t = passTraffic(s, payloadLayout("depth"));  // 1 MiB GMEM, 4 B entries, 48 B triangles
  EXPECT_DOUBLE_EQ(t.binWrite, 64 * 4 + 4 * 48);  // 448
  EXPECT_DOUBLE_EQ(t.binRead, 64 * (4 + 48));     // 3328
  EXPECT_DOUBLE_EQ(t.tileLoad, 0.0);              // cleared
  EXPECT_DOUBLE_EQ(t.tileStore, 1024 * 4);        // the map, once
  EXPECT_DOUBLE_EQ(t.tiledWrite(), 4544.0);
  EXPECT_DOUBLE_EQ(t.immDepthRead, 2048 * 4);
  EXPECT_DOUBLE_EQ(t.immDepthWrite, 2048 * 4);    // overdraw 2: every pixel written twice
  EXPECT_DOUBLE_EQ(t.immColourWrite, 0.0);
  EXPECT_DOUBLE_EQ(t.immClear, 1024 * 4);
  EXPECT_DOUBLE_EQ(t.immediateWrite(), 8192 + 4096);
  EXPECT_EQ(t.maxTilePixels, (1u << 20) / 4);
  EXPECT_EQ(t.maxSquareTile, 512);
  EXPECT_TRUE(t.tileFits);

  // Near quad first: the far one loses every test; only the immediate writes change.
  const PassTraffic n = passTraffic(twoQuads(true), payloadLayout("depth"));
  EXPECT_DOUBLE_EQ(n.immDepthWrite, 1024 * 4);
  EXPECT_DOUBLE_EQ(n.immDepthRead, 2048 * 4);
  EXPECT_DOUBLE_EQ(n.tiledWrite(), 4544.0);
}

TEST(TiledGpuModel, TwoFullScreenQuadsVsmRgba) {
  const RasterStats s = twoQuads(false);
  const PassTraffic t = passTraffic(s, payloadLayout("vsm_rgba"));
  EXPECT_DOUBLE_EQ(t.tileStore, 1024 * 16);  // the moments; the depth buffer is transient
  EXPECT_DOUBLE_EQ(t.tiledWrite(), 448 + 16384);
  EXPECT_DOUBLE_EQ(t.immDepthWrite, 2048 * 4);
  EXPECT_DOUBLE_EQ(t.immColourWrite, 2048 * 16);
  EXPECT_DOUBLE_EQ(t.immClear, 1024 * 20);
  EXPECT_EQ(t.maxTilePixels, (1u << 20) / 20);  // 52428
  EXPECT_EQ(t.maxSquareTile, 128);
  // MSAA 4 quarters the tile and multiplies immediate per-sample traffic.
  TiledGpuConfig c;
  c.msaa = 4;
  const PassTraffic m = passTraffic(s, payloadLayout("depth"), c);
  EXPECT_EQ(m.maxSquareTile, 256);
  EXPECT_DOUBLE_EQ(m.immDepthRead, 2048 * 4 * 4);
  EXPECT_DOUBLE_EQ(m.tileStore, 1024 * 4);
}

TEST(TiledGpuModel, VsmWritesAboutFourTimesADepthMapWhenStoresDominate) {
  // A 2048^2 light pass of 70k binned triangles in 100k bin entries: binning writes
  // 100k x 4 + 70k x 48 = 3.76 MB against stores of 16.8 MB (depth) and 67.1 MB
  // (RGBA32F moments), so the ratio is (3.76 + 67.11) / (3.76 + 16.78) = 3.45;
  // with stores alone (no binning) it is 16 / 4 = 4 exactly.
  RasterStats s;
  s.width = s.height = 2048;
  s.tileWidth = s.tileHeight = 32;
  s.trianglesBinned = 70000;
  s.binEntries = 100000;
  const double bin = 100000.0 * 4 + 70000.0 * 48;
  const double px = 2048.0 * 2048.0;
  const double ratio = passTraffic(s, payloadLayout("vsm_rgba")).tiledWrite() /
                       passTraffic(s, payloadLayout("depth")).tiledWrite();
  EXPECT_DOUBLE_EQ(ratio, (bin + px * 16) / (bin + px * 4));
  s.trianglesBinned = s.binEntries = 0;
  EXPECT_DOUBLE_EQ(passTraffic(s, payloadLayout("vsm_rgba")).tiledWrite() /
                       passTraffic(s, payloadLayout("depth")).tiledWrite(),
                   4.0);
  EXPECT_DOUBLE_EQ(payloadLayout("csm", 4).storedBytesPerPixel(), 32.0);
  EXPECT_DOUBLE_EQ(payloadLayout("esm").storedBytesPerPixel(), 4.0);
}

TEST(TiledGpuModel, BadInputsAreInputErrors) {
  EXPECT_THROW(payloadLayout("rgba8"), InputError);
  EXPECT_THROW(payloadLayout("csm", 0), InputError);
  TiledGpuConfig c;
  c.msaa = 3;
  EXPECT_THROW(passTraffic(RasterStats{}, payloadLayout("depth"), c), InputError);
  EXPECT_GE(tiledGpuPresets().size(), 3u);
}

}  // namespace
}  // namespace penumbra
