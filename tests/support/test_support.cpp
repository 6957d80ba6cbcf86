#include "test_support.h"

#include "penumbra/core/hash.h"
#include "penumbra/core/simd.h"

#include <cstdlib>
#include <fstream>
#include <optional>
#include <random>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace penumbra::test {

std::filesystem::path meshDirIfPresent() {
  std::filesystem::path p = PENUMBRA_TEST_MESH_DIR;
  if (const char* env = std::getenv("PENUMBRA_MESHES"); env && *env) p = env;
  std::error_code ec;
  return std::filesystem::is_directory(p, ec) ? p : std::filesystem::path();
}

std::vector<const char*> supportedSimdPaths() {
  std::vector<const char*> paths = {"scalar"};
  if (static_cast<int>(bestSimdPath()) >= static_cast<int>(SimdPath::Sse2)) paths.push_back("sse2");
  if (bestSimdPath() == SimdPath::Avx2) paths.push_back("avx2");
  return paths;
}

DrawDigest drawDigest(const RasterView& view, std::span<const glm::vec3> positions,
                      std::span<const glm::uvec3> triangles, const RasterConfig& config) {
  TileRasterizer r;
  CaptureResolver cap(view.width, view.height);
  r.draw(view, positions, triangles, config, cap);
  return {fnv1a64(cap.prim.data(), cap.prim.size() * sizeof(std::uint32_t),
                  fnv1a64(cap.depth.data(), cap.depth.size() * sizeof(float))),
          r.stats().fragmentsTested, r.stats().fragmentsWritten};
}

void expectSameDigestOnEverySimdPath(const std::string& what, const RasterView& view,
                                     std::span<const glm::vec3> positions, std::span<const glm::uvec3> triangles,
                                     const RasterConfig& config) {
  std::optional<DrawDigest> first;
  for (const char* path : supportedSimdPaths()) {
    const DrawDigest got = withSimd(path, [&] { return drawDigest(view, positions, triangles, config); });
    EXPECT_GT(got.tested, got.written) << "the draw must overdraw, " << what << ", PENUMBRA_SIMD=" << path;
    if (!first) {
      first = got;
      continue;
    }
    EXPECT_EQ(got.hash, first->hash) << what << ": depth or primitive ids differ from the scalar path on " << path;
    EXPECT_EQ(got.tested, first->tested) << what << ": fragments tested differ on " << path;
    EXPECT_EQ(got.written, first->written) << what << ": fragments written differ on " << path;
  }
}

std::filesystem::path builtinScene(const std::string& name) {
  return std::filesystem::path(PENUMBRA_TEST_SCENE_DIR) / (name + ".json");
}

std::filesystem::path freshTempDir(const std::string& tag) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = tag;
  if (info) name = std::string(info->test_suite_name()) + "." + info->name() + "." + tag;
  for (char& c : name)
    if (c == '/') c = '_';
  const auto dir = std::filesystem::temp_directory_path() / ("penumbra-test-" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

void writeFile(const std::filesystem::path& p, const std::string& content) {
  std::ofstream f(p, std::ios::binary);
  f << content;
}

RasterView pixelAlignedOrthoView(int width, int height) {
  RasterView v;
  v.kind = ProjectionKind::Orthographic;
  v.wsEye = glm::dvec3(0.0);
  v.basis = makeBasis({0, 0, -1}, {0, 1, 0});
  v.width = width;
  v.height = height;
  v.halfWidth = width * 0.5;
  v.halfHeight = height * 0.5;
  v.nearPlane = 0.01;
  v.farPlane = 100.0;
  return v;
}

glm::vec3 screenToWorld(const RasterView& v, double sx, double sy) {
  return glm::vec3(static_cast<float>(sx - v.width * 0.5), static_cast<float>(v.height * 0.5 - sy), -1.0f);
}

void CaptureResolver::resolveTile(const TileView& t) {
  for (int y = 0; y < t.height; ++y)
    for (int x = 0; x < t.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(t.y0 + y) * width + t.x0 + x;
      prim[i] = t.prim[static_cast<std::size_t>(y) * t.stride + x];
      depth[i] = t.depth[static_cast<std::size_t>(y) * t.stride + x];
    }
}

CliResult runCli(const std::string& args) {
  const auto dir = freshTempDir("cli");
  const auto outFile = dir / "stdout.txt", errFile = dir / "stderr.txt";
  const std::string cmd = std::string("'") + PENUMBRA_CLI_PATH + "' " + args + " >'" + outFile.string() + "' 2>'" +
                          errFile.string() + "'";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  auto slurp = [](const std::filesystem::path& p) {
    std::ifstream f(p);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  r.out = slurp(outFile);
  r.err = slurp(errFile);
  return r;
}

}  // namespace penumbra::test
