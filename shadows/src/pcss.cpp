#include "penumbra/shadows/pcss.h"
#include "penumbra/shadows/registry.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

#include "penumbra/core/random.h"
#include "penumbra/shadows/moments.h"

namespace penumbra {

namespace {

/// Pyramid level whose block minima cull blocker-search taps (blocks of 2^level
/// texels on a side; maps with fewer levels use their coarsest). Levels 2 to 6 gave
/// the same PCSS time in Sponza, within 3% (bench_shadows).
constexpr int kSearchCullLevel = 4;
/// Smallest tap spacing (texels) at which taps are culled: the cull reads one block
/// minimum per tap, which pays when taps lie in different blocks and cache lines. (On
/// the bunny, spacings of 4, 16 and 64 and no cull at all gave the same time within
/// noise; in Sponza, where taps are about 180 texels apart, the cull saves 18%.)
constexpr double kCullMinSpacing = 16;
constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

BlockerSearch::BlockerSearch(const LightDepthMap& map, int searchTaps, const MinMaxPyramid* pyramid, bool coneTest,
                             bool directional)
    : map_(&map), pyramid_(pyramid && !pyramid->empty() ? pyramid : nullptr), coneTest_(coneTest),
      directional_(directional) {
  const RasterView& v = map.view;
  persp_ = v.kind == ProjectionKind::Perspective;
  texelsPerTan_[0] = v.width / (2.0 * v.tanHalfX);
  texelsPerTan_[1] = v.height / (2.0 * v.tanHalfY);
  m_ = std::min(std::max(searchTaps, 1), kMaxTaps);
  for (int i = 0; i < m_; ++i) frac_[i] = ((i + 0.5) / m_ - 0.5) * 2.0;
  cullLevel_ = pyramid_ ? std::min(kSearchCullLevel, pyramid_->levelCount() - 1) : 0;
}

namespace {

/// One receiver's taps and the constants of its tests.
struct SearchTaps {
  int m = 0;
  int tx[BlockerSearch::kMaxTaps];
  double gxTx[BlockerSearch::kMaxTaps];  // r.gx tx[i]
  double offX[BlockerSearch::kMaxTaps];  // |tx[i] + 0.5 - r.sx|
  const float* rows[BlockerSearch::kMaxTaps];  // map row of tap row j (nullptr: outside the map)
  const float* coarseRows[BlockerSearch::kMaxTaps];  // its pyramid min row (nullptr: no cull)
  double rowCompare[BlockerSearch::kMaxTaps];  // r.base + r.gy ty[j]
  double offY[BlockerSearch::kMaxTaps];        // |ty[j] + 0.5 - r.sy|
  // The cone's reach at depth z along axis a, in texels:
  //   perspective:  k[a] (1 / z - 1 / z0) s[a];   orthographic: k[a] (z0 - z) / z0 / s[a].
  bool perspective = true, coneTest = true, coneCull = false;
  double k[2] = {0, 0}, s[2] = {1, 1}, z0 = 0;

  [[nodiscard]] double reach(double z, int a) const {
    return perspective ? k[a] * (1.0 / z - 1.0 / z0) * s[a] : k[a] * (z0 - z) / z0 / s[a];
  }
  /// A tap counts when it passes both of pcss.h's tests, as pcssEstimate has always
  /// made them. Fernando's test: the tap's depth in front of the receiver's plane there.
  [[nodiscard]] bool nearer(int i, int j, float d) const { return d < rowCompare[j] + gxTx[i]; }
  /// The cone test (always true without it).
  [[nodiscard]] bool inCone(int i, int j, float d) const {
    return !(coneTest && (offX[i] > reach(d, 0) + 0.5 || offY[j] > reach(d, 1) + 0.5));
  }
  /// An upper bound on the depths at which a tap `off` texels from the receiver along
  /// axis a can be inside the cone: reach(z) >= off - 1/2 solved for z, made safe
  /// against the rounding of inCone()'s test on both sides. That test rounds reach +
  /// 0.5 to within half an ulp of off, an absolute error of up to 2^-53 off, which
  /// can admit a reach that small below off - 1/2 (it matters for lights of 1e-12
  /// units), so e is lowered by 2^-50 off; the rounding of reach itself (a few ulps,
  /// relative) is covered by widening the limit by a relative 1e-6. +inf where there
  /// is no finite bound or the cone is not culled. limitScale and limitOffset are set
  /// by prepareLimits().
  [[nodiscard]] double coneDepthLimit(double off, int a) const {
    const double e = off - 0.5 - 0x1p-50 * off;
    if (!coneCull || !(e > 0.0) || !(limitScale[a] > 0.0)) return kInf;
    if (perspective) {  // k (1/z - 1/z0) s >= e  <=>  1/z >= e / (k s) + 1/z0
      const double q = e * limitScale[a] + limitOffset;
      return q > 0.0 && q < kInf ? (1.0 + 1e-6) / q : kInf;
    }
    // k (z0 - z) / z0 / s >= e  <=>  z <= z0 - e z0 s / k   (z0 > 0)
    const double step = e * limitScale[a];
    return step < kInf ? z0 - step + 1e-6 * (z0 + step) : kInf;
  }
  /// The per-receiver terms of coneDepthLimit: 1 / (k s) and 1 / z0 (perspective) or
  /// z0 s / k (orthographic); 0 where the axis has no cone (k or s not positive).
  void prepareLimits() {
    for (int a = 0; a < 2; ++a) {
      const bool axis = k[a] > 0.0 && s[a] > 0.0 && z0 > 0.0;
      limitScale[a] = !axis ? 0.0 : perspective ? 1.0 / (k[a] * s[a]) : z0 * s[a] / k[a];
      if (!(limitScale[a] < kInf)) limitScale[a] = 0.0;
    }
    limitOffset = perspective ? 1.0 / z0 : 0.0;
  }
  double limitScale[2] = {0, 0}, limitOffset = 0;
};

/// Sum and count of the depths of the taps that count, added in tap order (row j,
/// then column i). Without coarse rows, a row's depth tests run branch-free over all
/// its taps first and the cone test only on those that pass. With coarse rows, a tap
/// is read only if its block's minimum b (the tap's depth d is NaN or >= b) passes
/// both tests' bounds: b < the compare depth and b within the cone's depth limits.
/// Both tests are monotone in the depth, so a tap whose b fails cannot count, and
/// the result is the plain loop's bit for bit.
void sumBlockers(const SearchTaps& t, int width, int cullLevel, double& sum, int& count) {
  const int m = t.m;
  std::uint64_t valid = 0;
  int coarseX[BlockerSearch::kMaxTaps], safeX[BlockerSearch::kMaxTaps];
  double coneX[BlockerSearch::kMaxTaps];
  for (int i = 0; i < m; ++i) {
    const bool in = t.tx[i] >= 0 && t.tx[i] < width;
    valid |= static_cast<std::uint64_t>(in) << i;
    coarseX[i] = in ? t.tx[i] >> cullLevel : 0;
    safeX[i] = in ? t.tx[i] : 0;
    coneX[i] = cullLevel > 0 ? t.coneDepthLimit(t.offX[i], 0) : kInf;
  }
  for (int j = 0; j < m; ++j) {
    const float* row = t.rows[j];
    if (!row) continue;
    std::uint64_t candidates = valid;
    const float* coarse = t.coarseRows[j];
    if (!coarse) {
      // Without a cull (taps close together, as on the bunny) every tap of the row is
      // read anyway: Fernando's test for all of them first, branch-free, so that only
      // the cone test and the sum branch, on the taps that pass it (a branch per tap
      // on its depth, which a shadow edge makes unpredictable, was the costliest
      // instruction of the search). Out-of-map taps read texel 0 and are masked out.
      std::uint64_t nearer = 0;
      for (int i = 0; i < m; ++i) nearer |= static_cast<std::uint64_t>(t.nearer(i, j, row[safeX[i]])) << i;
      candidates &= nearer;
    } else {
      // Branch-free over the coarse minima (a small, cache-resident level); most taps
      // of wide regions stop here without touching the full-resolution map.
      const double coneY = t.coneDepthLimit(t.offY[j], 1);
      std::uint64_t pass = 0;
      for (int i = 0; i < m; ++i) {
        const double limit = std::min(t.rowCompare[j] + t.gxTx[i], std::min(coneX[i], coneY));
        pass |= static_cast<std::uint64_t>(coarse[coarseX[i]] < limit) << i;
      }
      candidates &= pass;
    }
    for (; candidates; candidates &= candidates - 1) {
      const int i = std::countr_zero(candidates);
      const float d = row[t.tx[i]];
      // Culled candidates have passed only their blocks' bounds, not their own depth test.
      if ((coarse && !t.nearer(i, j, d)) || !t.inCone(i, j, d)) continue;
      sum += d;
      ++count;
    }
  }
}

}  // namespace

PcssEstimate BlockerSearch::estimate(const ReceiverLookup& r, const double (&wL)[2], double zMin,
                                     double minFilter) const {
  PcssEstimate e;
  const LightDepthMap& map = *map_;
  const RasterView& v = map.view;
  const bool persp = persp_;
  const double(&texelsPerTan)[2] = texelsPerTan_;
  const double texelWorld[2] = {persp ? 2.0 * v.tanHalfX * r.z / v.width : 2.0 * v.halfWidth / v.width,
                                persp ? 2.0 * v.tanHalfY * r.z / v.height : 2.0 * v.halfHeight / v.height};
  const int W = map.width(), H = map.height();
  auto halfWidths = [&](double zNear, double (&h)[2]) {
    zNear = std::min(zNear, r.z);
    for (int a = 0; a < 2; ++a)
      h[a] = persp ? 0.5 * wL[a] * (1.0 / zNear - 1.0 / r.z) * texelsPerTan[a]
                   : 0.5 * wL[a] * (r.z - zNear) / r.z / texelWorld[a];
  };
  double half[2];
  halfWidths(zMin, half);
  // The search region's texels, clamped to the map.
  auto region = [&](int& x0, int& y0, int& x1, int& y1) {
    x0 = std::max(fastFloor(r.sx - half[0]), 0), x1 = std::min(fastFloor(r.sx + half[0]), W - 1);
    y0 = std::max(fastFloor(r.sy - half[1]), 0), y1 = std::min(fastFloor(r.sy + half[1]), H - 1);
    return x0 <= x1 && y0 <= y1;
  };
  MinMaxPyramid::Blocks blocks{-1};
  float lo = 0.0f, hi = 0.0f;
  int x0, y0, x1, y1;
  if (pyramid_ && region(x0, y0, x1, y1)) {
    // Tighten the region once: any blocker inside it is at least as far as the nearest
    // depth in it, so the region for that depth still contains every blocker. (More
    // passes shrink it further but cost more than they save: bench_shadows.)
    blocks = pyramid_->blocks(x0, y0, x1, y1);
    pyramid_->query(blocks, lo, hi);
    if (lo > zMin && std::isfinite(lo)) {
      zMin = lo;
      halfWidths(zMin, half);
    }
  }
  e.searchHalf[0] = half[0];
  e.searchHalf[1] = half[1];
  if (pyramid_) {
    // No texel of the search region in front of the receiver plane: no tap can find a
    // blocker. (A region that still reads the same blocks has the same min and max.)
    if (!region(x0, y0, x1, y1)) return e;
    const MinMaxPyramid::Blocks tightened = pyramid_->blocks(x0, y0, x1, y1);
    if (!(tightened == blocks)) pyramid_->query(tightened, lo, hi);
    if (lo >= r.maxCompare(x0, y0, x1, y1)) return e;
  }
  SearchTaps t;
  const int m = m_;
  t.m = m;
  t.perspective = persp;
  t.coneTest = coneTest_;
  t.coneCull = coneTest_ && (persp || r.z > 0.0);
  for (int a = 0; a < 2; ++a) {
    t.k[a] = 0.5 * wL[a];
    t.s[a] = persp ? texelsPerTan[a] : texelWorld[a];
  }
  t.z0 = r.z;
  t.prepareLimits();
  // Cull only where taps are far apart; closer taps share cache lines and blocks, and
  // the plain loop is cheaper (bench_shadows, the bunny).
  const int cullLevel = 2.0 * std::max(half[0], half[1]) >= kCullMinSpacing * m ? cullLevel_ : 0;
  const float* depth = map.lsDepth.data();
  for (int i = 0; i < m; ++i) {
    t.tx[i] = fastFloor(r.sx + frac_[i] * half[0]);
    const int ty = fastFloor(r.sy + frac_[i] * half[1]);
    t.gxTx[i] = r.gx * t.tx[i];
    t.offX[i] = std::abs(t.tx[i] + 0.5 - r.sx);
    const bool rowIn = ty >= 0 && ty < H;
    t.rows[i] = rowIn ? depth + static_cast<std::size_t>(ty) * W : nullptr;
    t.coarseRows[i] = rowIn && cullLevel > 0 ? pyramid_->minRow(cullLevel, ty >> cullLevel) : nullptr;
    t.rowCompare[i] = r.base + r.gy * ty;
    t.offY[i] = std::abs(ty + 0.5 - r.sy);
  }
  double sum = 0.0;
  int count = 0;
  sumBlockers(t, W, cullLevel, sum, count);
  if (count == 0) return e;
  e.blockers = true;
  e.zBlocker = sum / count;
  for (int a = 0; a < 2; ++a) {
    e.penumbraWorld[a] =
        directional_ ? (r.z - e.zBlocker) / r.z * wL[a] : (r.z - e.zBlocker) / e.zBlocker * wL[a];
    e.filterTexels[a] = std::max(minFilter, e.penumbraWorld[a] / texelWorld[a]);
  }
  return e;
}

PcssEstimate pcssEstimate(const LightDepthMap& map, const ReceiverLookup& r, const double (&wL)[2], double zMin,
                          int searchTaps, double minFilter, const MinMaxPyramid* pyramid, bool coneTest,
                          bool directional) {
  return BlockerSearch(map, searchTaps, pyramid, coneTest, directional).estimate(r, wL, zMin, minFilter);
}

namespace {

enum class PcssFilter { Pcf, Vsm, Esm };

class Pcss final : public ShadowAlgorithm {
 public:
  struct Params {
    int searchTaps = 7, filterTaps = 5;
    PcssFilter filter = PcssFilter::Pcf;
    bool sat = false;
    PcfKernel kernel;
    DepthBias bias;
    bool receiverPlane = true;
    double minFilter = 1.0;
    double minVariance = 1e-5, bleed = 0.0, exponent = 80.0;
    bool derivativeBias = true, studyClamp = false;
    bool coneTest = true;
  };
  explicit Pcss(const Params& p) : p_(p) {}

  [[nodiscard]] AlgorithmMemory estimateMemory(const MemoryEstimateContext& ctx) const override {
    const std::uint64_t m = ctx.largestMap();
    std::uint64_t b = 3 * m;  // min-max pyramid
    if (p_.filter == PcssFilter::Vsm) b += 8 * m + (p_.sat ? 16 * m : 0);  // moments; double table of 2 channels
    if (p_.filter == PcssFilter::Esm) b += 4 * m + (p_.sat ? 24 * m : 0);  // exp payload; exact table
    return {ctx.allMaps(), false, 0, b};
  }

  void buildMaps(const ShadowInputs& in) override {
    range_ = depthRange(in.map());
    pyramid_.build(in.map());
    if (p_.filter == PcssFilter::Vsm) buildMomentImage(in.map(), range_, p_.derivativeBias, payload_);
    if (p_.filter == PcssFilter::Esm) {
      if (p_.sat) {
        buildExpLogImage(in.map(), range_, p_.exponent, payload_);
        // Exact table: a double one cancels for values spanning e^-80..1 (see
        // ExactSummedAreaTable), which blackened lit receivers with blockers nearby.
        exactSat_.build(payload_, [](double l) { return std::exp(l); });
        return;
      }
      buildPayloadImage(ExpRows(in.map(), range_, p_.exponent, true), payload_);  // in (0, 1]: averaged linearly below
    }
    if (p_.filter == PcssFilter::Vsm && p_.sat) sat_.build(payload_);
  }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const Light& l = in.light;
    double wL[2] = {0.0, 0.0};
    if (l.shape == LightShape::Rect) {
      wL[0] = l.size.x;
      wL[1] = l.size.y;
    } else if (l.shape == LightShape::Disk) {
      wL[0] = wL[1] = 2.0 * l.size.x;
    }
    const std::size_t npix = vis.size();
    if (aovsOn_) {
      // NaN where not computed (background, back-facing, outside the map, early out).
      const float nan = std::numeric_limits<float>::quiet_NaN();
      aovs_ = {{"blocker_depth", "scene units", "average depth of the blockers found by the search", {}},
               {"search_width", "texels", "width of the blocker-search region (the larger axis)", {}},
               {"filter_width", "texels", "width of the filter kernel from the penumbra estimate (mean of the axes)", {}},
               {"umbra_early_out", "", "1 where the min-max pyramid decided the umbra without taps", {}}};
      for (Aov& a : aovs_) a.values.assign(npix, nan);
    } else {
      aovs_.clear();
    }
    const bool sun = l.directional();
    const double sunTan = sun ? std::tan(glm::radians(0.5 * static_cast<double>(l.angularDiameterDeg))) : 0.0;
    const BlockerSearch search(in.map(), p_.searchTaps, &pyramid_, p_.coneTest, sun);
    forEachReceiver(in, vis, p_.bias, p_.receiverPlane, [&](const ReceiverLookup& r, std::size_t pixel) -> double {
      double wLr[2] = {wL[0], wL[1]};
      if (sun) wLr[0] = wLr[1] = 2.0 * sunTan * r.z;  // see pcssEstimate
      if (p_.filter == PcssFilter::Pcf && (wLr[0] > 0.0 || wLr[1] > 0.0) && centreInFront(in.map(), r)) {
        // Umbra: if every texel the search or any filter kernel (at most as wide as the
        // search region, or min_filter) can read is in front of the receiver, PCF gives 0.
        const double w = std::max(2.0 * searchHalfMax(in.map(), r, wLr), p_.minFilter);
        if (pcfEarlyOut(in.map(), r, w, pyramid_) == 0) {
          if (aovsOn_) aovs_[3].values[pixel] = 1.0f;
          return 0.0;
        }
      }
      const PcssEstimate e = search.estimate(r, wLr, range_.minDepth, p_.minFilter);
      if (aovsOn_) {
        aovs_[3].values[pixel] = 0.0f;
        aovs_[1].values[pixel] = static_cast<float>(2.0 * std::max(e.searchHalf[0], e.searchHalf[1]));
        if (e.blockers) {
          aovs_[0].values[pixel] = static_cast<float>(e.zBlocker);
          aovs_[2].values[pixel] = static_cast<float>(0.5 * (e.filterTexels[0] + e.filterTexels[1]));
        }
      }
      if (!e.blockers && (wLr[0] > 0.0 || wLr[1] > 0.0)) return 1.0;
      const double fx = e.blockers ? e.filterTexels[0] : p_.minFilter, fy = e.blockers ? e.filterTexels[1] : p_.minFilter;
      if (p_.filter == PcssFilter::Pcf) {
        PcfKernel k = p_.kernel;
        k.taps = p_.filterTaps;
        const double rot = k.sampling == PcfSampling::Poisson
                               ? 2.0 * std::numbers::pi * randomFloat(in.seed, pixel, in.lightIndex, 0, 0)
                               : 0.0;
        return pcfFilter(in.map(), r, 0.5 * (fx + fy), k, rot, &pyramid_);
      }
      double mean[2] = {0.0, 0.0};
      if (p_.sat && p_.filter == PcssFilter::Esm) {
        mean[0] = exactSat_.boxMean(r.sx - 0.5 * fx, r.sy - 0.5 * fy, r.sx + 0.5 * fx, r.sy + 0.5 * fy);
      } else if (p_.sat) {
        sat_.boxMean(r.sx - 0.5 * fx, r.sy - 0.5 * fy, r.sx + 0.5 * fx, r.sy + 0.5 * fy, mean);
      } else {
        const int n = p_.filterTaps;
        float s[2];
        for (int j = 0; j < n; ++j)
          for (int i = 0; i < n; ++i) {
            sampleBilinear(payload_, r.sx + ((i + 0.5) / n - 0.5) * fx, r.sy + ((j + 0.5) / n - 0.5) * fy, s);
            for (int c = 0; c < payload_.channels; ++c) mean[c] += s[c];
          }
        for (double& m : mean) m /= n * n;
      }
      const double z = std::clamp(range_.normalize(r.z), 0.0, 1.0);
      if (p_.filter == PcssFilter::Vsm) return chebyshevVisibility(z, mean[0], mean[1], p_.minVariance, p_.bleed);
      return esmVisibility(z, mean[0] > 0.0 ? std::log(mean[0]) : -1e30, p_.exponent, p_.studyClamp);
    });
  }

 private:
  /// Whether the receiver's own texel is in the map and in front of the receiver's
  /// plane. The umbra test needs it: it returns 0 only when its window lies in the
  /// map and the window's largest depth is below its smallest compare depth, and the
  /// window holds this texel, whose depth is at most that largest depth and whose
  /// compare depth at least that smallest one (rounded products and sums are
  /// monotone). So skipping the test where this is false changes no result, and
  /// spares the pyramid query of lit receivers (in Sponza the test never succeeds).
  [[nodiscard]] static bool centreInFront(const LightDepthMap& map, const ReceiverLookup& r) {
    const int cx = fastFloor(r.sx), cy = fastFloor(r.sy);
    if (cx < 0 || cy < 0 || cx >= map.width() || cy >= map.height()) return false;
    // Indexed as the pyramid and the taps index the map (PCSS reads whole maps). A NaN
    // depth counts as in front: the pyramid skips NaN texels, so its maximum does not
    // bound one.
    const float d = map.lsDepth[static_cast<std::size_t>(cy) * static_cast<std::size_t>(map.width()) +
                                static_cast<std::size_t>(cx)];
    return !(static_cast<double>(d) >= r.compareDepth(cx, cy));
  }
  /// The larger half-width (texels) of the blocker-search region.
  [[nodiscard]] double searchHalfMax(const LightDepthMap& map, const ReceiverLookup& r, const double (&wL)[2]) const {
    const RasterView& v = map.view;
    const double zNear = std::min(range_.minDepth, r.z);
    if (v.kind == ProjectionKind::Perspective)
      return std::max(0.5 * wL[0] * (1.0 / zNear - 1.0 / r.z) * v.width / (2.0 * v.tanHalfX),
                      0.5 * wL[1] * (1.0 / zNear - 1.0 / r.z) * v.height / (2.0 * v.tanHalfY));
    return std::max(0.5 * wL[0] * (r.z - zNear) / r.z / (2.0 * v.halfWidth / v.width),
                    0.5 * wL[1] * (r.z - zNear) / r.z / (2.0 * v.halfHeight / v.height));
  }
  Params p_;
  MinMaxPyramid pyramid_;
  DepthRange range_;
  MapImage payload_;
  SummedAreaTable sat_;
  ExactSummedAreaTable exactSat_;
  bool aovsOn_ = false;
  std::vector<Aov> aovs_;

 public:
  void enableAovs(bool on) override { aovsOn_ = on; }
  [[nodiscard]] std::span<const Aov> aovs() const override { return aovs_; }
};

}  // namespace

AlgorithmInfo pcssAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "pcss";
  info.summary = "percentage-closer soft shadows: blocker search, penumbra estimate, PCF/VSM/ESM filter";
  info.reference = "R. Fernando, Percentage-Closer Soft Shadows, SIGGRAPH 2005 sketch";
  info.params = {
      {"search", ParamType::Int, "7", "taps", "blocker-search taps per side (the mobile study's 7x7)", {}, 1, 63},
      {"filter_taps", ParamType::Int, "5", "taps", "filter taps per side (the study's 5x5)", {}, 1, 63},
      {"filter", ParamType::Choice, "pcf", "", "filter of step 3", {"pcf", "vsm", "esm"}},
      {"sat", ParamType::Bool, "false", "", "vsm/esm: exact box mean from a summed-area table, sized per pixel", {}},
      {"min_filter", ParamType::Float, "1", "texels", "smallest filter width", {}, 0.0, 1e4},
      {"cone_test", ParamType::Bool, "true", "", "count a search tap only if it lies in the receiver-to-light cone at "
                                                 "its own depth (false: Fernando's region test alone)", {}},
      {"min_variance", ParamType::Float, "1e-5", "normalised depth^2", "vsm filter: variance floor", {}, 0.0, 1.0},
      {"bleed", ParamType::Float, "0", "", "vsm filter: light-bleeding reduction threshold", {}, 0.0, 0.999},
      {"derivative_bias", ParamType::Bool, "true", "", "vsm filter: derivative term in the second moment", {}},
      {"exponent", ParamType::Float, "80", "1 / normalised depth",
       "esm filter: exponent c (at most 80: exp(c (z - 1)) is averaged linearly and must stay a normal float)", {},
       0.1, 80.0},
      {"clamp", ParamType::Choice, "none", "", "esm filter: the study's clamp", {"none", "study"}},
  };
  for (auto& p : pcfCommonParams()) info.params.push_back(p);
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    Pcss::Params p;
    p.searchTaps = ps.getInt("search");
    p.filterTaps = ps.getInt("filter_taps");
    const std::string f = ps.getChoice("filter");
    p.filter = f == "vsm" ? PcssFilter::Vsm : f == "esm" ? PcssFilter::Esm : PcssFilter::Pcf;
    p.sat = ps.getBool("sat");
    p.kernel.sampling = ps.getChoice("sampling") == "poisson" ? PcfSampling::Poisson : PcfSampling::Grid;
    p.kernel.bilinear = ps.getBool("bilinear");
    p.kernel.earlyOut = ps.getBool("early_out");
    p.bias = depthBiasFrom(ps);
    p.receiverPlane = ps.getBool("receiver_plane");
    p.minFilter = ps.getFloat("min_filter");
    p.coneTest = ps.getBool("cone_test");
    p.minVariance = ps.getFloat("min_variance");
    p.bleed = ps.getFloat("bleed");
    p.derivativeBias = ps.getBool("derivative_bias");
    p.exponent = ps.getFloat("exponent");
    p.studyClamp = ps.getChoice("clamp") == "study";
    return std::make_unique<Pcss>(p);
  };
  return info;
}

}  // namespace penumbra
