// Internal: light samples in the light's plane and half-plane tests over them,
// shared by afsm and bitmask (not a public header).
#pragma once

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "penumbra/core/sampling.h"
#include "penumbra/core/simd.h"
#include "penumbra/shadows/filtering.h"  // fastFloor

namespace penumbra::detail {

/// The light samples in light-plane coordinates, SoA, plus what the tests need.
struct SampleTable {
  int n = 0, words = 0, cols = 1, rows = 1;
  std::uint64_t rowRepeat = 1;  // ~0 / (2^cols - 1) (1 for cols = 64): a row's bits times it repeat every row of a word
  std::vector<float> x, y;     // padded to a multiple of 4, plus 4 (the padding is loaded, never set in a mask)
  bool rectStrata = false;     // rect light without rotation: sample i is in stratum (i % cols, i / cols)
  double w = 0, h = 0;         // rect size (strata bounds)
  double invW = 0, invH = 0;   // 1 / w, 1 / h (strataRange)
  double hx = 1, hy = 1;       // half-extent used to normalise coordinates for the LUT
  double maxX = 0, maxY = 0;   // largest |x|, |y| of any sample (influence widening)
  // LUT of lutAngles x lutOffsets lines (lutRow). `lut` holds the masks (`words` words
  // each) of the first lutStoredAngles angles: lutAngles / 2 of them when lutAngles is
  // even (buildLut: the other half are these rows complemented), else all.
  int lutAngles = 0, lutOffsets = 0, lutStoredAngles = 0;
  std::vector<std::uint64_t> lut;
  std::vector<std::uint64_t> lutFull;  // `words` words: all n samples set (no bit at or beyond n)
  SimdPath simd = SimdPath::Scalar;  // blockInside's path (core/simd.h): any gives the same masks
};

/// The bits of a mask's last word that hold samples (samples 64 (words - 1) to n - 1).
[[nodiscard]] inline std::uint64_t lastWordBits(const SampleTable& S) {
  const int rem = S.n - 64 * (S.words - 1);
  return rem == 64 ? ~0ull : (1ull << rem) - 1ull;
}

/// Whether every one of the table's n samples is set in `mask` (a fully blocked
/// receiver: further tests cannot change it).
/// (One AND over the words, without a branch per word: which word first has a clear
/// bit is unpredictable.)
[[nodiscard]] inline bool allSamplesSet(const SampleTable& S, std::span<const std::uint64_t> mask) {
  std::uint64_t all = mask[S.words - 1] | ~lastWordBits(S);
  for (int k = 0; k + 1 < S.words; ++k) all &= mask[k];
  return all == ~0ull;
}

/// A half-plane A sx + B sy + C >= 0 in the light plane.
struct Line {
  double A, B, C;
};

/// Diamond angle of direction (a, b), a cheap monotone stand-in for atan2 in [0, 4).
inline double diamondAngle(double a, double b) {
  const double s = std::abs(a) + std::abs(b);
  const double t = b / s;
  if (a >= 0.0) return b >= 0.0 ? t : 4.0 + t;  // quadrants I and IV
  return 2.0 - t;                                 // quadrants II and III
}

/// The unit-L1 direction of diamond angle p (inverse of diamondAngle).
inline void diamondDirection(double p, double& a, double& b) {
  if (p < 1.0) {
    b = p;
    a = 1.0 - p;
  } else if (p < 3.0) {
    b = 2.0 - p;
    a = -(1.0 - std::abs(b));
  } else {
    b = p - 4.0;
    a = 1.0 - std::abs(b);
  }
}

/// A mask of the line table, as lutRow gives it: the samples of word k are
/// row[k] ^ flip, with word S.words - 1 then limited to lastWordBits(S) (a
/// complemented row's bits beyond the samples are set).
struct LutRow {
  const std::uint64_t* row = nullptr;  // nullptr: none of the light's samples
  std::uint64_t flip = 0;              // 0, or ~0 for a row stored as its complement
};

/// The table's mask for half-plane l (see afsm.h: diamond angle, L1-normalised offset):
/// S.lutFull for a half-plane holding the whole light, none (a null row) for one that
/// holds none of it, else the row of its angle and offset bin. A bin of the second
/// half of the angles (t >= lutStoredAngles) has the opposite direction of bin
/// t - lutAngles / 2; its offset bins' centres are those of that bin's mirrored
/// (bin lutOffsets - 1 - j), so its row is that row complemented. The two differ
/// only for samples on the bin's centre line (the stored row's half-plane is closed,
/// its complement open): exactly on it for power-of-two lutAngles and lutOffsets,
/// within the rounding of the centres (an ulp or so) for others.
[[nodiscard]] LutRow lutRow(const SampleTable& S, const Line& l);
/// How many of `lutAngles` angles the table stores (buildLut): half of an even count,
/// else all.
[[nodiscard]] inline int lutStoredAngles(int lutAngles) { return lutAngles % 2 == 0 ? lutAngles / 2 : lutAngles; }
/// Builds S.lut: the rows of the first S.lutStoredAngles angles of S.lutAngles x
/// S.lutOffsets lines, each the samples on the closed side of its bin's centre line;
/// and S.lutFull.
void buildLut(SampleTable& S);

/// Fills `table` with the samples of `set` on `light` in light-plane coordinates
/// (and, with lutAngles > 0, the line table).
void prepareSampleTable(const LightSampleSet& set, const Emitter& light, int lutAngles, int lutOffsets, SampleTable& table);

/// Sets, in `mask`, the samples inside all `nl` half-planes (closed), testing the
/// strata columns [c0, c1] x rows [r0, r1] widened to groups of four (extra samples
/// of a group are tested too, which is still exact), with S.simd's instructions.
void blockInside(const SampleTable& S, const Line* lines, int nl, int c0, int c1, int r0, int r1,
                 std::span<std::uint64_t> mask);

/// Up to kMax triangles' tests, each for its own mask: blockInside of three lines
/// for every lane, by one call (a lane's lines already in single precision, as
/// blockInside rounds them). The masks must be distinct.
/// (One struct per lane: with the lanes' fields in separate arrays, GCC 12 at -O3
/// addressed the mask pointers from a null base in the AVX2 loop and, once the
/// early-out was removed, dropped the whole call as having no effect.)
struct TriangleLanes {
  static constexpr int kMax = 16;
  struct Lane {
    float A[3], B[3], C[3];
    std::int32_t c0, c1, r0, r1;
    std::uint64_t* mask;
  };
  Lane lane[kMax];
};
void blockInsideTriangles(const SampleTable& S, const TriangleLanes& lanes, int count);

/// Strata of a rect light that meet the light-plane box [x0, x1] x [y0, y1], widened
/// against rounding (by a relative 1e-9 of the light: extra strata only cost tests,
/// since blockInside tests each sample); false if none. For other lights, all strata.
/// (Inline: it runs once per pair test, and the call cost as much as its body.)
inline bool strataRange(const SampleTable& S, double x0, double x1, double y0, double y1, int& c0, int& c1, int& r0,
                        int& r1) {
  c0 = 0;
  c1 = S.cols - 1;
  r0 = 0;
  r1 = S.rows - 1;
  if (!S.rectStrata) return true;
  // floor(clamp(t + 1/2) n) of t = x / w, by a multiplication and fastFloor (this ran
  // once per pair test and took 11% of afsm's time on the dragon: four divisions and
  // four calls to floor). The 1e-9 widening covers the rounding of
  // x * (1 / w) against x / w, so the strata include every one the division gives.
  // A NaN bound keeps the whole range on its side.
  auto cell = [](double t, int n, int ifNaN) {
    if (t != t) return ifNaN;
    return fastFloor(std::clamp(t + 0.5, -1.0, 2.0) * n);  // |v| <= 2n: exact
  };
  c0 = std::max(c0, cell(x0 * S.invW - 1e-9, S.cols, 0));
  c1 = std::min(c1, cell(x1 * S.invW + 1e-9, S.cols, S.cols - 1));
  r0 = std::max(r0, cell(y0 * S.invH - 1e-9, S.rows, 0));
  r1 = std::min(r1, cell(y1 * S.invH + 1e-9, S.rows, S.rows - 1));
  return c0 <= c1 && r0 <= r1;
}

}  // namespace penumbra::detail
