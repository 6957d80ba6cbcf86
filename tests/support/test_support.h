// Helpers shared by the test executables.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "penumbra/raster/rasterizer.h"
#include "penumbra/raster/view.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/scenes/scene.h"

namespace penumbra::test {

/// Runs `fn` with PENUMBRA_SIMD set to `value` (core/simd.h), restoring it after.
template <typename Fn>
auto withSimd(const char* value, Fn&& fn) {
  const char* old = std::getenv("PENUMBRA_SIMD");
  const std::string saved = old ? old : "";
  ::setenv("PENUMBRA_SIMD", value, 1);
  struct Restore {
    bool had;
    std::string v;
    ~Restore() { had ? (void)::setenv("PENUMBRA_SIMD", v.c_str(), 1) : (void)::unsetenv("PENUMBRA_SIMD"); }
  } restore{old != nullptr, saved};
  return fn();
}

/// The PENUMBRA_SIMD values this CPU can run: scalar, and sse2 and avx2 where present.
std::vector<const char*> supportedSimdPaths();

/// Render options with every pass (camera and light) at `tile` x `tile` and
/// `threads` workers (0 = all); the rest at their defaults.
inline RenderOptions tiledOptions(int tile, int threads) {
  RenderOptions o;
  o.setAllTiles(tile);
  o.threads = threads;
  return o;
}

/// The shared mesh directory, or "" if it does not exist on this machine.
std::filesystem::path meshDirIfPresent();

/// Skips the current test (with the reason) when the shared meshes are absent.
#define PENUMBRA_REQUIRE_MESHES()                                                              \
  do {                                                                                         \
    if (::penumbra::test::meshDirIfPresent().empty())                                          \
      GTEST_SKIP() << "shared meshes not found at " PENUMBRA_TEST_MESH_DIR                      \
                   << " (set PENUMBRA_MESHES)";                                                \
  } while (0)

std::filesystem::path builtinScene(const std::string& name);

/// A fresh, empty temporary directory unique to the running test.
std::filesystem::path freshTempDir(const std::string& tag);

void writeFile(const std::filesystem::path& p, const std::string& content);

/// An orthographic view in which world (x, y) maps to screen (x + W/2, H/2 - y), so
/// a test can place vertices at exact screen positions: screen (sx, sy) is world
/// (sx - W/2, H/2 - sy, -1).
RasterView pixelAlignedOrthoView(int width, int height);
glm::vec3 screenToWorld(const RasterView& v, double sx, double sy);

/// Records the primitive id of every pixel into a full-frame buffer.
class CaptureResolver final : public TileResolver {
 public:
  CaptureResolver(int w, int h) : width(w), height(h), prim(static_cast<std::size_t>(w) * h, kNoPrim),
                                  depth(static_cast<std::size_t>(w) * h, 0.0f) {}
  void resolveTile(const TileView& t) override;
  int width, height;
  std::vector<std::uint32_t> prim;
  std::vector<float> depth;
};

/// One draw's outputs: a hash of its primitive ids and depth (CaptureResolver), and
/// its fragment counters.
struct DrawDigest {
  std::uint64_t hash = 0, tested = 0, written = 0;
  bool operator==(const DrawDigest&) const = default;
};
/// Draws the triangles with a fresh TileRasterizer (in the caller's thread pool).
DrawDigest drawDigest(const RasterView& view, std::span<const glm::vec3> positions,
                      std::span<const glm::uvec3> triangles, const RasterConfig& config);
/// Draws once per supported PENUMBRA_SIMD path and expects every path's digest to
/// equal the scalar path's, and the draw to overdraw (some fragments lose the depth
/// test, so the depth loops really ran). `what` names the case in failures.
void expectSameDigestOnEverySimdPath(const std::string& what, const RasterView& view,
                                     std::span<const glm::vec3> positions, std::span<const glm::uvec3> triangles,
                                     const RasterConfig& config);

/// Runs the CLI binary with `args`; returns the exit code and captures stderr/stdout.
struct CliResult {
  int exitCode = -1;
  std::string out, err;
};
CliResult runCli(const std::string& args);

}  // namespace penumbra::test
