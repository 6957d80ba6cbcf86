#include "penumbra/eval/aliasing.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>

#include "penumbra/core/error.h"

namespace penumbra {

namespace IBA = OIIO::ImageBufAlgo;

namespace {

constexpr int kThreads = 1;         // deterministic reductions
constexpr int kFineBins = 1600;     // log2 footprint in [-8, 8] at 1/100 octave, for percentiles

OIIO::ImageBuf image(const std::vector<float>& data, int w, int h, int channels) {
  OIIO::ImageBuf b(OIIO::ImageSpec(w, h, channels, OIIO::TypeDesc::FLOAT));
  b.set_pixels(b.roi(), OIIO::TypeDesc::FLOAT, data.data());
  return b;
}

}  // namespace

AliasingMetrics computeAliasing(std::span<const float> v, std::span<const float> exact,
                                std::span<const std::uint8_t> covered, std::span<const float> footprint, int w, int h) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  PENUMBRA_CHECK(v.size() == n && exact.size() == n && covered.size() == n, "buffers for ", w, "x", h);
  PENUMBRA_CHECK(footprint.empty() || footprint.size() == n, "footprint ", footprint.size());
  AliasingMetrics m;
  // Counted in the classifying pass (three OIIO compare passes over 0/1 images
  // before: the same counts at several times the cost, for every study cell).
  std::uint64_t d = 0, l = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!covered[i]) continue;
    ++m.covered;
    const bool lit = v[i] >= 0.5f, exactLit = exact[i] >= 0.5f;
    d += !lit && exactLit;
    l += lit && !exactLit;
  }
  if (m.covered > 0) {
    m.overDarkening = static_cast<double>(d) / m.covered;
    m.leak = static_cast<double>(l) / m.covered;
    m.mismatch = static_cast<double>(d + l) / m.covered;
  }
  if (footprint.empty()) return m;
  // Channel 0: log2 footprint, channel 1: 1 for pixels a map decides. Pixels no map
  // decides are 0 in both channels, which the histogram skips (ignore_empty).
  std::vector<float> lf(2 * n, 0.0f);
  std::uint64_t above = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!covered[i] || !(footprint[i] > 0.0f)) continue;
    const double l2 = std::isfinite(footprint[i]) ? std::log2(static_cast<double>(footprint[i])) : FootprintHistogram::kLog2Max;
    lf[2 * i] = static_cast<float>(std::clamp(l2, FootprintHistogram::kLog2Min, FootprintHistogram::kLog2Max));
    lf[2 * i + 1] = 1.0f;
    above += footprint[i] > 1.0f;
  }
  const OIIO::ImageBuf L = image(lf, w, h, 2);
  const auto fine = IBA::histogram(L, 0, kFineBins, static_cast<float>(FootprintHistogram::kLog2Min),
                                   static_cast<float>(FootprintHistogram::kLog2Max), true, {}, kThreads);
  const auto coarse = IBA::histogram(L, 0, FootprintHistogram::kBins, static_cast<float>(FootprintHistogram::kLog2Min),
                                     static_cast<float>(FootprintHistogram::kLog2Max), true, {}, kThreads);
  PENUMBRA_CHECK(fine.size() == kFineBins && coarse.size() == FootprintHistogram::kBins, "histogram failed");
  m.histogram.counts.assign(coarse.begin(), coarse.end());
  for (auto c : fine) m.footprintPixels += c;
  if (m.footprintPixels == 0) return m;
  m.undersampled = static_cast<double>(above) / m.footprintPixels;
  auto percentile = [&](double q) {
    const double target = q * static_cast<double>(m.footprintPixels);
    double acc = 0.0;
    for (int b = 0; b < kFineBins; ++b) {
      acc += static_cast<double>(fine[b]);
      if (acc >= target)  // the bin's centre
        return std::exp2(FootprintHistogram::kLog2Min +
                         (FootprintHistogram::kLog2Max - FootprintHistogram::kLog2Min) * (b + 0.5) / kFineBins);
    }
    return std::exp2(FootprintHistogram::kLog2Max);
  };
  m.footprintMedian = percentile(0.5);
  m.footprintP90 = percentile(0.9);
  return m;
}

std::vector<std::pair<std::string, double>> aliasingColumns(const AliasingMetrics& m) {
  return {{"mismatch", m.mismatch},
          {"mismatch_over_dark", m.overDarkening},
          {"mismatch_leak", m.leak},
          {"texel_px_median", m.footprintMedian},
          {"texel_px_p90", m.footprintP90},
          {"texel_undersampled", m.undersampled}};
}

}  // namespace penumbra
