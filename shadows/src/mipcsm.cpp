// `mipcsm`: mipmapped convolution shadow maps with the filter size from the PCSS
// penumbra estimate (§2.5.3 of the mobile study: "MIPCSM"; CSM: Annen et al.,
// "Convolution Shadow Maps", EGSR 2007; PCSS: Fernando 2005; filtering CSM by
// mipmaps for soft shadows: Annen, Dong, Mertens, Bekaert, Seidel, Kautz, "Real-time,
// All-frequency Shadows in Dynamic Scenes", SIGGRAPH 2008).
//
//  1. Build: the convolution basis images of the light's map (cos and sin of
//     (2k - 1) pi d, 2M channels; moments.h), blurred by a `kernel`-tap box first (the
//     study's pre-pass blur against the blockiness of discrete levels), then either
//       mip: a mipmap, each level the 2 x 2 box mean of the one below (edges
//            clamped), or
//       sat: a summed-area table (Crow 1984) of the same blurred basis.
//  2. Per receiver: the PCSS blocker search and penumbra estimate (pcss.h; the same
//     light sizes as `pcss`, suns included) give the filter width w in texels (at
//     least `min_filter`); no blockers -> V = 1.
//  3. The basis averaged over that width: mip: trilinear, level log2(w) (bilinear in
//     the two nearest levels, linear between them: an approximately w-wide box, as
//     the study chooses the LOD from the penumbra); sat: the exact w x w box mean (w
//     per axis). Then CSM's reconstruction of the depth test (`convolution`'s terms,
//     alpha, offset and scale).
// `lookup=sat` is the SAT variant the study compares against; mip uses less memory
// (4/3 of the basis instead of a double-precision table) and builds faster.
#include <algorithm>
#include <cmath>

#include "penumbra/core/parallel.h"
#include "penumbra/shadows/moments.h"
#include "penumbra/shadows/pcss.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

namespace {

class MipCsm final : public ShadowAlgorithm {
 public:
  struct Params {
    ConvolutionBasis basis;
    int kernel = 3, searchTaps = 7;
    bool sat = false, coneTest = true;
    double minFilter = 1.0;
  };
  explicit MipCsm(const Params& p) : p_(p) {}

  void buildMaps(const ShadowInputs& in) override {
    const LightDepthMap& map = in.map();
    range_ = depthRange(map);
    pyramid_.build(map);
    levels_.resize(1);
    prefilterRows(ConvolutionRows(map, range_, p_.basis), p_.kernel, PrefilterKind::Box, levels_[0], scratch_);
    if (p_.sat) {
      sat_.build(levels_[0]);
      return;
    }
    while (levels_.back().width > 1 || levels_.back().height > 1) {
      const MapImage& src = levels_.back();
      MapImage next;
      const int W = (src.width + 1) / 2, H = (src.height + 1) / 2, C = src.channels;
      next.resize(W, H, C);
      parallelFor(0, static_cast<std::size_t>(H), 1, [&](std::size_t yy) {
        const int y = static_cast<int>(yy);
        const int y0 = std::min(2 * y, src.height - 1), y1 = std::min(2 * y + 1, src.height - 1);
        for (int x = 0; x < W; ++x) {
          const int x0 = std::min(2 * x, src.width - 1), x1 = std::min(2 * x + 1, src.width - 1);
          const float *a = src.at(x0, y0), *b = src.at(x1, y0), *c = src.at(x0, y1), *d = src.at(x1, y1);
          float* o = next.at(x, y);
          for (int k = 0; k < C; ++k) o[k] = 0.25f * ((a[k] + b[k]) + (c[k] + d[k]));
        }
      });
      levels_.push_back(std::move(next));
    }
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
    const bool sun = l.directional();
    const double sunTan = sun ? std::tan(glm::radians(0.5 * static_cast<double>(l.angularDiameterDeg))) : 0.0;
    const int C = 2 * p_.basis.terms;
    const BlockerSearch search(in.map(), p_.searchTaps, &pyramid_, p_.coneTest, sun);
    forEachReceiver(in, vis, DepthBias{0.0, 0.0, 10.0}, false, [&](const ReceiverLookup& r, std::size_t) -> double {
      double wLr[2] = {wL[0], wL[1]};
      if (sun) wLr[0] = wLr[1] = 2.0 * sunTan * r.z;  // see pcssEstimate
      const PcssEstimate e = search.estimate(r, wLr, range_.minDepth, p_.minFilter);
      if (!e.blockers && (wLr[0] > 0.0 || wLr[1] > 0.0)) return 1.0;
      const double fx = e.blockers ? e.filterTexels[0] : p_.minFilter, fy = e.blockers ? e.filterTexels[1] : p_.minFilter;
      float basis[32];
      if (p_.sat) {
        double mean[32];
        sat_.boxMean(r.sx - 0.5 * fx, r.sy - 0.5 * fy, r.sx + 0.5 * fx, r.sy + 0.5 * fy, mean);
        for (int k = 0; k < C; ++k) basis[k] = static_cast<float>(mean[k]);
      } else {
        // Trilinear at level log2(w): bilinear in levels l and l + 1, blended by the fraction.
        const double lod = std::clamp(std::log2(std::max({fx, fy, 1.0})), 0.0, static_cast<double>(levels_.size() - 1));
        const int l0 = static_cast<int>(lod), l1 = std::min(l0 + 1, static_cast<int>(levels_.size()) - 1);
        const double t = lod - l0;
        float a[32], b[32];
        const double s0 = std::ldexp(1.0, -l0), s1 = std::ldexp(1.0, -l1);
        sampleBilinear(levels_[l0], r.sx * s0, r.sy * s0, a);
        sampleBilinear(levels_[l1], r.sx * s1, r.sy * s1, b);
        for (int k = 0; k < C; ++k) basis[k] = static_cast<float>((1.0 - t) * a[k] + t * b[k]);
      }
      return convolutionVisibility(std::clamp(range_.normalize(r.z), 0.0, 1.0), basis, p_.basis);
    });
  }

 private:
  Params p_;
  DepthRange range_;
  MinMaxPyramid pyramid_;
  std::vector<MapImage> levels_;  // level 0: the blurred basis
  PrefilterScratch scratch_;
  SummedAreaTable sat_;
};

}  // namespace

AlgorithmInfo mipcsmAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "mipcsm";
  info.summary = "mipmapped convolution shadow maps, filter size from the PCSS penumbra estimate (or a SAT)";
  info.reference = "T. Annen et al., Convolution Shadow Maps, EGSR 2007, and Real-time, All-frequency Shadows in "
                   "Dynamic Scenes, SIGGRAPH 2008; R. Fernando, Percentage-Closer Soft Shadows, 2005";
  info.params = {
      {"lookup", ParamType::Choice, "mip", "", "mip: trilinear mipmap lookup at level log2(width); sat: exact box "
                                               "mean from a summed-area table", {"mip", "sat"}},
      {"kernel", ParamType::Int, "3", "texels", "pre-pass box blur of the basis (odd; 1 = none)", {}, 1, 255},
      {"search", ParamType::Int, "7", "taps", "blocker-search taps per side", {}, 1, 63},
      {"min_filter", ParamType::Float, "1", "texels", "smallest filter width", {}, 0.0, 1e4},
      {"cone_test", ParamType::Bool, "true", "", "blocker search: count a tap only inside the receiver-to-light cone "
                                                 "at its depth (pcss.h)", {}},
      {"terms", ParamType::Int, "8", "", "M: Fourier terms (2M channels)", {}, 4, 16},
      {"alpha", ParamType::Float, "1", "", "ringing suppression: term k is scaled by exp(-alpha (k/M)^2)", {}, 0.0, 100.0},
      {"offset", ParamType::Float, "0.05", "normalised depth", "receiver offset towards the light", {}, 0.0, 0.25},
      {"scale", ParamType::Float, "2", "", "sharpening V = clamp(scale (f - 1/2) + 1/2)", {}, 1.0, 16.0},
  };
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    MipCsm::Params p;
    p.sat = ps.getChoice("lookup") == "sat";
    p.kernel = ps.getInt("kernel");
    if (p.kernel % 2 == 0) paramError("mipcsm", "kernel", p.kernel, "the kernel must have an odd number of taps");
    p.searchTaps = ps.getInt("search");
    p.minFilter = ps.getFloat("min_filter");
    p.coneTest = ps.getBool("cone_test");
    p.basis = ConvolutionBasis{ps.getInt("terms"), ps.getFloat("alpha"), ps.getFloat("offset"), ps.getFloat("scale")};
    return std::make_unique<MipCsm>(p);
  };
  return info;
}

}  // namespace penumbra
