// The study store's disk format: every plane it keeps comes back bit for bit, a
// truth's own render is read from the truth's entry rather than stored twice, and a
// damaged file is an error naming it, never a silently wrong buffer.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>

#include "penumbra/core/error.h"
#include "penumbra/render/frame_renderer.h"
#include "penumbra/study/store.h"
#include "test_support.h"

namespace penumbra {
namespace {

/// A 7 x 5 truth with two lights, every field set to values a pixel's index decides.
TruthData handMadeTruth() {
  TruthData t;
  t.width = 7;
  t.height = 5;
  const std::size_t n = 35;
  for (std::size_t i = 0; i < n; ++i) {
    t.covered.push_back(i % 3 != 0 ? 1 : 0);
    t.receiver.push_back(i % 4 == 1 ? 1 : 0);
  }
  for (int l = 0; l < 2; ++l) {
    std::vector<float> v(n), w(n);
    std::vector<std::uint8_t> o(n);
    for (std::size_t i = 0; i < n; ++i) {
      v[i] = i % 5 == 0 ? 0.0f : i % 5 == 1 ? 1.0f : static_cast<float>(i) / 37.0f + 0.001f * l;  // not round numbers
      w[i] = 0.25f * static_cast<float>(i + l);
      o[i] = (i + l) % 6 == 0 ? 1 : 0;
    }
    t.visibility.push_back(v);
    t.weights.push_back(w);
    t.overlap.push_back(o);
  }
  return t;
}

TEST(StudyStore, TruthPlanesComeBackBitForBit) {
  const auto dir = test::freshTempDir("store-truth");
  const TruthData t = handMadeTruth();
  auto store = openDiskStore(dir);
  store->saveTruth("k1", t, {{"scene", "hand"}}, false);
  ASSERT_TRUE(store->hasTruth("k1"));
  EXPECT_FALSE(store->hasTruthMasks("k1"));
  const TruthData back = store->loadTruth("k1", false);
  EXPECT_EQ(back.width, 7);
  EXPECT_EQ(back.height, 5);
  EXPECT_EQ(back.covered, t.covered);
  EXPECT_EQ(back.receiver, t.receiver);
  EXPECT_EQ(back.overlap, t.overlap);
  EXPECT_EQ(back.weights, t.weights);
  EXPECT_EQ(back.visibility, t.visibility);  // float ==: every value exactly
  const TruthData vis = openDiskStore(dir)->loadTruthVisibility("k1");
  EXPECT_EQ(vis.visibility, t.visibility);
  EXPECT_EQ(vis.covered, t.covered);
}

TEST(StudyStore, ATruthsOwnRenderIsReadFromTheTruthsEntry) {
  const auto dir = test::freshTempDir("store-own");
  const TruthData t = handMadeTruth();
  auto store = openDiskStore(dir);
  store->saveTruth("7a0e5d1c3b2a1f00", t, {{"scene", "hand"}}, false);
  FrameOutput f;
  f.view.width = t.width;
  f.view.height = t.height;
  f.lights.resize(2);
  for (int l = 0; l < 2; ++l) f.lights[l].visibility.assign(35, 0.5f);  // must not be what is read back
  store->saveRender("own", RunResult{}, f, {{"algorithm", "reference"}, {"visibility_in_truth", "7a0e5d1c3b2a1f00"}}, false);
  store->saveRender("other", RunResult{}, f, {{"algorithm", "hard"}}, false);
  EXPECT_FALSE(std::filesystem::exists(dir / "renders" / "own" / "visibility.bin"));
  EXPECT_TRUE(std::filesystem::exists(dir / "renders" / "other" / "visibility.bin"));
  const StoredRender own = store->loadRender("own");
  EXPECT_EQ(own.visibility, t.visibility);
  EXPECT_FALSE(own.meta.contains("visibility_in_truth"));
  EXPECT_EQ(own.meta.at("algorithm"), "reference");
  const StoredRender other = store->loadRender("other");
  ASSERT_EQ(other.visibility.size(), 2u);
  EXPECT_EQ(other.visibility[1], std::vector<float>(35, 0.5f));
  // Without its truth the render does not count as stored (it is rendered again), and
  // reading it anyway is an error naming the render's entry and the missing truth.
  EXPECT_TRUE(store->hasRender("own"));
  std::filesystem::remove_all(dir / "truths" / "7a0e5d1c3b2a1f00");
  EXPECT_FALSE(store->hasRender("own"));
  EXPECT_TRUE(store->hasRender("other"));
  try {
    (void)store->loadRender("own");
    ADD_FAILURE() << "no error without the truth";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("own/render.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("7a0e5d1c3b2a1f00"), std::string::npos) << e.what();
  }
}

TEST(StudyStore, ADamagedPlanesFileIsAnErrorNamingIt) {
  const auto dir = test::freshTempDir("store-damaged");
  auto store = openDiskStore(dir);
  store->saveTruth("k", handMadeTruth(), {{"scene", "hand"}}, false);
  const auto file = dir / "truths" / "k" / "visibility.bin";
  const auto size = std::filesystem::file_size(file);
  for (const auto cut : {size - 1, std::uintmax_t{47}, std::uintmax_t{0}}) {
    std::filesystem::resize_file(file, cut);
    try {
      (void)store->loadTruthVisibility("k");
      ADD_FAILURE() << "no error for " << cut << " of " << size << " bytes";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("visibility.bin"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("corrupt planes file"), std::string::npos) << e.what();
    }
  }
  // A header that claims more than its bytes could hold (65536 x 65536 floats in a
  // few bytes) is refused before anything is allocated.
  {
    std::string bytes(48 + 12, '\0');
    const std::uint64_t head[5] = {65536, 65536, 1, 4, 12};
    std::memcpy(bytes.data(), "PNMBZPLN", 8);
    std::memcpy(bytes.data() + 8, head, sizeof head);
    std::ofstream(file, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    try {
      (void)store->loadTruthVisibility("k");
      ADD_FAILURE() << "no error for an impossible header";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("corrupt planes file (header)"), std::string::npos) << e.what();
    }
  }
  // The right length with the data damaged: zlib's checksum catches it.
  store->saveTruth("k2", handMadeTruth(), {{"scene", "hand"}}, false);
  const auto file2 = dir / "truths" / "k2" / "visibility.bin";
  std::fstream io(file2, std::ios::in | std::ios::out | std::ios::binary);
  io.seekp(60);
  io.put('\x5a');
  io.put('\xa5');
  io.close();
  try {
    (void)store->loadTruthVisibility("k2");
    ADD_FAILURE() << "no error for damaged data";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt planes file (data)"), std::string::npos) << e.what();
  }
  // A plane count other than the truth's lights.
  std::filesystem::copy_file(dir / "truths" / "k2" / "covered.bin", file2, std::filesystem::copy_options::overwrite_existing);
  try {
    (void)store->loadTruthVisibility("k2");
    ADD_FAILURE() << "no error for a wrong plane count";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt planes file"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace penumbra
