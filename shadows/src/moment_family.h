// Internal: what vsm, esm and convolution share (not a public header). Each is a
// post-process of the light's depth map into a filterable payload, built in
// buildMaps, prefiltered or turned into a summed-area table, then looked up per
// receiver; see penumbra/shadows/moments.h for the three methods.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "penumbra/core/error.h"
#include "penumbra/shadows/filtering.h"
#include "penumbra/shadows/moments.h"
#include "penumbra/shadows/registry.h"

namespace penumbra::detail {

inline PrefilterKind prefilterFrom(const ParamSet& ps) {
  return ps.getChoice("filter") == "gaussian" ? PrefilterKind::Gaussian : PrefilterKind::Box;
}

inline int oddTaps(const std::string& algorithm, const ParamSet& ps, const char* key) {
  const int t = ps.getInt(key);
  if (t % 2 == 0) paramError(algorithm, key, t, "the kernel must have an odd number of taps");
  return t;
}

inline std::vector<ParamSpec> filterParams() {
  return {
      {"kernel", ParamType::Int, "5", "texels", "prefilter width (odd): 1 = unfiltered, 3, 5, 7 as in the mobile study",
       {}, 1, 255},
      {"filter", ParamType::Choice, "box", "", "prefilter shape (Gaussian: sigma = kernel / 4)", {"box", "gaussian"}},
  };
}

/// Common shape of the three: build a payload per light, then look it up.
class MomentAlgorithm : public ShadowAlgorithm {
 public:
  MomentAlgorithm(int kernel, PrefilterKind filter, bool sat) : kernel_(kernel), filter_(filter), sat_(sat) {}

  /// The payload of `channels` floats per texel and, with sat=true, a table of
  /// `satBytes` per texel; otherwise the prefilter's rows (prefilterRows: per worker,
  /// a padded row and a ring of `kernel` rows; counted for every hardware thread).
  [[nodiscard]] AlgorithmMemory payloadMemory(const MemoryEstimateContext& ctx, int channels, int satBytes) const {
    const std::uint64_t m = ctx.largestMap();
    std::uint64_t width = 0;
    for (const glm::ivec2& s : ctx.lightMaps) width = std::max<std::uint64_t>(width, static_cast<std::uint64_t>(s.x));
    const std::uint64_t rows = static_cast<std::uint64_t>(ThreadPool::hardwareThreads()) *
                               (static_cast<std::uint64_t>(kernel_) + 2) * (width + static_cast<std::uint64_t>(kernel_)) *
                               4u * static_cast<std::uint64_t>(channels);
    return {ctx.allMaps(), false, 0, 4 * channels * m + (sat_ ? static_cast<std::uint64_t>(satBytes) * m : rows)};
  }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    aovs_ = aovsOn_ ? aovSpecs() : std::vector<Aov>{};
    for (Aov& a : aovs_) a.values.assign(vis.size(), std::numeric_limits<float>::quiet_NaN());
    forEachReceiver(in, vis, DepthBias{0.0, 0.0, 10.0}, false, [&](const ReceiverLookup& r, std::size_t pixel) {
      const double z = std::clamp(range_.normalize(r.z), 0.0, 1.0);
      if (aovsOn_) recordAovs(z, r, pixel);
      return visibility(z, r);
    });
  }
  void enableAovs(bool on) override { aovsOn_ = on; }
  [[nodiscard]] std::span<const Aov> aovs() const override { return aovs_; }

 protected:
  virtual double visibility(double zNorm, const ReceiverLookup& r) const = 0;
  /// The method's AOVs (names, units; values are filled per pixel by recordAovs).
  [[nodiscard]] virtual std::vector<Aov> aovSpecs() const { return {}; }
  virtual void recordAovs(double /*zNorm*/, const ReceiverLookup& /*r*/, std::size_t /*pixel*/) {}
  bool aovsOn_ = false;
  std::vector<Aov> aovs_;
  /// Box mean over the kernel from the SAT (kernel texels wide, centred on the receiver).
  void satMean(const ReceiverLookup& r, double* out) const {
    const double h = 0.5 * kernel_;
    sat_table_.boxMean(r.sx - h, r.sy - h, r.sx + h, r.sy + h, out);
  }
  int kernel_;
  PrefilterKind filter_;
  bool sat_;
  DepthRange range_;
  MapImage image_;             // kept across frames: rebuilding does not allocate
  PrefilterScratch scratch_;
  SummedAreaTable sat_table_;
};

}  // namespace penumbra::detail
