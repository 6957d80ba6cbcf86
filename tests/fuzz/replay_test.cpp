// Replays every committed fuzz seed and regression input (fuzz/seeds/<target>/,
// fuzz/regressions/<target>/) through the harnesses of fuzz/harness.h, in every
// build configuration: under the asan preset a sanitizer report fails the test, in
// every build a crash, an uncaught exception or a broken invariant does. A fuzz
// finding becomes a file in fuzz/regressions/<target>/ (fuzz/README.md).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "harness.h"
#include "penumbra/study/plan.h"
#include "penumbra/study/spec.h"
#include "penumbra/scenes/mesh.h"
#include "penumbra/scenes/scene.h"

namespace penumbra {
namespace {

namespace fs = std::filesystem;

std::vector<std::uint8_t> bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::vector<fs::path> filesIn(const fs::path& dir) {
  std::vector<fs::path> out;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() && e.path().filename() != "README.md") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

const fs::path kFuzzDir = PENUMBRA_FUZZ_DIR;

TEST(FuzzReplay, EverySeedAndRegressionInputPasses) {
  int replayed = 0;
  for (const fuzz::NamedHarness& h : fuzz::kHarnesses)
    for (const char* kind : {"seeds", "regressions"})
      for (const fs::path& f : filesIn(kFuzzDir / kind / h.name)) {
        const auto data = bytes(f);
        EXPECT_EQ(h.run(data.data(), data.size()), 0) << f;
        ++replayed;
      }
  EXPECT_GT(replayed, 8);
}

TEST(FuzzReplay, CommittedSeedsAreValidInputs) {
  // Seeds should reach the loaders' success paths, not only their error paths.
  for (const fs::path& f : filesIn(kFuzzDir / "seeds" / "scene")) {
    SceneLoadOptions o;
    o.meshLoader = [](const fs::path& p, const MeshLoadOptions&) {
      LoadedMesh m;
      m.mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
      m.mesh.triangles = {{0, 1, 2}};
      m.info.path = p.string();
      return m;
    };
    std::ifstream in(f);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NO_THROW((void)parseScene(text, f, o)) << f;
  }
  for (const fs::path& f : filesIn(kFuzzDir / "seeds" / "study")) {
    std::ifstream in(f);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NO_THROW((void)planStudy(parseStudy(text, f))) << f;
  }
  const fs::path dir = fs::temp_directory_path() / ("penumbra-seeds-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const char* ext[] = {".ply", ".off", ".obj", ".stl", ".gltf"};
  for (const fs::path& f : filesIn(kFuzzDir / "seeds" / "mesh")) {
    const auto data = bytes(f);
    ASSERT_FALSE(data.empty());
    ASSERT_LT(data[0], 5) << f;
    const fs::path p = dir / (f.stem().string() + ext[data[0]]);
    std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(data.data() + 1),
                                             static_cast<std::streamsize>(data.size() - 1));
    EXPECT_NO_THROW((void)loadMesh(p)) << f;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace penumbra
