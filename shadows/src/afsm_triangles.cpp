// afsm step 2a: triangles classified into two phases, in light space, their planes,
// and the exact culls of deep triangles (afsm_internal.h; the reasoning is in afsm.cpp, step 2).
#include <algorithm>
#include <bit>
#include <cmath>

#include "afsm_internal.h"
#include "penumbra/core/error.h"

namespace penumbra::afsm {

namespace {

/// T's plane and the side of it the light is on (see TriLS).
void setPlane(TriLS& T, const SampleTable& S) {
  const glm::dvec3 c = glm::cross(T.v[1] - T.v[0], T.v[2] - T.v[0]);
  const double len = glm::length(c);
  double scale = S.maxX + S.maxY;
  for (const glm::dvec3& v : T.v) scale = std::max({scale, std::abs(v.x), std::abs(v.y), std::abs(v.z)});
  T.scale = scale;
  if (!(len > 0.0)) return;  // degenerate: lightSide stays 0 (never culled)
  T.n = c / len;
  T.d = glm::dot(T.n, T.v[0]);
  double lo = 1e300, hi = -1e300;
  for (int sx = -1; sx <= 1; sx += 2)
    for (int sy = -1; sy <= 1; sy += 2) {
      const double e = T.n.x * (sx * S.maxX) + T.n.y * (sy * S.maxY) - T.d;
      lo = std::min(lo, e);
      hi = std::max(hi, e);
    }
  T.lightSide = static_cast<std::int8_t>(lo > T.tol() ? 1 : hi < -T.tol() ? -1 : 0);
}

enum class Verdict { Keep, Skip, Backface };

/// T for world triangle t, or why it cannot block any receiver.
Verdict makeTriangle(const WorldGeometry& world, const LightFrame& frame, const SampleTable& S,
                     const std::vector<bool>* closed, float globalZmax, std::size_t t, TriLS& T) {
  const glm::uvec3 idx = world.triangles[t];
  for (int k = 0; k < 3; ++k) T.v[k] = frame.toLight(glm::dvec3(world.wsPositions[idx[k]]));
  const double zmin = std::min({T.v[0].z, T.v[1].z, T.v[2].z});
  if (zmin >= globalZmax) return Verdict::Skip;                               // behind every receiver
  if (std::max({T.v[0].z, T.v[1].z, T.v[2].z}) <= 0.0) return Verdict::Skip;  // behind the light plane
  if (closed && (*closed)[world.triObject[t]]) {
    // Entire light behind the triangle's (outward) plane: never the first hit.
    const glm::dvec3 n = glm::cross(T.v[1] - T.v[0], T.v[2] - T.v[0]);
    bool allBehind = true;
    for (int sx = -1; sx <= 1 && allBehind; sx += 2)
      for (int sy = -1; sy <= 1 && allBehind; sy += 2)
        // (times frame.sign: the mirrored frame reverses every cross product)
        allBehind = frame.sign * glm::dot(n, glm::dvec3(sx * S.maxX, sy * S.maxY, 0.0) - T.v[0]) < 0.0;
    if (allBehind) return Verdict::Backface;
  }
  // Image bounding box of the part in front of the light plane (clip z at a
  // small epsilon: the part behind cannot block front receivers).
  const double eps = 1e-9 * std::max(1.0, static_cast<double>(globalZmax));
  double ia0 = 1e300, ia1 = -1e300, ib0 = 1e300, ib1 = -1e300;
  auto addPoint = [&](const glm::dvec3& q) {
    const double z = std::max(q.z, eps);
    ia0 = std::min(ia0, q.x / z);
    ia1 = std::max(ia1, q.x / z);
    ib0 = std::min(ib0, q.y / z);
    ib1 = std::max(ib1, q.y / z);
  };
  for (int k = 0; k < 3; ++k) {
    const glm::dvec3 &p = T.v[k], &q = T.v[(k + 1) % 3];
    if (p.z > eps) addPoint(p);
    if ((p.z > eps) != (q.z > eps)) addPoint(p + (q - p) * ((eps - p.z) / (q.z - p.z)));
  }
  T.zmin = static_cast<float>(std::max(zmin, eps));
  // The box test widens by the nearest depth for the whole triangle: tight for
  // small triangles, loose for deep ones (floors, walls, anything crossing the
  // light's plane), which get the per-receiver plane and pyramid tests too.
  T.deep = std::max({T.v[0].z, T.v[1].z, T.v[2].z}) - zmin > 0.05 * std::max(zmin, 0.0);
  T.a0 = static_cast<float>(ia0);
  T.a1 = static_cast<float>(ia1);
  T.b0 = static_cast<float>(ib0);
  T.b1 = static_cast<float>(ib1);
  setPlane(T, S);
  return Verdict::Keep;
}

/// Blocks of triangles classified or set up by one task: a multiple of 64, so that
/// each task writes whole words of the phases' bits.
constexpr std::size_t kTriangleBlock = 4096;
static_assert(kTriangleBlock % 64 == 0);

/// Bits [b0, b1) of `bits`, counted.
std::size_t countBits(const std::vector<std::uint64_t>& bits, std::size_t b0, std::size_t b1) {
  std::size_t n = 0;
  for (std::size_t b = b0; b < b1;) {
    const std::size_t w = b / 64, lo = b % 64, hi = std::min<std::size_t>(64, lo + (b1 - b));
    const std::uint64_t keep = (hi == 64 ? ~0ull : (1ull << hi) - 1) & ~((1ull << lo) - 1);
    n += static_cast<std::size_t>(std::popcount(bits[w] & keep));
    b += hi - lo;
  }
  return n;
}

}  // namespace

void classifyTriangles(const WorldGeometry& world, const LightFrame& frame, const SampleTable& S,
                       const std::vector<bool>& closed, bool backfaceSkip, float globalZmax, TrianglePhases& out) {
  const std::size_t nt = world.triangles.size(), nBlocks = (nt + kTriangleBlock - 1) / kTriangleBlock;
  for (auto& b : out.bits) b.assign((nt + 63) / 64, 0);
  std::vector<std::uint64_t> backface(nBlocks, 0);
  parallelFor(0, nBlocks, 1, [&](std::size_t c) {
    for (std::size_t t = c * kTriangleBlock; t < std::min(nt, (c + 1) * kTriangleBlock); ++t) {
      TriLS T;  // fresh: makeTriangle leaves a degenerate triangle's plane at its defaults
      const Verdict v = makeTriangle(world, frame, S, backfaceSkip ? &closed : nullptr, globalZmax, t, T);
      backface[c] += v == Verdict::Backface;
      if (v != Verdict::Keep) continue;
      // (lightSide times frame.sign, as above: the light in front of the wound plane)
      const int phase = T.lightSide * frame.sign > 0.0 ? 0 : 1;
      out.bits[phase][t / 64] |= 1ull << (t % 64);
    }
  });
  out.backface = 0;
  for (std::uint64_t b : backface) out.backface += b;
}

std::size_t TrianglePhases::count(int phase) const { return countBits(bits[phase], 0, 64 * bits[phase].size()); }

std::size_t TrianglePhases::chunkEnd(int phase, std::size_t first, std::size_t count, std::size_t triangles) const {
  const std::vector<std::uint64_t>& b = bits[phase];
  std::size_t t = first;
  // Whole words while they fit, then bit by bit.
  while (t < triangles && count > 0) {
    if (t % 64 == 0 && t + 64 <= triangles) {
      const std::size_t n = static_cast<std::size_t>(std::popcount(b[t / 64]));
      if (n <= count) {
        count -= n;
        t += 64;
        continue;
      }
    }
    count -= (b[t / 64] >> (t % 64)) & 1;
    ++t;
  }
  return t;
}

void setupTriangles(const WorldGeometry& world, const LightFrame& frame, const SampleTable& S, float globalZmax,
                    const TrianglePhases& phases, int phase, std::size_t first, std::size_t last,
                    std::vector<TriLS>& out) {
  PENUMBRA_CHECK(first <= last && last <= world.triangles.size() && phase >= 0 && phase < TrianglePhases::kPhases,
                 "triangles [", first, ", ", last, ") of ", world.triangles.size(), ", phase ", phase);
  PENUMBRA_CHECK(phases.bits[phase].size() == (world.triangles.size() + 63) / 64, "phase ", phase, " has ",
                 phases.bits[phase].size(), " words for ", world.triangles.size(), " triangles");
  const std::vector<std::uint64_t>& bits = phases.bits[phase];
  // Counted from the phase's bits, then made straight into place, so that the
  // triangles are never held twice. Blocks in order: the list is in triangle order
  // for any thread count.
  const std::size_t nt = last - first, nBlocks = (nt + kTriangleBlock - 1) / kTriangleBlock;
  std::vector<std::size_t> at(nBlocks + 1, 0);
  for (std::size_t c = 0; c < nBlocks; ++c)
    at[c + 1] = at[c] + countBits(bits, first + c * kTriangleBlock, first + std::min(nt, (c + 1) * kTriangleBlock));
  out.resize(at[nBlocks]);
  out.shrink_to_fit();
  parallelFor(0, nBlocks, 1, [&](std::size_t c) {
    std::size_t k = at[c];
    for (std::size_t t = first + c * kTriangleBlock; t < first + std::min(nt, (c + 1) * kTriangleBlock); ++t) {
      if (!((bits[t / 64] >> (t % 64)) & 1)) continue;
      TriLS T;
      const Verdict v = makeTriangle(world, frame, S, nullptr, globalZmax, t, T);
      PENUMBRA_CHECK(v == Verdict::Keep, "triangle ", t, " was classified as kept in phase ", phase,
                     " but is now skipped");
      out[k++] = T;
    }
  });
}

/// True when the points `ps` (every receiver of a tile: the 8 corners of its frustum
/// piece; or one receiver) are all strictly on the light's side of T's plane: then
/// every segment from them to a light point (inside the convex hull of the points and
/// the light's rectangle) stays on that side and cannot meet T. This bounds the
/// regions of triangles that cross the light's plane, which are otherwise unbounded
/// (Sponza's walls and floors, most of its pairs).
bool onLightSide(const TriLS& T, const glm::dvec3* ps, int n) {
  if (T.lightSide == 0) return false;
  for (int k = 0; k < n; ++k) {
    const glm::dvec3& p = ps[k];
    const double side = (glm::dot(T.n, p) - T.d) * T.lightSide;
    if (!(side > T.tol() + 1e-7 * std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}))) return false;
  }
  return true;
}

bool tileOnLightSide(const TriLS& T, const TileBounds& b) {
  glm::dvec3 c[8];
  b.corners(c);
  return onLightSide(T, c, 8);
}

/// True when, for one of the four side planes, T is strictly outside it for all of
/// the `n` apexes `os` (|os| <= oScale). The side plane through o and the edge x = X
/// of the light's bounding rectangle (|x| <= X, |y| <= Y, z = 0) is
/// o.z (p.x - X) - (o.x - X) p.z = 0, negative at the light's centre; the other three
/// follow by symmetry. Every segment from o to a light sample lies inside the
/// pyramid, so such a T blocks nothing. This rejects most of the pairs the influence
/// region's box lets through (on Sponza 80-85% of them, whose projection from o would
/// miss the light) before clipping.
bool outsidePyramids(const TriLS& T, const glm::dvec3* os, int n, double oScale, const SampleTable& S) {
  const double X = S.maxX, Y = S.maxY;
  const double eps = 1e-9 * (oScale + X + Y) * T.scale;
  bool outXp = true, outXm = true, outYp = true, outYm = true;
  for (int k = 0; k < n; ++k) {
    const glm::dvec3& o = os[k];
    for (const glm::dvec3& p : T.v) {
      outXp = outXp && o.z * (p.x - X) - (o.x - X) * p.z > eps;
      outXm = outXm && o.z * (p.x + X) - (o.x + X) * p.z < -eps;
      outYp = outYp && o.z * (p.y - Y) - (o.y - Y) * p.z > eps;
      outYm = outYm && o.z * (p.y + Y) - (o.y + Y) * p.z < -eps;
    }
    if (!(outXp || outXm || outYp || outYm)) return false;
  }
  return true;
}

bool outsideLightPyramid(const TriLS& T, const glm::dvec3& o, const SampleTable& S) {
  return outsidePyramids(T, &o, 1, std::max({std::abs(o.x), std::abs(o.y), std::abs(o.z)}), S);
}

/// The same for every receiver of a tile at once: each side-plane expression is
/// linear in o, so over the tile's frustum piece it is extreme at one of its 8
/// corners; T is outside the x = X plane of every receiver's pyramid iff it is for
/// all 8 corners.
bool outsideLightPyramidOfTile(const TriLS& T, const TileBounds& b, const SampleTable& S) {
  glm::dvec3 c[8];
  b.corners(c);
  double scale = 0.0;
  for (const glm::dvec3& q : c) scale = std::max({scale, std::abs(q.x), std::abs(q.y), std::abs(q.z)});
  return outsidePyramids(T, c, 8, scale, S);
}

}  // namespace penumbra::afsm
