// Light-sample sets (stratification, determinism and area-uniform mappings) and the
// horizon rule.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "penumbra/core/sampling.h"
#include "penumbra/core/random.h"
#include "penumbra/core/error.h"

namespace penumbra {
namespace {

/// A 2 x 0.5 rect light centred at (1, 4, -2), facing -y, width along +x and height
/// along -z.
Emitter rectLight() {
  Emitter l;
  l.shape = EmitterShape::Rect;
  l.wsCentre = {1, 4, -2};
  l.right = {1, 0, 0};
  l.up = {0, 0, -1};
  l.size = {2.0, 0.5};
  return l;
}

TEST(LightSamples, EveryStratumHoldsExactlyOneSample) {
  for (SamplePattern pat : {SamplePattern::Jittered, SamplePattern::Grid, SamplePattern::Centres})
    for (int n : {16, 64, 128, 256, 1024, 4096}) {
      const LightSampleSet set({n, pat, 7, false}, 0);
      const int kx = set.columns(), ky = set.rows();
      ASSERT_EQ(kx * ky, n);
      EXPECT_EQ(kx, n == 128 ? 16 : static_cast<int>(std::lround(std::sqrt(n))));
      std::set<int> strata;
      for (int i = 0; i < n; ++i) {
        const glm::vec2 uv = set.uv()[i];
        ASSERT_GE(uv.x, 0.0f);
        ASSERT_LT(uv.x, 1.0f);
        const int c = static_cast<int>(uv.x * kx), r = static_cast<int>(uv.y * ky);
        EXPECT_EQ(c, i % kx) << "sample " << i;  // sample i lives in stratum (i mod kx, i div kx)
        EXPECT_EQ(r, i / kx) << "sample " << i;
        strata.insert(r * kx + c);
      }
      EXPECT_EQ(static_cast<int>(strata.size()), n);
    }
}

TEST(LightSamples, GridPatternIsATensorProduct) {
  const LightSampleSet set({256, SamplePattern::Grid, 3, false}, 1);
  for (int i = 0; i < 256; ++i) {
    EXPECT_EQ(set.uv()[i].x, set.gridU()[i % 16]);
    EXPECT_EQ(set.uv()[i].y, set.gridV()[i / 16]);
  }
}

TEST(LightSamples, DeterministicPerSeedAndLight) {
  const LightSampleSet a({64, SamplePattern::Jittered, 5, false}, 0), b({64, SamplePattern::Jittered, 5, false}, 0);
  const LightSampleSet otherLight({64, SamplePattern::Jittered, 5, false}, 1), otherSeed({64, SamplePattern::Jittered, 6, false}, 0);
  int sameLight = 0, sameSeed = 0;
  for (int i = 0; i < 64; ++i) {
    EXPECT_EQ(a.uv()[i], b.uv()[i]);
    sameLight += a.uv()[i] == otherLight.uv()[i];
    sameSeed += a.uv()[i] == otherSeed.uv()[i];
  }
  EXPECT_EQ(sameLight, 0);
  EXPECT_EQ(sameSeed, 0);
  EXPECT_EQ(randomFloat(1, 2, 3, 4, 5), randomFloat(1, 2, 3, 4, 5));
  EXPECT_NE(randomFloat(1, 2, 3, 4, 5), randomFloat(1, 2, 3, 4, 6));
}

TEST(LightSamples, RectMappingCoversTheLightUniformly) {
  const Emitter l = rectLight();
  const LightSampleSet set({4096, SamplePattern::Jittered, 1, false}, 0);
  const std::vector<glm::vec3> p = set.worldPositions(l);
  glm::dvec3 mean(0.0);
  double minX = 1e9, maxX = -1e9, minZ = 1e9, maxZ = -1e9;
  for (const auto& q : p) {
    mean += glm::dvec3(q);
    EXPECT_FLOAT_EQ(q.y, 4.0f);
    minX = std::min(minX, double(q.x));
    maxX = std::max(maxX, double(q.x));
    minZ = std::min(minZ, double(q.z));
    maxZ = std::max(maxZ, double(q.z));
  }
  mean /= static_cast<double>(p.size());
  // Width 2 along right = +x (up is -z), height 0.5 along z.
  EXPECT_NEAR(mean.x, 1.0, 1e-3);
  EXPECT_NEAR(mean.z, -2.0, 1e-3);
  EXPECT_GT(minX, 0.0 - 1e-6);
  EXPECT_LT(maxX, 2.0 + 1e-6);
  EXPECT_NEAR(maxX - minX, 2.0, 0.05);
  EXPECT_NEAR(maxZ - minZ, 0.5, 0.02);
}

TEST(LightSamples, DiskMappingPreservesArea) {
  Emitter l = rectLight();
  l.shape = EmitterShape::Disk;
  l.size = {0.8, 0.0};
  const LightSampleSet set({4096, SamplePattern::Jittered, 2, false}, 0);
  int inner = 0;
  for (const auto& q : set.worldPositions(l)) {
    const double r = glm::length(glm::dvec2(q.x - 1.0, q.z + 2.0));
    EXPECT_LE(r, 0.8 + 1e-5);
    inner += r < 0.8 / std::sqrt(2.0);  // half the disk's area
  }
  EXPECT_NEAR(inner, 2048, 40);  // stratified: far tighter than the binomial 32
}

TEST(LightSamples, OneSampleIsTheCentreAndPerPixelRotationStaysOnTheLight) {
  const Emitter l = rectLight();
  const LightSampleSet one({1, SamplePattern::Jittered, 9, false}, 0);
  EXPECT_EQ(one.worldPositions(l)[0], glm::vec3(l.wsCentre));
  const LightSampleSet rot({16, SamplePattern::Jittered, 9, true}, 0);
  std::vector<glm::vec3> a(16), b(16);
  rot.worldPositions(l, 10, a);
  rot.worldPositions(l, 11, b);
  EXPECT_NE(a, b);
  for (const auto& q : a) {
    EXPECT_GE(q.x, 0.0f);
    EXPECT_LE(q.x, 2.0f);
  }
  EXPECT_FALSE(isSupportedSampleCount(100));
  EXPECT_TRUE(isSupportedSampleCount(128));
  EXPECT_DEATH(LightSampleSet({100, SamplePattern::Jittered, 0, false}, 0), "light-sample count 100");
}

TEST(Horizon, SamplesBehindTheTangentPlaneAreBelowAndTheMaskAgreesWithTheScalarRule) {
  // A receiver at p facing +y: samples with y > p.y are above, y <= p.y below
  // (exactly on the plane counts as below: the rule is a strict > 0).
  const glm::vec3 p(0.25f, 1.0f, -0.5f), n(0.0f, 1.0f, 0.0f);
  EXPECT_TRUE(aboveHorizon(n, p, {3.0f, 1.5f, 7.0f}));
  EXPECT_FALSE(aboveHorizon(n, p, {3.0f, 1.0f, 7.0f}));
  EXPECT_FALSE(aboveHorizon(n, p, {-3.0f, 0.5f, 7.0f}));
  // A tilted normal and 37 samples (not a multiple of 4): the SIMD mask must set
  // exactly the bits the scalar rule calls below.
  const glm::vec3 nt = glm::normalize(glm::vec3(0.3f, 0.8f, -0.52f));
  std::vector<float> x, y, z;
  for (int i = 0; i < 40; ++i) {
    x.push_back(randomFloat(3, 0, 0, i, 0) * 4.0f - 2.0f);
    y.push_back(randomFloat(3, 0, 0, i, 1) * 4.0f - 1.0f);
    z.push_back(randomFloat(3, 0, 0, i, 2) * 4.0f - 2.0f);
  }
  std::vector<std::uint64_t> mask(1, 0);
  horizonMask(nt, p, x.data(), y.data(), z.data(), 37, mask);
  int below = 0;
  for (int i = 0; i < 37; ++i) {
    const bool b = !aboveHorizon(nt, p, {x[i], y[i], z[i]});
    below += b;
    EXPECT_EQ(((mask[0] >> i) & 1u) != 0, b) << "sample " << i;
  }
  EXPECT_EQ(mask[0] >> 37, 0u);  // nothing beyond the count
  EXPECT_GT(below, 5);
  EXPECT_LT(below, 32);
}

}  // namespace
}  // namespace penumbra
