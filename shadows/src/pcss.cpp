#include "penumbra/shadows/pcss.h"
#include "penumbra/shadows/registry.h"

#include <cmath>
#include <limits>
#include <numbers>

#include "penumbra/core/random.h"
#include "penumbra/shadows/moments.h"

namespace penumbra {

PcssEstimate pcssEstimate(const LightDepthMap& map, const ReceiverLookup& r, const double (&wL)[2], double zMin,
                          int searchTaps, double minFilter, const MinMaxPyramid* pyramid, bool coneTest,
                          bool directional) {
  PcssEstimate e;
  const RasterView& v = map.view;
  const bool persp = v.kind == ProjectionKind::Perspective;
  // Texels per unit of the map's image-plane coordinate, per axis.
  const double texelsPerTan[2] = {v.width / (2.0 * v.tanHalfX), v.height / (2.0 * v.tanHalfY)};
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
  if (pyramid) {
    // Tighten the region once: any blocker inside it is at least as far as the nearest
    // depth in it, so the region for that depth still contains every blocker. (More
    // passes shrink it further but cost more than they save: bench_shadows.)
    for (int iter = 0; iter < 1; ++iter) {
      const int x0 = std::max(fastFloor(r.sx - half[0]), 0), x1 = std::min(fastFloor(r.sx + half[0]), W - 1);
      const int y0 = std::max(fastFloor(r.sy - half[1]), 0), y1 = std::min(fastFloor(r.sy + half[1]), H - 1);
      if (x0 > x1 || y0 > y1) break;
      float lo, hi;
      pyramid->query(x0, y0, x1, y1, lo, hi);
      if (!(lo > zMin) || !std::isfinite(lo)) break;
      zMin = lo;
      halfWidths(zMin, half);
    }
  }
  const int n = std::max(searchTaps, 1);
  double sum = 0.0;
  int count = 0;
  e.searchHalf[0] = half[0];
  e.searchHalf[1] = half[1];
  if (pyramid) {
    // No texel of the search region in front of the receiver plane: no tap can find a blocker.
    const int x0 = std::max(fastFloor(r.sx - half[0]), 0), x1 = std::min(fastFloor(r.sx + half[0]), W - 1);
    const int y0 = std::max(fastFloor(r.sy - half[1]), 0), y1 = std::min(fastFloor(r.sy + half[1]), H - 1);
    if (x0 > x1 || y0 > y1) return e;
    float lo, hi;
    pyramid->query(x0, y0, x1, y1, lo, hi);
    if (lo >= r.maxCompare(x0, y0, x1, y1)) return e;
  }
  int tx[64], ty[64];
  const int m = std::min(n, 64);
  for (int i = 0; i < m; ++i) {
    tx[i] = fastFloor(r.sx + ((i + 0.5) / m - 0.5) * 2.0 * half[0]);
    ty[i] = fastFloor(r.sy + ((i + 0.5) / m - 0.5) * 2.0 * half[1]);
  }
  const float* depth = map.lsDepth.data();
  for (int j = 0; j < m; ++j) {
    if (ty[j] < 0 || ty[j] >= H) continue;
    const float* row = depth + static_cast<std::size_t>(ty[j]) * W;
    const double rowCompare = r.base + r.gy * ty[j];
    for (int i = 0; i < m; ++i) {
      if (tx[i] < 0 || tx[i] >= W) continue;
      const float d = row[tx[i]];
      if (!(d < rowCompare + r.gx * tx[i])) continue;
      if (coneTest) {
        // Only texels inside the cone from the receiver to the light *at their own
        // depth* can block any of it (half a texel of slack for the texel's extent).
        const double zd = d;
        for (int a = 0; a < 2; ++a) {
          const double reach = persp ? 0.5 * wL[a] * (1.0 / zd - 1.0 / r.z) * texelsPerTan[a]
                                     : 0.5 * wL[a] * (r.z - zd) / r.z / texelWorld[a];
          const double off = a == 0 ? tx[i] + 0.5 - r.sx : ty[j] + 0.5 - r.sy;
          if (std::abs(off) > reach + 0.5) goto outside;
        }
      }
      sum += d;
      ++count;
    outside:;
    }
  }
  if (count == 0) return e;
  e.blockers = true;
  e.zBlocker = sum / count;
  for (int a = 0; a < 2; ++a) {
    e.penumbraWorld[a] = directional ? (r.z - e.zBlocker) / r.z * wL[a] : (r.z - e.zBlocker) / e.zBlocker * wL[a];
    e.filterTexels[a] = std::max(minFilter, e.penumbraWorld[a] / texelWorld[a]);
  }
  return e;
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
    forEachReceiver(in, vis, p_.bias, p_.receiverPlane, [&](const ReceiverLookup& r, std::size_t pixel) -> double {
      double wLr[2] = {wL[0], wL[1]};
      if (sun) wLr[0] = wLr[1] = 2.0 * sunTan * r.z;  // see pcssEstimate
      if (p_.filter == PcssFilter::Pcf && (wLr[0] > 0.0 || wLr[1] > 0.0)) {
        // Umbra: if every texel the search or any filter kernel (at most as wide as the
        // search region, or min_filter) can read is in front of the receiver, PCF gives 0.
        const double w = std::max(2.0 * searchHalfMax(in.map(), r, wLr), p_.minFilter);
        if (pcfEarlyOut(in.map(), r, w, pyramid_) == 0) {
          if (aovsOn_) aovs_[3].values[pixel] = 1.0f;
          return 0.0;
        }
      }
      const PcssEstimate e =
          pcssEstimate(in.map(), r, wLr, range_.minDepth, p_.searchTaps, p_.minFilter, &pyramid_, p_.coneTest, sun);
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
