// afsm's pair kernel internals (shadows/src/afsm_kernel.cpp): the strata ranges and
// the lut test's table rows a batch of pairs makes on each SIMD path, against
// sample_tests.h's strataRange and lutRow, and the batch's sample tests
// (blockInsideTriangles) against blockInside; the receiver grid's axes (GridAxis);
// the triangles' two phases (TrianglePhases); the receiver scan (influenceBits).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "../../shadows/src/afsm_internal.h"
#include "../../shadows/src/sample_tests.h"
#include "penumbra/core/random.h"
#include "penumbra/core/simd.h"

namespace penumbra {
namespace {

/// A 2 x 1 rect light's table of 16 x `rows` strata (only what strataRange reads).
detail::SampleTable rectTable(int rows = 16) {
  detail::SampleTable S;
  S.cols = 16;
  S.rows = rows;
  S.n = S.cols * S.rows;
  S.rectStrata = true;
  S.w = 2.0, S.h = 1.0;
  S.invW = 1.0 / S.w, S.invH = 1.0 / S.h;
  return S;
}

std::vector<SimdPath> pathsOfThisCpu() {
  std::vector<SimdPath> paths = {SimdPath::Scalar};
  if (bestSimdPath() >= SimdPath::Sse2) paths.push_back(SimdPath::Sse2);
  if (bestSimdPath() >= SimdPath::Avx2) paths.push_back(SimdPath::Avx2);
  return paths;
}

TEST(AfsmKernel, BatchStrataRangesOfHandPlacedBoxes) {
  // Stratum c of x spans [-1 + c / 8, -1 + (c + 1) / 8), row r of y [-1/2 + r / 16, ...).
  const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
  struct Case {
    double x0, x1, y0, y1;
    std::int32_t want[5];
  };
  const Case cases[] = {
      {-0.95, -0.80, 0.10, 0.20, {0, 1, 9, 11, 1}},   // inside: strata 0-1, rows 9-11
      {1.5, 2.0, 0.0, 0.1, {19, 15, 7, 9, 0}},        // right of the light: none
      {-0.625, -0.625, -0.5, -0.5, {2, 3, 0, 0, 1}},  // on the edge between 2 and 3: both (widened)
      {nan, nan, nan, nan, {0, 15, 0, 15, 1}},        // NaN bounds keep the whole range
      {-inf, inf, -inf, inf, {0, 15, 0, 15, 1}},      // unbounded
      {-1e300, -2.0, 0.0, 0.0, {0, -8, 7, 8, 0}},     // left of the light: none
  };
  const detail::SampleTable S = rectTable();
  for (const SimdPath path : pathsOfThisCpu()) {
    for (const Case& c : cases) {
      std::int32_t out[1][5];
      afsm::batchStrataRanges(S, path, &c.x0, &c.x1, &c.y0, &c.y1, 1, out);
      EXPECT_EQ(out[0][4], c.want[4]) << simdPathName(path) << " box " << c.x0 << " " << c.x1 << " " << c.y0 << " "
                                      << c.y1;
      for (int k = 0; k < 4; ++k)  // (where none is found too: strataRange's values, derived by hand)
        EXPECT_EQ(out[0][k], c.want[k]) << simdPathName(path) << " k " << k << " box " << c.x0 << " " << c.x1;
    }
  }
}

TEST(AfsmKernel, BatchStrataRangesAreStrataRangeOnEveryPath) {
  // Random boxes around the light, on strata edges (where the 1e-9 widening decides),
  // far outside it, and NaN or infinite: every path's ranges are strataRange's, on a
  // grid of 16 x 16 strata and on one of 16 x 8 (columns and rows not interchangeable).
  for (const int rows : {16, 8}) {
    SCOPED_TRACE("rows " + std::to_string(rows));
    const detail::SampleTable S = rectTable(rows);
    const double specials[] = {std::nan(""),
                               std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity(),
                               1e300,
                               -1e300,
                               0.0,
                               -0.0};
    constexpr int kBoxes = 16 * 400;
    std::vector<double> x0(kBoxes), x1(kBoxes), y0(kBoxes), y1(kBoxes);
    for (int i = 0; i < kBoxes; ++i) {
      double v[4];
      for (int d = 0; d < 4; ++d) {
        const double u = randomFloat(7, static_cast<std::size_t>(i), 0, 0, static_cast<std::uint32_t>(d));
        const double extent = d < 2 ? 1.0 : 0.5;
        const int kind = i % 8;
        if (kind == 0)
          v[d] = specials[(i / 8 + d) % 7];
        else if (kind == 1)
          v[d] = -extent + std::floor(u * 17.0) * extent / 8.0;  // a strata edge
        else
          v[d] = (u * 2.0 - 1.0) * 1.5 * extent;
      }
      x0[i] = std::min(v[0], v[1]), x1[i] = std::max(v[0], v[1]);
      y0[i] = std::min(v[2], v[3]), y1[i] = std::max(v[2], v[3]);
      if (i % 8 == 0) x0[i] = v[0], x1[i] = v[1], y0[i] = v[2], y1[i] = v[3];  // unordered and NaN as they come
    }
    std::size_t found = 0;
    for (const SimdPath path : pathsOfThisCpu())
      for (int b = 0; b < kBoxes; b += 16) {
        // Every other batch partial, of 1 to 16 lanes (the kernels make whole groups
        // of four: Batch::groupLanes).
        const int n = (b / 16) % 2 ? 1 + (b / 32) % 16 : 16;
        std::int32_t out[16][5];
        afsm::batchStrataRanges(S, path, &x0[b], &x1[b], &y0[b], &y1[b], n, out);
        for (int j = 0; j < n; ++j) {
          const int i = b + j;
          int c0, c1, r0, r1;
          const bool want = detail::strataRange(S, x0[i], x1[i], y0[i], y1[i], c0, c1, r0, r1);
          ASSERT_EQ(out[j][4], want ? 1 : 0) << simdPathName(path) << " box " << i;
          if (!want) continue;
          found += path == SimdPath::Scalar;
          EXPECT_EQ(out[j][0], c0) << simdPathName(path) << " box " << i << " x0 " << x0[i];
          EXPECT_EQ(out[j][1], c1) << simdPathName(path) << " box " << i << " x1 " << x1[i];
          EXPECT_EQ(out[j][2], r0) << simdPathName(path) << " box " << i << " y0 " << y0[i];
          EXPECT_EQ(out[j][3], r1) << simdPathName(path) << " box " << i << " y1 " << y1[i];
        }
      }
    EXPECT_GT(found, static_cast<std::size_t>(kBoxes / 4));  // enough boxes meet the light to compare ranges on
  }
}

TEST(AfsmKernel, BatchLutRowsAreLutRowOnEveryPath) {
  // A 2 x 1 light's 16 x 16 table (its rows are not read, only indexed); lines of
  // random directions and offsets across the light, through it at offsets +-1 exactly
  // (where lutRow switches to none or all of it), degenerate (A = B = 0), NaN and
  // infinite: every path gives lutRow's row for each. Both kinds of table: 16 angles,
  // of which 8 are stored (the other 8 are their rows complemented), and 15, all
  // stored.
  for (const int angles : {16, 15}) {
  detail::SampleTable S = rectTable();
  S.words = 4;
  S.hx = 1.0, S.hy = 0.5;
  S.lutAngles = angles, S.lutOffsets = 8;  // unequal: a swap of the two shows
  S.lutStoredAngles = angles % 2 == 0 ? angles / 2 : angles;
  S.lut.assign(static_cast<std::size_t>(S.lutStoredAngles) * S.lutOffsets * S.words, 0ull);
  S.lutFull.assign(static_cast<std::size_t>(S.words), ~0ull);
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  constexpr int kTriples = 16 * 300;
  std::vector<std::array<detail::Line, 3>> lines(kTriples);
  for (int j = 0; j < kTriples; ++j)
    for (int k = 0; k < 3; ++k) {
      auto u = [&](std::uint32_t d) {
        return static_cast<double>(randomFloat(11, static_cast<std::size_t>(j), static_cast<std::uint64_t>(k), 0, d));
      };
      const double A = (u(0) * 2.0 - 1.0) * 3.0, B = (u(1) * 2.0 - 1.0) * 3.0;
      double C = (u(2) * 2.0 - 1.0) * 4.0;
      const int kind = (j + k) % 10;
      if (kind == 1) C = -(std::abs(A * S.hx) + std::abs(B * S.hy));  // offset +1: just inside the table
      if (kind == 2) C = std::abs(A * S.hx) + std::abs(B * S.hy);     // offset -1
      detail::Line l{A, B, C};
      if (kind == 3) l = {0.0, 0.0, C};  // no direction: all or none by C
      if (kind == 4) l = {k == 0 ? nan : A, k == 1 ? nan : B, k == 2 ? nan : C};
      if (kind == 5) l = {k == 0 ? inf : A, k == 1 ? -inf : B, C};
      if (kind == 6) l = {A, 0.0, C};  // axis-aligned: angle on a quadrant edge
      if (kind == 7) l = {-0.0, B, C};
      if (kind == 8) l = {0.0, -0.0, k == 0 ? 0.0 : -0.0};  // no direction, on the line: all
      lines[j][k] = l;
    }
  auto index = [&](detail::LutRow r) {
    if (!r.row) return -1;
    if (r.row == S.lutFull.data()) return -2;
    EXPECT_TRUE(r.flip == 0 || (r.flip == ~0ull && angles % 2 == 0));  // 0 or all ones; 0 with all stored
    return static_cast<std::int32_t>((r.row - S.lut.data()) / S.words) + (r.flip ? (1 << 30) : 0);
  };
  std::size_t inTable = 0, flipped = 0;
  for (const SimdPath path : pathsOfThisCpu())
    for (int b = 0; b < kTriples; b += 16) {
      std::int32_t out[3][16];
      detail::Line triples[16][3];
      for (int j = 0; j < 16; ++j)
        for (int k = 0; k < 3; ++k) triples[j][k] = lines[b + j][k];
      const int n = (b / 16) % 2 ? 1 + (b / 32) % 16 : 16;  // every other batch partial
      afsm::batchLutRows(S, path, triples, n, out);
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < 3; ++k) {
          const std::int32_t want = index(detail::lutRow(S, lines[b + j][k]));
          inTable += path == SimdPath::Scalar && want >= 0;
          flipped += path == SimdPath::Scalar && want >= (1 << 30);
          EXPECT_EQ(out[k][j], want) << simdPathName(path) << " triple " << b + j << " line " << k << ": "
                                     << lines[b + j][k].A << " " << lines[b + j][k].B << " " << lines[b + j][k].C;
        }
    }
  EXPECT_GT(inTable, static_cast<std::size_t>(kTriples));  // most lines cross the light: rows to compare on
  if (angles % 2 == 0) {
    EXPECT_GT(flipped, inTable / 4);  // about half the rows complemented
  } else {
    EXPECT_EQ(flipped, 0u);
  }
  }
}

/// A 2 x 1 light's n random samples (x in [-1, 1), y in [-1/2, 1/2), hash seed
/// `seed`) and their angles x offsets line table, as buildLut makes it.
detail::SampleTable lutTable(int n, int angles, int offsets, std::uint64_t seed) {
  detail::SampleTable S;
  S.n = n;
  S.words = (n + 63) / 64;
  S.hx = 1.0, S.hy = 0.5;
  S.x.assign(static_cast<std::size_t>(n) + 4, 0.0f);
  S.y.assign(static_cast<std::size_t>(n) + 4, 0.0f);
  for (int i = 0; i < n; ++i) {
    S.x[i] = static_cast<float>(randomFloat(seed, static_cast<std::size_t>(i), 0, 0, 0) * 2.0 - 1.0);
    S.y[i] = static_cast<float>(randomFloat(seed, static_cast<std::size_t>(i), 0, 0, 1) - 0.5);
  }
  S.lutAngles = angles, S.lutOffsets = offsets;
  detail::buildLut(S);
  return S;
}

TEST(AfsmKernel, LutRowsHoldTheSamplesOnTheClosedSideOfTheirBinsCentreLine) {
  // Each bin (t, j) of an A x O table stands for the line of diamond angle
  // (t + 1/2) 4 / A and L1-normalised offset d = -1 + (j + 1/2) 2 / O: its row holds
  // the samples with a X + b Y >= d (X = x / hx, Y = y / hy, (a, b) the direction of
  // unit L1 length). That is derived here for every bin from the direction alone and
  // compared with the row lutRow gives for the bin's centre line, which for an even A
  // is a stored row complemented in half the bins (samples within 1e-9 of the line,
  // where the closed and open sides differ, are skipped). Tables of power-of-two and
  // other sizes, even and odd A; N = 256 and 16 samples.
  struct Shape {
    int angles, offsets;
  };
  for (const Shape shape : {Shape{16, 8}, Shape{12, 6}, Shape{15, 8}, Shape{256, 256}})
    for (const int n : {256, 16}) {
      SCOPED_TRACE(std::to_string(shape.angles) + " x " + std::to_string(shape.offsets) + ", N " + std::to_string(n));
      detail::SampleTable S = lutTable(n, shape.angles, shape.offsets, 21);
      EXPECT_EQ(S.lut.size(), static_cast<std::size_t>(shape.angles % 2 ? shape.angles : shape.angles / 2) *
                                  static_cast<std::size_t>(shape.offsets * S.words));
      std::size_t compared = 0, set = 0;
      for (int t = 0; t < shape.angles; ++t) {
        // The direction of diamond angle p: along the L1 unit circle, counter-clockwise
        // from (1, 0), a quarter turn per unit of p.
        const double p = (t + 0.5) * 4.0 / shape.angles;
        const int q = static_cast<int>(p);
        const double f = p - q;
        const double corner[5][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}, {1, 0}};
        const double a = corner[q][0] * (1.0 - f) + corner[q + 1][0] * f;
        const double b = corner[q][1] * (1.0 - f) + corner[q + 1][1] * f;
        for (int j = 0; j < shape.offsets; ++j) {
          const double d = -1.0 + (j + 0.5) * 2.0 / shape.offsets;
          const detail::LutRow r = detail::lutRow(S, {a / S.hx, b / S.hy, -d});
          ASSERT_NE(r.row, nullptr);
          ASSERT_NE(r.row, S.lutFull.data());
          for (int i = 0; i < n; ++i) {
            const bool got = ((r.row[i >> 6] ^ r.flip) >> (i & 63)) & 1;
            const double s = a * (S.x[i] / S.hx) + b * (S.y[i] / S.hy);
            if (std::abs(s - d) < 1e-9) continue;
            EXPECT_EQ(got, s >= d) << "sample " << i << ", bin " << t << ", " << j;
            ++compared;
            set += got;
          }
        }
      }
      EXPECT_GT(compared, static_cast<std::size_t>(shape.angles * shape.offsets * n) * 9 / 10);
      EXPECT_GT(set, compared / 4);
      EXPECT_LT(set, compared * 3 / 4);
    }
}

TEST(AfsmKernel, LutMasksAreTheAndOfTheRowsWithinTheSamplesOnEveryPath) {
  // A pair's lut mask is the AND of its three edges' rows (lutRow: each word XOR its
  // flip), and holds no bit at or beyond N: a complemented row's last word has them
  // set at N = 16, and the AND of three complemented rows (edges of the second half of
  // the angles) keeps them unless it is limited to the samples. Random triples, every
  // fourth with all three edges in the second half; N = 16, 256 (one AVX2 step a pair)
  // and 1024 (four), on every path.
  for (const int n : {16, 256, 1024}) {
    SCOPED_TRACE("N " + std::to_string(n));
    const detail::SampleTable S = lutTable(n, 16, 16, 23);
    constexpr int kTriples = 16 * 40;
    std::vector<std::array<detail::Line, 3>> lines(kTriples);
    for (int j = 0; j < kTriples; ++j)
      for (int k = 0; k < 3; ++k) {
        auto u = [&](std::uint32_t d) {
          return static_cast<double>(randomFloat(29, static_cast<std::size_t>(j), static_cast<std::uint64_t>(k), 0, d));
        };
        // Direction angle in [0, 2 pi), or in [pi, 2 pi) (diamond angles 2 to 4: the
        // complemented half); an offset that keeps part of the light.
        const double angle = (j % 4 == 0 ? 1.0 + u(0) : 2.0 * u(0)) * 3.14159265358979;
        const double a = std::cos(angle), b = std::sin(angle);
        lines[j][k] = {a / S.hx, b / S.hy, (u(1) * 1.6 - 0.3) * (std::abs(a) + std::abs(b))};
      }
    // Independently of the batch: the AND of the three rows lutRow gives, bit by bit.
    std::vector<std::uint64_t> want(static_cast<std::size_t>(kTriples) * S.words, 0ull);
    std::size_t allFlipped = 0, set = 0;
    for (int j = 0; j < kTriples; ++j) {
      detail::LutRow r[3];
      int flipped = 0;
      bool none = false;
      for (int k = 0; k < 3; ++k) {
        r[k] = detail::lutRow(S, lines[j][k]);
        none |= !r[k].row;
        flipped += r[k].row && r[k].flip != 0;
      }
      allFlipped += flipped == 3;
      if (none) continue;
      for (int i = 0; i < n; ++i) {
        bool in = true;
        for (int k = 0; k < 3; ++k) in = in && (((r[k].row[i >> 6] ^ r[k].flip) >> (i & 63)) & 1);
        if (in) want[static_cast<std::size_t>(j) * S.words + (i >> 6)] |= 1ull << (i & 63);
        set += in;
      }
    }
    EXPECT_GT(allFlipped, static_cast<std::size_t>(kTriples / 8));
    EXPECT_GT(set, static_cast<std::size_t>(kTriples) * n / 20);  // masks with samples in them
    for (const SimdPath path : pathsOfThisCpu()) {
      std::vector<std::uint64_t> got(want.size(), 0ull);
      for (int b = 0; b < kTriples; b += 16) {
        detail::Line triples[16][3];
        for (int j = 0; j < 16; ++j)
          for (int k = 0; k < 3; ++k) triples[j][k] = lines[b + j][k];
        afsm::batchLutMasks(S, path, triples, 16, got.data() + static_cast<std::size_t>(b) * S.words);
      }
      for (int j = 0; j < kTriples; ++j)
        for (int w = 0; w < S.words; ++w)
          EXPECT_EQ(got[static_cast<std::size_t>(j) * S.words + w], want[static_cast<std::size_t>(j) * S.words + w])
              << simdPathName(path) << " triple " << j << " word " << w;
    }
  }
}

/// rectTable() with its samples: jittered, one per stratum, in a 2 x 1 light, as
/// prepareSampleTable lays them out (rows of 16, padded by 4 beyond a multiple of 4).
detail::SampleTable rectTableWithSamples(SimdPath path) {
  detail::SampleTable S = rectTable();
  S.words = 4;
  S.rowRepeat = ~0ull / ((1ull << S.cols) - 1ull);
  S.x.assign(static_cast<std::size_t>(S.n) + 4, 0.0f);
  S.y.assign(static_cast<std::size_t>(S.n) + 4, 0.0f);
  for (int i = 0; i < S.n; ++i) {
    S.x[i] = -1.0f + (static_cast<float>(i % S.cols) + randomFloat(5, static_cast<std::size_t>(i), 0, 0, 0)) / 8.0f;
    S.y[i] = -0.5f + (static_cast<float>(i / S.cols) + randomFloat(5, static_cast<std::size_t>(i), 0, 0, 1)) / 16.0f;
  }
  S.simd = path;
  return S;
}

TEST(AfsmKernel, BlockInsideTrianglesOfAHandPlacedTriangle) {
  // A triangle holding the whole light, tested over strata columns 5-6 (widened to
  // the group 4-7) of rows 2-3: exactly samples 4-7 of rows 2 and 3 are set, bits 36-39
  // and 52-55 of word 0. A second lane starts with columns 5-6 of those rows set, all
  // of the candidate strata but not of their groups: the early-out must not stop it
  // (one over the strata alone would), and it ends with the same bits.
  for (const SimdPath path : pathsOfThisCpu()) {
    const detail::SampleTable S = rectTableWithSamples(path);
    std::vector<std::uint64_t> masks(8, 0ull);
    const std::uint64_t group = 0xFull << 36 | 0xFull << 52;
    masks[4] = 0x3ull << 37 | 0x3ull << 53;
    detail::TriangleLanes lanes;
    for (int j = 0; j < 2; ++j) {
      // Edges of the triangle (-10, -10), (10, -10), (0, 10), counter-clockwise.
      const float A[3] = {0.0f, -20.0f, 20.0f}, B[3] = {20.0f, -10.0f, -10.0f}, C[3] = {200.0f, 100.0f, 100.0f};
      detail::TriangleLanes::Lane& t = lanes.lane[j];
      for (int l = 0; l < 3; ++l) t.A[l] = A[l], t.B[l] = B[l], t.C[l] = C[l];
      t.c0 = 5, t.c1 = 6, t.r0 = 2, t.r1 = 3;
      t.mask = masks.data() + 4 * j;
    }
    detail::blockInsideTriangles(S, lanes, 2);
    EXPECT_EQ(masks[0], group) << simdPathName(path);
    EXPECT_EQ(masks[4], group) << simdPathName(path);
    for (const int k : {1, 2, 3, 5, 6, 7}) EXPECT_EQ(masks[k], 0ull) << simdPathName(path) << " word " << k;
  }
}

TEST(AfsmKernel, BlockInsideTrianglesIsBlockInsideOnEveryPath) {
  // Random triangles across the light (lines from their vertices, some sliver-thin),
  // random candidate strata, masks empty, half set, or with every candidate set:
  // each lane's mask is what blockInside gives for it, on every path.
  constexpr int kBatches = 400;
  for (const SimdPath path : pathsOfThisCpu()) {
    const detail::SampleTable S = rectTableWithSamples(path);
    std::size_t changed = 0;
    for (int b = 0; b < kBatches; ++b) {
      const int count = 1 + b % 16;
      detail::TriangleLanes lanes;
      std::vector<std::uint64_t> masks(16 * 4), want(16 * 4);
      for (int j = 0; j < count; ++j) {
        auto u = [&](std::uint32_t d) {
          return static_cast<double>(randomFloat(13, static_cast<std::size_t>(b), static_cast<std::uint64_t>(j), 0, d));
        };
        double qx[3], qy[3];
        for (int k = 0; k < 3; ++k) qx[k] = (u(2 * k) * 2.0 - 1.0) * 1.2, qy[k] = (u(2 * k + 1) * 2.0 - 1.0) * 0.6;
        if (j % 5 == 0) qx[2] = qx[0] + 1e-3 * (qx[1] - qx[0]), qy[2] = qy[0] + 1e-3 * (qy[1] - qy[0]);
        const double area = (qx[1] - qx[0]) * (qy[2] - qy[0]) - (qx[2] - qx[0]) * (qy[1] - qy[0]);
        const double sg = area > 0.0 ? 1.0 : -1.0;
        detail::Line lines[3];
        for (int k = 0; k < 3; ++k) {
          const int k1 = (k + 1) % 3;
          const double dx = qx[k1] - qx[k], dy = qy[k1] - qy[k];
          lines[k] = {-dy * sg, dx * sg, (dy * qx[k] - dx * qy[k]) * sg};
          lanes.lane[j].A[k] = static_cast<float>(lines[k].A);
          lanes.lane[j].B[k] = static_cast<float>(lines[k].B);
          lanes.lane[j].C[k] = static_cast<float>(lines[k].C);
        }
        int c0 = static_cast<int>(u(6) * 16), c1 = static_cast<int>(u(7) * 16), r0 = static_cast<int>(u(8) * 16),
            r1 = static_cast<int>(u(9) * 16);
        if (c0 > c1) std::swap(c0, c1);
        if (r0 > r1) std::swap(r0, r1);
        lanes.lane[j].c0 = c0, lanes.lane[j].c1 = c1, lanes.lane[j].r0 = r0, lanes.lane[j].r1 = r1;
        for (int w = 0; w < 4; ++w) {
          const std::uint64_t bits = hashCombine(17, static_cast<std::size_t>(b), static_cast<std::uint64_t>(j), 0, w);
          masks[4 * j + w] = j % 3 == 0 ? 0ull : j % 3 == 1 ? bits : ~0ull;
        }
        if (j % 3 == 2) masks[4 * j + 1] = 0ull;  // full but for one word: full candidates in rows 0-3 and 8-15
        lanes.lane[j].mask = masks.data() + 4 * j;
        std::copy(masks.begin() + 4 * j, masks.begin() + 4 * j + 4, want.begin() + 4 * j);
        detail::blockInside(S, lines, 3, c0, c1, r0, r1, std::span<std::uint64_t>(want.data() + 4 * j, 4));
      }
      const std::vector<std::uint64_t> before = masks;
      detail::blockInsideTriangles(S, lanes, count);
      for (int w = 0; w < 4 * count; ++w) {
        changed += path == SimdPath::Scalar && want[w] != before[w];
        EXPECT_EQ(masks[w], want[w]) << simdPathName(path) << " batch " << b << " lane " << w / 4 << " word " << w % 4;
      }
      for (int w = 4 * count; w < 64; ++w) EXPECT_EQ(masks[w], 0ull) << "a lane beyond the count was written";
    }
    if (path == SimdPath::Scalar) {
      EXPECT_GT(changed, static_cast<std::size_t>(kBatches));  // tests that set samples
    }
  }
}

TEST(AfsmGrid, ColumnsOfALongTailedAxis) {
  // 64 columns over 1024 bins: one receiver in each bin but 500-531, which hold
  // 10,000 (312 or 313 each): n = 10,992. Bin h goes to column
  // floor(64 (c(h) / 4 + 3 h / 4096)), c(h) the fraction of receivers before it
  // (derived by hand): bin 500 has 500 before it, 64 (500 / 43968 + 1500 / 4096) =
  // 24.17; bin 531 has 10,188, 64 (10188 / 43968 + 1593 / 4096) = 39.72; bin 532 has
  // 10,500, 40.22; bin 1023 has 10,991, 63.98. So the bulk, 1/32 of the bounds, gets
  // columns 24-39 (a uniform grid would give it two).
  afsm::GridAxis axis;
  axis.bins = 1024;
  std::vector<std::uint32_t> counts(1024, 1u);
  for (int h = 500; h < 532; ++h) counts[h] = h - 500 < 16 ? 313u : 312u;
  axis.assignColumns(counts, 64, 0.25);
  ASSERT_EQ(axis.columnOf.size(), 1024u);
  EXPECT_EQ(axis.columnOf[0], 0);
  EXPECT_EQ(axis.columnOf[499], 24);
  EXPECT_EQ(axis.columnOf[500], 24);
  EXPECT_EQ(axis.columnOf[531], 39);
  EXPECT_EQ(axis.columnOf[532], 40);
  EXPECT_EQ(axis.columnOf[1023], 63);
  for (int h = 1; h < 1024; ++h) EXPECT_LE(axis.columnOf[h - 1], axis.columnOf[h]) << "bin " << h;
  // Without the count share: equal widths, 16 bins a column.
  axis.assignColumns(counts, 64, 0.0);
  for (int h = 0; h < 1024; ++h) EXPECT_EQ(axis.columnOf[h], h / 16) << "bin " << h;
}

TEST(AfsmGrid, ColumnIsMonotoneAndClampsTheTails) {
  // Bounds [-1, 1], 1024 bins, 64 columns by width: column(v) = floor((v + 1) 512) /
  // 16, clamped; huge and infinite positions go to the border columns, NaN to column
  // 0, and column never decreases along a sorted sweep.
  afsm::GridAxis axis;
  axis.lo = -1.0f;
  axis.hi = 1.0f;
  axis.bins = 1024;
  axis.perBin = 512.0;
  axis.assignColumns(std::vector<std::uint32_t>(1024, 1u), 64, 0.0);
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(axis.column(-inf), 0);
  EXPECT_EQ(axis.column(-1e30), 0);
  EXPECT_EQ(axis.column(-1.0), 0);
  EXPECT_EQ(axis.column(-0.5), 16);  // bin 256
  EXPECT_EQ(axis.column(0.0), 32);   // bin 512
  EXPECT_EQ(axis.column(0.999), 63);
  EXPECT_EQ(axis.column(1e30), 63);
  EXPECT_EQ(axis.column(inf), 63);
  EXPECT_EQ(axis.column(std::nan("")), 0);
  std::vector<double> sweep = {-inf, -1e300, -1e30, -3.0, inf, 1e300, 1e30, 3.0, 0.0, -0.0};
  for (int k = 0; k <= 4000; ++k) sweep.push_back(-2.0 + k * 1e-3);
  std::sort(sweep.begin(), sweep.end());
  for (std::size_t k = 1; k < sweep.size(); ++k)
    EXPECT_LE(axis.column(sweep[k - 1]), axis.column(sweep[k])) << sweep[k - 1] << " then " << sweep[k];
}

TEST(AfsmKernel, InfluenceBitsOfHandPlacedReceivers) {
  // The box of a triangle at 1 / z = 1 over [0, 1] x [0, 1], widened by the light's
  // half-extent 1 x (1 / z_t - 1 / z) x 1.0001 for a receiver at 1 / z, plus a slack
  // of 1e-4 (|a| + 1e-6) of the receiver's own coordinate. So at 1 / z = 0.5 a
  // receiver near a = 1.5 is inside up to 1.50005 + 0.00015 = 1.5002 (derived by
  // hand), one near -0.5 down to -0.5001; at 1 / z = 0.9 one near b = 1.1 up to
  // 1.10001 + 0.00011 = 1.10012. Receivers 0-9 as below, then the
  // same ten again from 10 on, so that whole groups of eight and a tail are taken.
  const float box[7] = {1.0f, 0.0f, 1.0f, 0.0f, 1.0f, 1.0f, 1.0f};
  const afsm::Receiver r[10] = {
      {0.5f, 0.5f, 0.5f, 0},   {1.5f, 0.5f, 0.5f, 1},   {1.5f, 0.5f, 0.9f, 2},  {1.5004f, 0.5f, 0.5f, 3},
      {-0.5f, -0.5f, 0.5f, 4}, {0.5f, -0.2f, 0.9f, 5},   {0.5f, 1.1f, 0.9f, 6},  {0.5f, 1.2f, 0.9f, 7},
      {std::nanf(""), 0.5f, 0.5f, 8}, {1e30f, 0.5f, 0.5f, 9}};
  // in: 0, 1, 4, 6 (1.1 < 1.10012), 8 (a NaN compares false: flagged, and the depth
  // test after the scan decides); out: 2, 3, 5, 7, 9.
  const std::uint64_t want10 = 0b0101010011u;
  std::vector<afsm::Receiver> rc;
  for (int k = 0; k < 30; ++k) rc.push_back(r[k % 10]);
  for (const SimdPath path : pathsOfThisCpu())
    for (std::size_t n : {std::size_t{0}, std::size_t{7}, std::size_t{10}, std::size_t{30}}) {
      SCOPED_TRACE(std::string(simdPathName(path)) + ", n " + std::to_string(n));
      std::uint64_t words[4] = {~0ull, ~0ull, ~0ull, ~0ull};
      afsm::influenceBits(path, rc.data(), n, box, words);
      const std::uint64_t all = want10 | want10 << 10 | want10 << 20;
      const std::uint64_t upTo = n >= 64 ? ~0ull : (1ull << n) - 1;
      // (No receivers: no word is written.)
      EXPECT_EQ(words[0], n > 0 ? all & upTo : ~0ull);
      EXPECT_EQ(words[1], ~0ull);
    }
}

TEST(AfsmKernel, InfluenceBitsAreTheSameOnEveryPath) {
  // Random receivers around random boxes (and some NaN, infinite and huge values),
  // a third of them on one of the box's four bounds for their own depth or an ulp to
  // either side (where a change in the order of the operations flips the answer),
  // every count from 0 to 256: each path's bits against the scalar path's, and 0
  // beyond n.
  std::vector<afsm::Receiver> rc(256);
  std::size_t flagged = 0;
  for (int trial = 0; trial < 40; ++trial) {
    auto u = [&](std::uint64_t i, std::uint32_t d) {
      return randomFloat(23, static_cast<std::size_t>(trial), i, 0, d);
    };
    const float box[7] = {0.5f + u(0, 0), -0.5f + u(0, 1) * 0.5f, 0.1f + u(0, 2) * 0.5f,
                          -0.5f + u(0, 3) * 0.5f, 0.1f + u(0, 4) * 0.5f, u(0, 5), u(0, 6)};
    for (std::size_t i = 0; i < rc.size(); ++i) {
      rc[i] = {2.0f * u(i + 1, 0) - 1.0f, 2.0f * u(i + 1, 1) - 1.0f, u(i + 1, 2) * 1.5f,
               static_cast<std::uint32_t>(i)};
      if (i % 3 == 1) {
        // The bound v = edge +- (w kw + 1e-4 (|v| + 1e-6)) solved for v by iteration
        // (it moves by 1e-4 of v's change), then nudged by 0 or 1 ulp.
        const int side = static_cast<int>(i / 3) % 4;  // a low, a high, b low, b high
        const float kw = (box[0] - rc[i].invZ) * 1.0001f, w = side < 2 ? box[5] : box[6];
        const float edge = box[1 + side];
        const bool high = side % 2 == 1;
        float v = edge;
        for (int it = 0; it < 6; ++it) {
          const float slackV = 1e-4f * (std::abs(v) + 1e-6f);
          v = high ? edge + w * kw + slackV : edge - w * kw - slackV;
        }
        const int nudge = static_cast<int>(i / 12) % 3;  // on it, one ulp out, one ulp in
        if (nudge == 1) v = std::nextafter(v, high ? 1e30f : -1e30f);
        if (nudge == 2) v = std::nextafter(v, high ? -1e30f : 1e30f);
        (side < 2 ? rc[i].a : rc[i].b) = v;
      }
      if (i % 37 == 5) rc[i].a = std::nanf("");
      if (i % 41 == 7) rc[i].b = -std::numeric_limits<float>::infinity();
      if (i % 43 == 9) rc[i].invZ = 1e30f;
    }
    for (std::size_t n = 0; n <= rc.size(); n += trial % 2 ? 1 : 7) {
      std::uint64_t want[4] = {~0ull, ~0ull, ~0ull, ~0ull};
      afsm::influenceBits(SimdPath::Scalar, rc.data(), n, box, want);
      for (std::size_t w = (n + 63) / 64; w < 4; ++w) want[w] = 0;  // (not written beyond n)
      for (std::size_t i = n; i < (n + 63) / 64 * 64; ++i) ASSERT_EQ((want[i / 64] >> (i % 64)) & 1, 0u) << i;
      if (n == rc.size())
        for (const std::uint64_t w : want) flagged += static_cast<std::size_t>(std::popcount(w));
      for (const SimdPath path : pathsOfThisCpu()) {
        std::uint64_t got[4] = {~0ull, ~0ull, ~0ull, ~0ull};  // every word up to n must be written
        afsm::influenceBits(path, rc.data(), n, box, got);
        for (std::size_t w = 0; w < (n + 63) / 64; ++w)
          ASSERT_EQ(got[w], want[w]) << simdPathName(path) << " trial " << trial << " n " << n << " word " << w;
      }
    }
  }
  EXPECT_GT(flagged, 40u * 256u / 8u);  // enough receivers inside to compare on
}

TEST(AfsmTriangles, PhasesOfHandPlacedTriangles) {
  // The light frame is the world's (light centre at the origin, the normal along +z),
  // the light 2 x 1. Triangle 0 at z = 1 is wound so that its normal (v1 - v0) x
  // (v2 - v0) = (0, 0, -1) points at the light: the whole light is on its front side,
  // phase 0. Triangle 1 is the same wound the other way (phase 1); 2 lies behind the
  // light's plane and 3 behind the deepest receiver (both skipped); 4 stands in the
  // plane x = 0.5, which cuts the light (phase 1); 5 is triangle 1 in a closed object,
  // the whole light behind it: skipped as back-facing with the back-face rule, phase 1
  // without it.
  WorldGeometry world;
  world.wsPositions = {{0, 0, 1}, {0, 1, 1}, {1, 0, 1},        // 0-2
                       {0, 0, -1}, {0, 1, -1}, {1, 0, -1},     // 3-5
                       {0, 0, 9}, {0, 1, 9}, {1, 0, 9},        // 6-8
                       {0.5, 0, 1}, {0.5, 1, 1}, {0.5, 0, 2}};  // 9-11
  world.triangles = {{0, 1, 2}, {0, 2, 1}, {3, 4, 5}, {6, 7, 8}, {9, 10, 11}, {0, 2, 1}};
  world.triObject = {0, 0, 0, 0, 0, 1};
  world.wsNormals.assign(world.wsPositions.size(), glm::vec3(0.0f));
  detail::SampleTable S = rectTable();
  S.maxX = 1.0, S.maxY = 0.5;
  const std::vector<bool> closed = {false, true};
  for (bool backfaceSkip : {true, false}) {
    SCOPED_TRACE(backfaceSkip ? "back-face rule" : "no back-face rule");
    const afsm::LightFrame frame{glm::dvec3(0.0), {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    afsm::TrianglePhases phases;
    afsm::classifyTriangles(world, frame, S, closed, backfaceSkip, 5.0f, phases);
    ASSERT_EQ(phases.bits[0].size(), 1u);
    ASSERT_EQ(phases.bits[1].size(), 1u);
    EXPECT_EQ(phases.bits[0][0], 0b000001u);
    EXPECT_EQ(phases.bits[1][0], backfaceSkip ? 0b010010u : 0b110010u);
    EXPECT_EQ(phases.backface, backfaceSkip ? 1u : 0u);
    // Each phase's triangles, set up in triangle order.
    std::vector<afsm::TriLS> tris;
    afsm::setupTriangles(world, frame, S, 5.0f, phases, 1, 0, world.triangles.size(), tris);
    ASSERT_EQ(tris.size(), backfaceSkip ? 2u : 3u);
    EXPECT_EQ(tris[0].lightSide, -1);
    EXPECT_EQ(tris[0].zmin, 1.0f);
    EXPECT_EQ(tris[1].lightSide, 0);
    EXPECT_EQ(tris[1].a0, 0.25f);  // x / z of (0.5, 0, 2)
    afsm::setupTriangles(world, frame, S, 5.0f, phases, 0, 1, world.triangles.size(), tris);
    EXPECT_TRUE(tris.empty());
    // The mirrored pass (receivers behind the light) of the world mirrored in z = 0:
    // the same light-space triangles, each wound the other way in the world, so 0
    // now faces away from the light and 1 and 5 face it (5 is no longer back-facing).
    WorldGeometry mirrored = world;
    for (glm::vec3& p : mirrored.wsPositions) p.z = -p.z;
    afsm::LightFrame behind = frame;
    behind.sign = -1.0;
    afsm::classifyTriangles(mirrored, behind, S, closed, backfaceSkip, 5.0f, phases);
    EXPECT_EQ(phases.bits[0][0], 0b100010u);
    EXPECT_EQ(phases.bits[1][0], 0b010001u);
    EXPECT_EQ(phases.backface, 0u);
  }
}

TEST(AfsmTriangles, ChunksHoldTheirCountOfAPhase) {
  // 200 triangles, phase 0 every third (t = 0, 3, ..., 198: 67 of them).
  afsm::TrianglePhases phases;
  phases.bits[0].assign(4, 0);
  phases.bits[1].assign(4, 0);
  for (std::size_t t = 0; t < 200; ++t) phases.bits[t % 3 == 0 ? 0 : 1][t / 64] |= 1ull << (t % 64);
  EXPECT_EQ(phases.chunkEnd(0, 0, 10, 200), 28u);     // 0 ... 27: ten
  EXPECT_EQ(phases.chunkEnd(0, 28, 22, 200), 94u);    // 30 ... 93, across a word
  EXPECT_EQ(phases.chunkEnd(0, 64, 1, 200), 67u);     // 66
  EXPECT_EQ(phases.chunkEnd(0, 0, 67, 200), 199u);    // all of them
  EXPECT_EQ(phases.chunkEnd(0, 28, 100, 200), 200u);  // fewer left than asked
  EXPECT_EQ(phases.chunkEnd(1, 0, 128, 200), 192u);   // 1, 2, 4, 5, ...: the 128th is 3 x 64 - 1
}

/// T's plane, scale and light side from its vertices, as a deep triangle's (what the
/// culls read); false where T is degenerate (normal shorter than minNormal).
bool finishDeepTriangle(const detail::SampleTable& S, std::int8_t lightSide, double minNormal, afsm::TriLS& T) {
  const glm::dvec3 n = glm::cross(T.v[1] - T.v[0], T.v[2] - T.v[0]);
  if (!(glm::length(n) > minNormal)) return false;
  T.n = glm::normalize(n);
  T.d = glm::dot(T.n, T.v[0]);
  T.scale = std::max(S.maxX, S.maxY);
  for (const glm::dvec3& p : T.v) T.scale = std::max({T.scale, std::abs(p.x), std::abs(p.y), std::abs(p.z)});
  T.lightSide = lightSide;
  T.deep = true;
  return true;
}

TEST(AfsmKernel, BatchCullsAreTheDeepTrianglesCullsOnEveryPath) {
  // Deep triangles (some crossing the light's plane z = 0, some with the whole light
  // on one side of their plane) and receivers around them, some placed on the
  // triangle's plane or on a pyramid's side plane through a vertex (where the
  // tolerances decide): every path's culls are onLightSide's and outsideLightPyramid's.
  detail::SampleTable S = rectTable();
  S.maxX = 0.9, S.maxY = 0.45;
  std::size_t planes = 0, pyramids = 0;
  for (int t = 0; t < 200; ++t) {
    auto u = [&](std::uint32_t d) {
      return static_cast<double>(randomFloat(13, static_cast<std::size_t>(t), 0, 0, d)) * 2.0 - 1.0;
    };
    afsm::TriLS T;
    for (int v = 0; v < 3; ++v)
      T.v[v] = {4.0 * u(3 * v), 4.0 * u(3 * v + 1), t % 3 == 0 ? 3.0 * u(3 * v + 2) : 2.0 + 2.0 * u(3 * v + 2)};
    if (!finishDeepTriangle(S, static_cast<std::int8_t>(t % 4 == 0 ? 0 : (t % 2 ? 1 : -1)), 1e-6, T)) continue;
    glm::dvec3 os[16];
    for (int j = 0; j < 16; ++j) {
      auto w = [&](std::uint32_t d) {
        return static_cast<double>(randomFloat(17, static_cast<std::size_t>(t), static_cast<std::uint64_t>(j), 0, d)) *
                   2.0 -
               1.0;
      };
      os[j] = {6.0 * w(0), 6.0 * w(1), 3.0 + 3.0 * w(2)};
      if (j % 5 == 1) os[j] -= T.n * (glm::dot(T.n, os[j]) - T.d);                  // on the triangle's plane
      if (j % 5 == 2) os[j].x = S.maxX + (T.v[0].x - S.maxX) * os[j].z / T.v[0].z;  // a side plane through v0
    }
    for (const SimdPath path : pathsOfThisCpu()) {
      std::int32_t out[16][2];
      afsm::batchCulls(T, S, path, os, 16, out);
      for (int j = 0; j < 16; ++j) {
        const bool plane = afsm::onLightSide(T, &os[j], 1), pyramid = afsm::outsideLightPyramid(T, os[j], S);
        EXPECT_EQ(out[j][0], plane ? 1 : 0) << simdPathName(path) << " triangle " << t << " receiver " << j;
        EXPECT_EQ(out[j][1], pyramid ? 1 : 0) << simdPathName(path) << " triangle " << t << " receiver " << j;
        if (path == SimdPath::Scalar) planes += plane, pyramids += pyramid;
      }
    }
  }
  EXPECT_GT(planes, 100u);  // both answers occur often enough to compare on
  EXPECT_GT(pyramids, 100u);

  // Triangles outside one side plane of a receiver's pyramid but for one vertex on it
  // (the tolerance decides, and the answer is no cull unless another plane has it):
  // f(p) = o.z (p.y + Y) - (o.y + Y) p.z for the y = -Y plane, and so on, with p.z in
  // the slab; v0 at f = 0, v1 and v2 at f = -+1 on the outer side.
  std::size_t touching = 0;
  for (int t = 0; t < 64; ++t) {
    auto u = [&](std::uint32_t d) {
      return static_cast<double>(randomFloat(19, static_cast<std::size_t>(t), 0, 0, d));
    };
    const glm::dvec3 o = {4.0 * u(0) - 2.0, 4.0 * u(1) - 2.0, 2.0 + 3.0 * u(2)};
    const int plane = t % 4;  // x = +X, x = -X, y = +Y, y = -Y
    const bool alongX = plane < 2;
    const double edge = plane % 2 == 0 ? (alongX ? S.maxX : S.maxY) : -(alongX ? S.maxX : S.maxY);
    const double outward = plane % 2 == 0 ? 1.0 : -1.0;
    afsm::TriLS T;
    for (int v = 0; v < 3; ++v) {
      const double pz = o.z * (0.2 + 0.6 * u(3 + static_cast<std::uint32_t>(v)));
      const double f = v == 0 ? 0.0 : outward;
      // o.z (q - edge) - (oq - edge) pz = f  =>  q = ((oq - edge) pz + f) / o.z + edge
      const double oq = alongX ? o.x : o.y;
      const double q = ((oq - edge) * pz + f) / o.z + edge;
      const double other = 4.0 * u(6 + static_cast<std::uint32_t>(v)) - 2.0;
      T.v[v] = alongX ? glm::dvec3(q, other, pz) : glm::dvec3(other, q, pz);
    }
    if (!finishDeepTriangle(S, 0, 1e-9, T)) continue;
    const bool want = afsm::outsideLightPyramid(T, o, S);
    touching += !want;
    for (const SimdPath path : pathsOfThisCpu()) {
      std::int32_t out[1][2];
      afsm::batchCulls(T, S, path, &o, 1, out);
      EXPECT_EQ(out[0][1], want ? 1 : 0) << simdPathName(path) << " touching triangle " << t << ", plane " << plane;
    }
  }
  EXPECT_GT(touching, 32u);  // most are not culled: the touching vertex decides
}

}  // namespace
}  // namespace penumbra
