// `bitmask`: occlusion bitmaps by backprojection (Schwarz & Stamminger, "Bitmask
// Soft Shadows", EG 2007).
//
// For each view sample p and light:
//  1. The region of the light's depth map that can hold occluders is the PCSS
//     blocker-search region (pcss.h): the projection of the cone from p to the light at
//     the nearest depth in the map, tightened once with the min-max pyramid.
//  2. Every texel there in front of p's tangent plane (the receiver-plane depth with
//     the bias of filtering.h) and inside the cone at its own depth is a micropatch:
//     the texel's footprint at its depth, parallel to the light.
//  3. The micropatch is backprojected from p onto the light's plane: a parallel
//     rectangle maps to an axis-aligned rectangle. Every light sample of the shared
//     LightSampleSet inside it is ORed into an N-bit mask. With the grid pattern the
//     rectangle becomes a column range and a row range, and the mask is the AND of two
//     precomputed 1-D range masks; otherwise the rectangle's half-planes are tested
//     per sample (four at a time), limited to the strata it overlaps.
//  4. V = 1 - popcount / N.
//
// The region is walked down the min-max pyramid: nodes with nothing in front of p's
// plane, or wholly outside the cone at their nearest depth, are skipped whole; a full
// mask stops early. With merge = 0 that walk only skips (the cone only leaves out
// texels that project beside the light), and the mask is the paper's.
//
// Hierarchical merge (`merge`, in light-sample spacings; departure from the paper,
// the route named by its follow-ups: coarse where the region is far from an edge):
//  * a node whose texels are all blockers is one box on the light, the box of its
//    corners projected at its nearest and farthest depth, when a corner moves by at
//    most `merge` spacings between the two. The union of its micropatches lies in that
//    box, less slits no wider than that move (which the paper leaks light through), so
//    the box errs by at most `merge` spacings along its border;
//  * a heuristic, whose error is measured rather than bounded: a node whose footprint
//    at the farthest depth its blockers can have projects onto at most merge / 2
//    spacings is one micropatch at the depth of its centre texel, or nothing if that
//    texel is not in front. Its texels' own micropatches may lie anywhere between its
//    nearest and farthest depth's, and a box that small still covers a few samples.
// Both keep the walk's cost near the region's edges instead of its area: on the
// dragon and Sponza at 1280 x 720 the paper's version takes about 33 s and minutes,
// this one less than the shadow rays; the accuracy against them, before and after,
// is in bench/README.md (bench_samples).
//
// Gaps (`gaps=microquads`): micropatches of a sloped occluder, each flat at its own
// depth, leave slits between them through which light leaks. Microquads connect the
// centres of each 2 x 2 block of neighbouring texels (at their depths) into a quad,
// split into two triangles that are backprojected like micropatches, when the four
// depths lie within `gap_threshold` texel footprints of each other (so that separate
// surfaces are not joined). Departure from the paper: the paper's micro-quads replace
// the micropatches; here they are added to them, which closes the same gaps.
#include <algorithm>
#include <bit>
#include <cmath>

#include "penumbra/core/parallel.h"
#include "penumbra/core/sampling.h"
#include "penumbra/rt/shadow_rays.h"
#include "penumbra/shadows/registry.h"
#include "penumbra/core/error.h"
#include "penumbra/shadows/filtering.h"
#include "penumbra/shadows/pcf.h"
#include "sample_tests.h"

namespace penumbra {

namespace {

using namespace detail;

class Bitmask final : public ShadowAlgorithm {
 public:
  struct Params {
    LightSampleSettings samples;
    bool microquads = false;
    double gapThreshold = 4.0;
    DepthBias bias;
    bool coneTest = true;
    bool dumpMasks = false;
    double mergeTolerance = 2.0;  // light-sample spacings
  };
  explicit Bitmask(const Params& p) : p_(p) {}

  [[nodiscard]] AlgorithmMemory estimateMemory(const MemoryEstimateContext& ctx) const override {
    const std::uint64_t words = (static_cast<std::uint64_t>(p_.samples.count) + 63) / 64;
    const std::uint64_t tables = 2 * 4096 * words * 8 + 64 * static_cast<std::uint64_t>(p_.samples.count);
    return {ctx.allMaps(), false, p_.dumpMasks ? words : 0, 8 * words * ctx.pixels() + 3 * ctx.largestMap() + tables};
  }

  void beginFrame(const FrameContext& f) override {
    // Micropatches are backprojected onto the light's plane, which a sun does not have.
    requireLightTypes(f, "bitmask", kAreaLights | kPointLights);
  }

  void buildMaps(const ShadowInputs& in) override {
    range_ = depthRange(in.map());
    pyramid_.build(in.map());
  }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    LightSampleSettings ss = p_.samples;
    ss.seed ^= in.seed;
    const LightSampleSet set(ss, in.lightIndex);
    const Emitter emitter = in.light.emitter();
    prepareSampleTable(set, emitter, 0, 0, S_);
    SamplePositions world;
    world.assign(set.worldPositions(emitter));
    grid_ = ss.pattern != SamplePattern::Jittered && S_.rectStrata;
    if (grid_) buildRangeMasks(set);
    const int W = in.view.width;
    masks_.resize(W, in.view.height, S_.n);
    masks_.sampleSet = set.signature();
    std::fill(masks_.bits.begin(), masks_.bits.end(), 0ull);
    // The merge tolerance in light-plane units: a sample spacing is the light's extent
    // over the sample set's columns (rows) per axis, a stratum's side with the
    // jittered and grid patterns (16 x 8 strata for N = 128).
    lpMergeTol_[0] = p_.mergeTolerance * 2.0 * S_.maxX / S_.cols;
    lpMergeTol_[1] = p_.mergeTolerance * 2.0 * S_.maxY / S_.rows;
    // Nodes of at most 2^leafLevel_ texels a side are walked texel by texel. Without
    // merging, the texel loop is cheaper than the walk below 8 x 8 texels; with it,
    // smaller nodes still merge (the leaf sizes tried are in bench/README.md).
    leafLevel_ = p_.mergeTolerance > 0.0 && !p_.microquads ? 1 : 3;
    // Nodes finer than the light's samples take half the tolerance: their one box may
    // be wholly right or wholly wrong. (Sponza at 320 x 180, merge 2: with the whole
    // tolerance the light leak rose from 0.0709 to 0.0725, with half to 0.0713.)
    lpCoarseTol_[0] = 0.5 * lpMergeTol_[0];
    lpCoarseTol_[1] = 0.5 * lpMergeTol_[1];
    PerThread<Tally> tallies;
    tallies.prepare();
    const Basis lb = in.light.basis();
    const glm::dvec3 lc(in.light.wsPosition);
    forEachReceiver(in, vis, p_.bias, true, [&](const ReceiverLookup& r, std::size_t pixel) {
      const ViewSample& s = in.view.samples[pixel];
      std::span<std::uint64_t> mask = masks_.pixel(pixel);
      // The horizon rule, shared with the reference (core/sampling.h).
      horizonMask(s.wsGeomNormal, s.wsPos, world.x.data(), world.y.data(), world.z.data(), S_.n, mask);
      const glm::dvec3 ow = glm::dvec3(offsetRayOrigin(s.wsPos, s.wsGeomNormal)) - lc;
      const glm::dvec3 o(glm::dot(ow, lb.right), glm::dot(ow, lb.up), glm::dot(ow, lb.forward));
      receiver(in.map(), r, o, mask, tallies.local());
      int blocked = 0;
      for (std::uint64_t w : mask) blocked += std::popcount(w);
      return static_cast<double>(S_.n - blocked) / S_.n;
    });
    if (!p_.dumpMasks) masks_ = SampleMasks{};
    Tally sum;
    tallies.forEach([&](const Tally& t) {
      sum.nodes += t.nodes;
      sum.merged += t.merged;
      sum.micropatches += t.micropatches;
      sum.coarse += t.coarse;
    });
    counters_ = {{"samples", S_.n},
                 {"pyramid_nodes_visited", static_cast<double>(sum.nodes)},
                 {"merged_nodes", static_cast<double>(sum.merged)},
                 {"micropatches", static_cast<double>(sum.micropatches)},
                 {"coarse_nodes", static_cast<double>(sum.coarse)}};
  }

  [[nodiscard]] Counters counters() const override { return counters_; }

  [[nodiscard]] const SampleMasks* sampleMasks() const override { return p_.dumpMasks ? &masks_ : nullptr; }

 private:
  /// Per-worker counts of one pass (integers: the same for any thread count).
  struct Tally {
    std::uint64_t nodes = 0, merged = 0, micropatches = 0, coarse = 0;
  };

  /// Grid pattern: mask of the samples in columns [c0, c1] (any row), and in rows [r0, r1].
  void buildRangeMasks(const LightSampleSet& set) {
    const int kx = S_.cols, ky = S_.rows, w = S_.words;
    colRange_.assign(static_cast<std::size_t>(kx) * kx * w, 0ull);
    rowRange_.assign(static_cast<std::size_t>(ky) * ky * w, 0ull);
    for (int c0 = 0; c0 < kx; ++c0)
      for (int c1 = c0; c1 < kx; ++c1)
        for (int i = 0; i < S_.n; ++i)
          if (i % kx >= c0 && i % kx <= c1) colRange_[(static_cast<std::size_t>(c0) * kx + c1) * w + (i >> 6)] |= 1ull << (i & 63);
    for (int r0 = 0; r0 < ky; ++r0)
      for (int r1 = r0; r1 < ky; ++r1)
        for (int i = 0; i < S_.n; ++i)
          if (i / kx >= r0 && i / kx <= r1) rowRange_[(static_cast<std::size_t>(r0) * ky + r1) * w + (i >> 6)] |= 1ull << (i & 63);
    colX_.resize(kx);
    rowY_.resize(ky);
    for (int c = 0; c < kx; ++c) colX_[c] = S_.x[c];          // row 0 holds every column once
    for (int rr = 0; rr < ky; ++rr) rowY_[rr] = S_.y[rr * kx];  // column 0 holds every row once
    (void)set;
  }

  /// Marks the samples inside the light-plane rectangle [x0, x1] x [y0, y1].
  void blockRect(double x0, double x1, double y0, double y1, std::span<std::uint64_t> mask) const {
    if (x1 < -S_.maxX || x0 > S_.maxX || y1 < -S_.maxY || y0 > S_.maxY) return;
    if (grid_) {
      const int c0 = static_cast<int>(std::lower_bound(colX_.begin(), colX_.end(), static_cast<float>(x0)) - colX_.begin());
      const int c1 = static_cast<int>(std::upper_bound(colX_.begin(), colX_.end(), static_cast<float>(x1)) - colX_.begin()) - 1;
      const int r0 = static_cast<int>(std::lower_bound(rowY_.begin(), rowY_.end(), static_cast<float>(y0)) - rowY_.begin());
      const int r1 = static_cast<int>(std::upper_bound(rowY_.begin(), rowY_.end(), static_cast<float>(y1)) - rowY_.begin()) - 1;
      if (c0 > c1 || r0 > r1) return;
      const std::uint64_t* cm = colRange_.data() + (static_cast<std::size_t>(c0) * S_.cols + c1) * S_.words;
      const std::uint64_t* rm = rowRange_.data() + (static_cast<std::size_t>(r0) * S_.rows + r1) * S_.words;
      for (int k = 0; k < S_.words; ++k) mask[k] |= cm[k] & rm[k];
      return;
    }
    int c0, c1, r0, r1;
    if (!strataRange(S_, x0, x1, y0, y1, c0, c1, r0, r1)) return;
    const Line lines[4] = {{1, 0, -x0}, {-1, 0, x1}, {0, 1, -y0}, {0, -1, y1}};
    blockInside(S_, lines, 4, c0, c1, r0, r1, mask);
  }

  /// Marks the samples inside the light-plane triangle (a, b, c).
  void blockTriangle(glm::dvec2 a, glm::dvec2 b, glm::dvec2 c, std::span<std::uint64_t> mask) const {
    const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    if (area == 0.0) return;
    if (area < 0.0) std::swap(b, c);
    const double x0 = std::min({a.x, b.x, c.x}), x1 = std::max({a.x, b.x, c.x});
    const double y0 = std::min({a.y, b.y, c.y}), y1 = std::max({a.y, b.y, c.y});
    if (x1 < -S_.maxX || x0 > S_.maxX || y1 < -S_.maxY || y0 > S_.maxY) return;
    int c0, c1, r0, r1;
    if (!strataRange(S_, x0, x1, y0, y1, c0, c1, r0, r1)) return;
    const glm::dvec2 v[3] = {a, b, c};
    Line lines[3];
    for (int k = 0; k < 3; ++k) {
      const glm::dvec2 p = v[k], q = v[(k + 1) % 3];
      // Left of p -> q (counter-clockwise interior).
      lines[k] = {-(q.y - p.y), q.x - p.x, (q.y - p.y) * p.x - (q.x - p.x) * p.y};
    }
    blockInside(S_, lines, 3, c0, c1, r0, r1, mask);
  }

  void receiver(const LightDepthMap& map, const ReceiverLookup& r, const glm::dvec3& o, std::span<std::uint64_t> mask,
                Tally& tally) const {
    const RasterView& v = map.view;
    const bool persp = v.kind == ProjectionKind::Perspective;
    const int W = map.width(), H = map.height();
    const double tpt[2] = {v.width / (2.0 * v.tanHalfX), v.height / (2.0 * v.tanHalfY)};
    const double texelWorld[2] = {persp ? 2.0 * v.tanHalfX * r.z / W : 2.0 * v.halfWidth / W,
                                  persp ? 2.0 * v.tanHalfY * r.z / H : 2.0 * v.halfHeight / H};
    const double wL[2] = {2.0 * S_.maxX, 2.0 * S_.maxY};
    auto reach = [&](int a, double d) {  // cone half-width at depth d, texels
      return persp ? 0.5 * wL[a] * (1.0 / d - 1.0 / r.z) * tpt[a] : 0.5 * wL[a] * (r.z - d) / r.z / texelWorld[a];
    };
    // The cone's centre at depth d, texels. A perspective map sees the segment from
    // the receiver to the light's centre along one texel ray, so the centre stays at
    // the receiver's texel; in an orthographic one it moves towards the light's axis
    // (texel W / 2, H / 2) as d / z.
    const double sAt[2] = {r.sx, r.sy}, axis[2] = {0.5 * W, 0.5 * H};
    auto centre = [&](int a, double d) { return persp ? sAt[a] : axis[a] + (sAt[a] - axis[a]) * (d / r.z); };
    // 1. The region: the cones of every depth from the map's nearest to the
    // receiver's, tightened once (centre and reach are linear in d in an orthographic
    // map, so the ends bound it; in a perspective one the centre is fixed).
    double zNear = std::min(range_.minDepth, r.z);
    double half[2] = {reach(0, zNear), reach(1, zNear)};
    auto rect = [&](int& x0, int& y0, int& x1, int& y1) {
      const double cx = centre(0, zNear), cy = centre(1, zNear);
      x0 = std::max(fastFloor(std::min(r.sx, cx - half[0])), 0);
      x1 = std::min(fastFloor(std::max(r.sx, cx + half[0])), W - 1);
      y0 = std::max(fastFloor(std::min(r.sy, cy - half[1])), 0);
      y1 = std::min(fastFloor(std::max(r.sy, cy + half[1])), H - 1);
      return x0 <= x1 && y0 <= y1;
    };
    int x0, y0, x1, y1;
    if (!rect(x0, y0, x1, y1)) return;
    float lo, hi;
    pyramid_.query(x0, y0, x1, y1, lo, hi);
    if (lo >= r.maxCompare(x0, y0, x1, y1)) return;  // nothing in front of the receiver
    if (lo > zNear && std::isfinite(lo)) {
      zNear = lo;
      half[0] = reach(0, zNear);
      half[1] = reach(1, zNear);
      if (!rect(x0, y0, x1, y1)) return;
    }
    // Light-space geometry of texel corners: x = a d, y = b d (perspective), with image
    // coordinates a, b linear in the texel coordinates.
    const double ext[2] = {persp ? v.tanHalfX : v.halfWidth, persp ? v.tanHalfY : v.halfHeight};
    const double perTexel[2] = {2.0 * ext[0] / W, -2.0 * ext[1] / H};
    auto imageX = [&](double tx) { return tx * perTexel[0] - ext[0]; };
    auto imageY = [&](double ty) { return ty * perTexel[1] + ext[1]; };
    // From o onto the light's plane z = 0, one axis at a time: image coordinate a of a
    // point at depth d, with k = o.z / (o.z - d).
    auto projectAxis = [&](double a, double d, double k, double oa) { return oa + ((persp ? a * d : a) - oa) * k; };
    auto project = [&](double ix, double iy, double d) {
      const double k = o.z / (o.z - d);
      return glm::dvec2(projectAxis(ix, d, k, o.x), projectAxis(iy, d, k, o.y));
    };
    const float* depth = map.lsDepth.data();
    // 2-3. A walk down the min-max pyramid from the <= 2 x 2 blocks that hold the
    // region. A node is admitted when something in it may be in front of the
    // receiver's plane and inside the cone at the node's nearest depth; an admitted
    // node is one micropatch when it can be merged (below), walked texel by texel when
    // at most 2^leafLevel_ texels a side, and otherwise split into its admitted
    // children, nearest the receiver visited first, so that umbra receivers fill their
    // mask, and stop, early. The order changes only where the walk stops: the mask is
    // the OR of the same boxes in any order.
    struct Node {
      int level, x, y;
      float lo, hi;
    };
    // Texels [bx, ex] x [by, ey] of node (level, nx, ny) inside the region (empty:
    // bx > ex or by > ey).
    auto nodeRect = [&](int level, int nx, int ny, int& bx, int& ex, int& by, int& ey) {
      bx = std::max(nx << level, x0), ex = std::min(((nx + 1) << level) - 1, x1);
      by = std::max(ny << level, y0), ey = std::min(((ny + 1) << level) - 1, y1);
    };
    // ORs in the samples behind texels [bx, ex1) x [by, ey1), all at depth d: their
    // footprint parallel to the light, projected from o.
    auto blockFootprint = [&](int bx, int ex1, int by, int ey1, double d) {
      const glm::dvec2 qa = project(imageX(bx), imageY(by), d);
      const glm::dvec2 qb = project(imageX(ex1), imageY(ey1), d);
      blockRect(std::min(qa.x, qb.x), std::max(qa.x, qb.x), std::min(qa.y, qb.y), std::max(qa.y, qb.y), mask);
    };
    auto admit = [&](int level, int nx, int ny, Node& out) {
      int bx, ex, by, ey;
      nodeRect(level, nx, ny, bx, ex, by, ey);
      if (bx > ex || by > ey) return false;
      // Bounds over the whole node, which hold for its part inside the region.
      const float nodeLo = pyramid_.minRow(level, ny)[nx];
      if (!(nodeLo < r.maxCompare(bx, by, ex, ey))) return false;
      if (p_.coneTest) {  // the nearest texel centre, even at the nearest depth
        // (between its depths the cone's centre lies between its centre at nodeLo and
        // the receiver's texel, and reach is largest at nodeLo)
        const double cx = centre(0, nodeLo), cy = centre(1, nodeLo);
        const double nearX = std::max({bx + 0.5 - std::max(cx, r.sx), std::min(cx, r.sx) - (ex + 0.5), 0.0});
        const double nearY = std::max({by + 0.5 - std::max(cy, r.sy), std::min(cy, r.sy) - (ey + 0.5), 0.0});
        if (nearX > reach(0, nodeLo) + 0.5 || nearY > reach(1, nodeLo) + 0.5) return false;
      }
      out = {level, nx, ny, nodeLo, pyramid_.maxRow(level, ny)[nx]};
      return true;
    };
    const MinMaxPyramid::Blocks top = pyramid_.blocks(x0, y0, x1, y1);
    Node stack[4 + 3 * 32];
    int sp = 0;
    for (int ny = top.y1; ny >= top.y0; --ny)
      for (int nx = top.x1; nx >= top.x0; --nx) sp += admit(top.level, nx, ny, stack[sp]) ? 1 : 0;
    while (sp > 0) {
      const Node n = stack[--sp];
      ++tally.nodes;
      int bx, ex, by, ey;
      nodeRect(n.level, n.x, n.y, bx, ex, by, ey);
      lo = n.lo;
      hi = n.hi;
      if (!p_.microquads && hi < r.minCompare(bx, by, ex, ey) && hi < o.z) {
        // Every texel is a blocker in front of the receiver. The node's micropatches
        // cover, on the light, the box of its corners projected at lo and at hi (each
        // coordinate is linear in the texel's image position and monotone in its
        // depth), less the slits between neighbours at different depths, which are at
        // most as wide as a corner moves between lo and hi. Where that is at most the
        // merge tolerance (0 for a plate at one depth, where the box is exactly the
        // union), the node is that one box. Texels outside the cone need not be taken
        // out: their micropatches project beside the light, onto no sample.
        const double ax[2] = {imageX(bx), imageX(ex + 1.0)}, ay[2] = {imageY(by), imageY(ey + 1.0)};
        const double kLo = o.z / (o.z - lo), kHi = o.z / (o.z - hi);
        double px[4], py[4];
        for (int k = 0; k < 2; ++k) {
          px[k] = projectAxis(ax[k], lo, kLo, o.x);
          px[2 + k] = projectAxis(ax[k], hi, kHi, o.x);
          py[k] = projectAxis(ay[k], lo, kLo, o.y);
          py[2 + k] = projectAxis(ay[k], hi, kHi, o.y);
        }
        const double slitX = std::max(std::abs(px[0] - px[2]), std::abs(px[1] - px[3]));
        const double slitY = std::max(std::abs(py[0] - py[2]), std::abs(py[1] - py[3]));
        if (lo == hi || (slitX <= lpMergeTol_[0] && slitY <= lpMergeTol_[1])) {
          ++tally.merged;
          blockRect(std::min({px[0], px[1], px[2], px[3]}), std::max({px[0], px[1], px[2], px[3]}),
                    std::min({py[0], py[1], py[2], py[3]}), std::max({py[0], py[1], py[2], py[3]}), mask);
          if (allSamplesSet(S_, mask)) return;
          continue;
        }
      }
      if (lpCoarseTol_[0] > 0.0 && !p_.microquads) {
        // A node whose whole footprint, at the farthest depth its blockers can have,
        // projects onto at most lpCoarseTol_ of the light (the footprint's image grows
        // with depth) is one micropatch at the depth of its centre texel, or nothing if
        // that texel is not in front: the texels finer than the light's samples are
        // not resolved.
        const double dFar = std::min(static_cast<double>(hi), r.maxCompare(bx, by, ex, ey));
        if (dFar < o.z) {
          const double kFar = o.z / (o.z - dFar);
          const double sizeX = (ex + 1 - bx) * perTexel[0] * (persp ? dFar : 1.0) * kFar;
          const double sizeY = (ey + 1 - by) * -perTexel[1] * (persp ? dFar : 1.0) * kFar;
          if (sizeX <= lpCoarseTol_[0] && sizeY <= lpCoarseTol_[1]) {
            ++tally.coarse;
            const int tx = (bx + ex) / 2, ty = (by + ey) / 2;
            const double d = depth[static_cast<std::size_t>(ty) * W + tx];
            if (d < r.compareDepth(tx, ty)) {
              blockFootprint(bx, ex + 1, by, ey + 1, d);
              if (allSamplesSet(S_, mask)) return;
            }
            continue;
          }
        }
      }
      if (n.level > leafLevel_) {
        // The admitted children, farthest from the receiver pushed first.
        const int L = n.level - 1;
        Node kids[4];
        double dist[4];
        int nk = 0;
        for (int cy = 2 * n.y; cy <= 2 * n.y + 1; ++cy)
          for (int cx = 2 * n.x; cx <= 2 * n.x + 1; ++cx) {
            if (!admit(L, cx, cy, kids[nk])) continue;
            const double mx = (cx + 0.5) * (1 << L) - r.sx, my = (cy + 0.5) * (1 << L) - r.sy;
            dist[nk++] = mx * mx + my * my;
          }
        for (int i = 1; i < nk; ++i)  // at most 4: insertion sort, farthest first
          for (int j = i; j > 0 && dist[j] > dist[j - 1]; --j) {
            std::swap(dist[j], dist[j - 1]);
            std::swap(kids[j], kids[j - 1]);
          }
        for (int k = 0; k < nk; ++k) stack[sp++] = kids[k];
        continue;
      }
      for (int ty = by; ty <= ey; ++ty)
        for (int tx = bx; tx <= ex; ++tx) {
          const double d = depth[static_cast<std::size_t>(ty) * W + tx];
          if (!(d < r.compareDepth(tx, ty))) continue;
          if (p_.coneTest && (std::abs(tx + 0.5 - centre(0, d)) > reach(0, d) + 0.5 ||
                              std::abs(ty + 0.5 - centre(1, d)) > reach(1, d) + 0.5))
            continue;
          ++tally.micropatches;
          blockFootprint(tx, tx + 1, ty, ty + 1, d);  // the micropatch
          if (p_.microquads && tx + 1 < W && ty + 1 < H) {
            const double d10 = depth[static_cast<std::size_t>(ty) * W + tx + 1];
            const double d01 = depth[static_cast<std::size_t>(ty + 1) * W + tx];
            const double d11 = depth[static_cast<std::size_t>(ty + 1) * W + tx + 1];
            const double dmin = std::min({d, d10, d01, d11}), dmax = std::max({d, d10, d01, d11});
            const double tw = persp ? 2.0 * v.tanHalfX * dmin / W : 2.0 * v.halfWidth / W;
            if (std::isfinite(dmax) && dmax - dmin <= p_.gapThreshold * tw && dmax < o.z) {
              const glm::dvec2 q00 = project(imageX(tx + 0.5), imageY(ty + 0.5), d);
              const glm::dvec2 q10 = project(imageX(tx + 1.5), imageY(ty + 0.5), d10);
              const glm::dvec2 q01 = project(imageX(tx + 0.5), imageY(ty + 1.5), d01);
              const glm::dvec2 q11 = project(imageX(tx + 1.5), imageY(ty + 1.5), d11);
              blockTriangle(q00, q10, q11, mask);
              blockTriangle(q00, q11, q01, mask);
            }
          }
          if (allSamplesSet(S_, mask)) return;
        }
    }
  }

  Params p_;
  DepthRange range_;
  MinMaxPyramid pyramid_;
  SampleTable S_;
  bool grid_ = false;
  std::vector<std::uint64_t> colRange_, rowRange_;
  std::vector<float> colX_, rowY_;
  SampleMasks masks_;
  double lpMergeTol_[2] = {0.0, 0.0};  // merge tolerance on the light's plane, scene units
  int leafLevel_ = 3;
  double lpCoarseTol_[2] = {0.0, 0.0};  // coarse nodes' largest image on the light, scene units
  Counters counters_;
};

}  // namespace

AlgorithmInfo bitmaskAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "bitmask";
  info.summary = "occlusion bitmaps: backprojected micropatches OR'd into an N-bit mask of light samples";
  info.reference = "M. Schwarz, M. Stamminger, Bitmask Soft Shadows, Eurographics 2007";
  // The shared light-sample block; with pattern=grid, rectangles become two range masks.
  info.params = lightSampleParams();
  for (ParamSpec& s : info.params)
    if (s.key == "rotate") s.help = "must stay false: micropatches are tested against one sample set for all pixels";
  info.params.insert(info.params.end(), {
      {"gaps", ParamType::Choice, "none", "", "gap filling between micropatches", {"none", "microquads"}},
      {"gap_threshold", ParamType::Float, "4", "texels", "microquads: largest depth spread of a 2x2 block, in texel "
                                                          "footprints, that is still one surface", {}, 0.0, 1e4},
      {"cone_test", ParamType::Bool, "true", "", "only texels inside the receiver-to-light cone at their depth count", {}},
      {"bias", ParamType::Float, "0.5", "texels", "constant depth bias, in texel footprints at the receiver", {}, 0.0, 1e4},
      {"slope_bias", ParamType::Float, "1", "texels", "slope-scaled bias: texel footprints per unit tan(theta)", {}, 0.0, 1e4},
      {"max_slope", ParamType::Float, "10", "", "clamp on tan(theta) and on the receiver-plane slope", {}, 0.0, 1e6},
      {"merge", ParamType::Float, "2", "sample spacings", "hierarchical merge: a min-max pyramid node whose texels are "
       "all blockers is one box on the light when its slits are at most this wide there, and a node imaged onto at "
       "most half of it one micropatch at its centre texel (0: the paper's micropatches; ignored with "
       "gaps=microquads)", {}, 0.0, 16.0},
      {"dump_masks", ParamType::Bool, "false", "", "keep the per-sample occlusion bits (occlusion_masks.bin)", {}},
  });
  info.lights = kAreaLights | kPointLights;
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    Bitmask::Params p;
    p.samples = lightSampleSettings(ps);
    if (p.samples.rotatePerPixel)
      paramError("bitmask", "rotate", "true", "per-pixel rotation is not supported: micropatches are tested against "
                 "one sample set shared by every pixel");
    p.microquads = ps.getChoice("gaps") == "microquads";
    p.gapThreshold = ps.getFloat("gap_threshold");
    p.coneTest = ps.getBool("cone_test");
    p.bias = depthBiasFrom(ps);
    p.dumpMasks = ps.getBool("dump_masks");
    p.mergeTolerance = ps.getFloat("merge");
    return std::make_unique<Bitmask>(p);
  };
  return info;
}

}  // namespace penumbra
