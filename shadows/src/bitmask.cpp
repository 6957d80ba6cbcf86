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
// Blocks of the min-max pyramid whose nearest depth is not in front of p's plane, or
// whose texels are all outside the cone, are skipped whole; a full mask stops early.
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
    const Basis lb = in.light.basis();
    const glm::dvec3 lc(in.light.wsPosition);
    forEachReceiver(in, vis, p_.bias, true, [&](const ReceiverLookup& r, std::size_t pixel) {
      const ViewSample& s = in.view.samples[pixel];
      std::span<std::uint64_t> mask = masks_.pixel(pixel);
      // The horizon rule, shared with the reference (core/sampling.h).
      horizonMask(s.wsGeomNormal, s.wsPos, world.x.data(), world.y.data(), world.z.data(), S_.n, mask);
      const glm::dvec3 ow = glm::dvec3(offsetRayOrigin(s.wsPos, s.wsGeomNormal)) - lc;
      const glm::dvec3 o(glm::dot(ow, lb.right), glm::dot(ow, lb.up), glm::dot(ow, lb.forward));
      receiver(in.map(), r, o, mask);
      int blocked = 0;
      for (std::uint64_t w : mask) blocked += std::popcount(w);
      return static_cast<double>(S_.n - blocked) / S_.n;
    });
    if (!p_.dumpMasks) masks_ = SampleMasks{};
  }

  [[nodiscard]] const SampleMasks* sampleMasks() const override { return p_.dumpMasks ? &masks_ : nullptr; }

 private:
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

  void receiver(const LightDepthMap& map, const ReceiverLookup& r, const glm::dvec3& o, std::span<std::uint64_t> mask) {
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
    // 1. The region: the cone at the map's nearest depth, tightened once.
    double zNear = std::min(range_.minDepth, r.z);
    double half[2] = {reach(0, zNear), reach(1, zNear)};
    auto rect = [&](int& x0, int& y0, int& x1, int& y1) {
      x0 = std::max(fastFloor(r.sx - half[0]), 0);
      x1 = std::min(fastFloor(r.sx + half[0]), W - 1);
      y0 = std::max(fastFloor(r.sy - half[1]), 0);
      y1 = std::min(fastFloor(r.sy + half[1]), H - 1);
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
    // Light-space geometry of texel corners: x = a * d, y = b * d (perspective).
    auto imageX = [&](double tx) { return persp ? (2.0 * tx / W - 1.0) * v.tanHalfX : (2.0 * tx / W - 1.0) * v.halfWidth; };
    auto imageY = [&](double ty) { return persp ? (1.0 - 2.0 * ty / H) * v.tanHalfY : (1.0 - 2.0 * ty / H) * v.halfHeight; };
    auto toLight = [&](double ix, double iy, double d) {
      return persp ? glm::dvec3(ix * d, iy * d, d) : glm::dvec3(ix, iy, d);
    };
    auto project = [&](const glm::dvec3& q) {  // from o onto the light's plane z = 0
      const double k = o.z / (o.z - q.z);
      return glm::dvec2(o.x + (q.x - o.x) * k, o.y + (q.y - o.y) * k);
    };
    const float* depth = map.lsDepth.data();
    // 2-3. Blocks of 8 x 8 texels; skip those without anything in front of the receiver.
    constexpr int B = 8;
    for (int by = y0; by <= y1; by += B)
      for (int bx = x0; bx <= x1; bx += B) {
        const int ex = std::min(bx + B - 1, x1), ey = std::min(by + B - 1, y1);
        pyramid_.query(bx, by, ex, ey, lo, hi);
        if (lo >= r.maxCompare(bx, by, ex, ey)) continue;
        if (p_.coneTest) {
          // Even the block's nearest depth cannot reach it: skip.
          const double rx = reach(0, lo) + 0.5, ry = reach(1, lo) + 0.5;
          const double dx = std::max({bx + 0.0 - r.sx, r.sx - (ex + 1.0), 0.0});
          const double dy = std::max({by + 0.0 - r.sy, r.sy - (ey + 1.0), 0.0});
          if (dx > rx || dy > ry) continue;
        }
        if (lo == hi && !p_.microquads && hi < r.minCompare(bx, by, ex, ey)) {
          // Every texel of the block is a blocker at one depth (a plate parallel to
          // the light): the union of their micropatches is one rectangle. Exact when
          // the whole block is inside the cone (or the cone test is off).
          const double far[2] = {std::max(std::abs(bx + 0.5 - r.sx), std::abs(ex + 0.5 - r.sx)),
                                 std::max(std::abs(by + 0.5 - r.sy), std::abs(ey + 0.5 - r.sy))};
          if (!p_.coneTest || (far[0] <= reach(0, lo) + 0.5 && far[1] <= reach(1, lo) + 0.5)) {
            const glm::dvec2 qa = project(toLight(imageX(bx), imageY(by), lo));
            const glm::dvec2 qb = project(toLight(imageX(ex + 1.0), imageY(ey + 1.0), lo));
            blockRect(std::min(qa.x, qb.x), std::max(qa.x, qb.x), std::min(qa.y, qb.y), std::max(qa.y, qb.y), mask);
            if (allSamplesSet(S_, mask)) return;
            continue;
          }
        }
        for (int ty = by; ty <= ey; ++ty)
          for (int tx = bx; tx <= ex; ++tx) {
            const double d = depth[static_cast<std::size_t>(ty) * W + tx];
            if (!(d < r.compareDepth(tx, ty))) continue;
            if (p_.coneTest && (std::abs(tx + 0.5 - r.sx) > reach(0, d) + 0.5 || std::abs(ty + 0.5 - r.sy) > reach(1, d) + 0.5))
              continue;
            // Micropatch: the texel's footprint at depth d, parallel to the light.
            const glm::dvec2 qa = project(toLight(imageX(tx), imageY(ty), d));
            const glm::dvec2 qb = project(toLight(imageX(tx + 1.0), imageY(ty + 1.0), d));
            blockRect(std::min(qa.x, qb.x), std::max(qa.x, qb.x), std::min(qa.y, qb.y), std::max(qa.y, qb.y), mask);
            if (p_.microquads && tx + 1 < W && ty + 1 < H) {
              const double d10 = depth[static_cast<std::size_t>(ty) * W + tx + 1];
              const double d01 = depth[static_cast<std::size_t>(ty + 1) * W + tx];
              const double d11 = depth[static_cast<std::size_t>(ty + 1) * W + tx + 1];
              const double dmin = std::min({d, d10, d01, d11}), dmax = std::max({d, d10, d01, d11});
              const double tw = persp ? 2.0 * v.tanHalfX * dmin / W : 2.0 * v.halfWidth / W;
              if (std::isfinite(dmax) && dmax - dmin <= p_.gapThreshold * tw && dmax < o.z) {
                const glm::dvec2 q00 = project(toLight(imageX(tx + 0.5), imageY(ty + 0.5), d));
                const glm::dvec2 q10 = project(toLight(imageX(tx + 1.5), imageY(ty + 0.5), d10));
                const glm::dvec2 q01 = project(toLight(imageX(tx + 0.5), imageY(ty + 1.5), d01));
                const glm::dvec2 q11 = project(toLight(imageX(tx + 1.5), imageY(ty + 1.5), d11));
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
};

}  // namespace

AlgorithmInfo bitmaskAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "bitmask";
  info.summary = "occlusion bitmaps: backprojected micropatches OR'd into an N-bit mask of light samples";
  info.reference = "M. Schwarz, M. Stamminger, Bitmask Soft Shadows, Eurographics 2007";
  // The shared light-sample block; with pattern=grid, rectangles become two range masks.
  info.params = lightSampleParams();
  info.params.insert(info.params.end(), {
      {"gaps", ParamType::Choice, "none", "", "gap filling between micropatches", {"none", "microquads"}},
      {"gap_threshold", ParamType::Float, "4", "texels", "microquads: largest depth spread of a 2x2 block, in texel "
                                                          "footprints, that is still one surface", {}, 0.0, 1e4},
      {"cone_test", ParamType::Bool, "true", "", "only texels inside the receiver-to-light cone at their depth count", {}},
      {"bias", ParamType::Float, "0.5", "texels", "constant depth bias, in texel footprints at the receiver", {}, 0.0, 1e4},
      {"slope_bias", ParamType::Float, "1", "texels", "slope-scaled bias: texel footprints per unit tan(theta)", {}, 0.0, 1e4},
      {"max_slope", ParamType::Float, "10", "", "clamp on tan(theta) and on the receiver-plane slope", {}, 0.0, 1e6},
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
    return std::make_unique<Bitmask>(p);
  };
  return info;
}

}  // namespace penumbra
