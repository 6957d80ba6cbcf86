#include "penumbra/eval/metrics.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <bit>
#include <cmath>

#include "penumbra/core/error.h"

namespace penumbra {

namespace IBA = OIIO::ImageBufAlgo;

namespace {

constexpr int kThreads = 1;  // deterministic reductions

// How the statistics are computed (and why not as before). Every region's |e| is
// packed as one channel of a single interleaved image, zero outside the region, in
// one pass that also classifies the pixels; OpenImageIO's computePixelStats then
// gives every region's sum, sum of squares and maximum in one pass over it. The
// percentile is the exact order statistic (std::nth_element over the region's
// values). The earlier form (sub, a mask image and mul per region, then compare,
// abs and histogram on each: some thirty full-image passes through ImageBuf's
// generic iterators and as many temporaries) cost more than most renders in the
// studies: 30 s of metrics against 21 s of renders on a 70-cell part of `s0`.

/// The smallest value v with at least 99% of `values` <= v (0 for none). Reorders.
double percentile99(std::vector<float>& values) {
  if (values.empty()) return 0.0;
  const std::size_t n = values.size();
  // ceil(0.99 n) values at or below it, in integers: (99 n + 99) / 100.
  const std::size_t k = (99 * n + 99) / 100 - 1;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

/// Error statistics of each channel of `packed` (|e| in the region, 0 outside; `nc`
/// interleaved channels of w x h), over counts[c] region pixels, with the values of
/// each region for its percentile.
std::vector<ErrorStats> packedStats(const std::vector<float>& packed, int nc, int w, int h,
                                    std::vector<std::vector<float>>& values) {
  OIIO::ImageBuf buf(OIIO::ImageSpec(w, h, nc, OIIO::TypeDesc::FLOAT), const_cast<float*>(packed.data()));
  const OIIO::ImageBufAlgo::PixelStats ps = IBA::computePixelStats(buf, {}, kThreads);
  PENUMBRA_CHECK(ps.sum.size() == static_cast<std::size_t>(nc) && ps.sum2.size() == ps.sum.size(),
                 "computePixelStats failed: ", buf.geterror());
  std::vector<ErrorStats> out(static_cast<std::size_t>(nc));
  for (int c = 0; c < nc; ++c) {
    ErrorStats& s = out[static_cast<std::size_t>(c)];
    std::vector<float>& vals = values[static_cast<std::size_t>(c)];
    s.pixels = vals.size();
    if (s.pixels == 0) continue;
    const double n = static_cast<double>(s.pixels);
    s.mae = ps.sum[static_cast<std::size_t>(c)] / n;
    s.rmse = std::sqrt(ps.sum2[static_cast<std::size_t>(c)] / n);
    s.maxAbs = ps.max[static_cast<std::size_t>(c)];
    s.p99Abs = percentile99(vals);
  }
  return out;
}

}  // namespace

VisibilityMetrics computeMetrics(std::span<const float> v, std::span<const float> ref,
                                 std::span<const std::uint8_t> covered, int w, int h, const MetricThresholds& t) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  PENUMBRA_CHECK(v.size() == n && ref.size() == n && covered.size() == n, "buffers ", v.size(), "/", ref.size(), "/",
                 covered.size(), " for ", w, "x", h);
  // Channels: 0 all covered pixels, 1 umbra, 2 lit, 3 penumbra (by the reference's value).
  constexpr int kChannels = 4;
  std::vector<float> packed(n * kChannels, 0.0f);
  std::vector<std::vector<float>> values(kChannels);
  std::uint64_t leak = 0, dark = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!covered[i]) continue;
    const float e = v[i] - ref[i], a = std::abs(e);
    const int region = ref[i] <= t.umbra ? 1 : ref[i] >= t.lit ? 2 : 3;
    packed[i * kChannels] = a;
    packed[i * kChannels + region] = a;
    values[0].push_back(a);
    values[static_cast<std::size_t>(region)].push_back(a);
    leak += e > t.leak;
    dark += -e > t.overDarkening;
  }
  VisibilityMetrics m;
  m.covered = values[0].size();
  const std::vector<ErrorStats> s = packedStats(packed, kChannels, w, h, values);
  m.all = s[0];
  m.umbra = s[1];
  m.lit = s[2];
  m.penumbra = s[3];
  if (m.covered > 0) {
    m.lightLeak = static_cast<double>(leak) / static_cast<double>(m.covered);
    m.overDarkening = static_cast<double>(dark) / static_cast<double>(m.covered);
  }
  return m;
}

double temporalInstability(std::span<const float> v, std::span<const float> vPrev, std::span<const float> ref,
                           std::span<const float> refPrev, std::span<const std::uint8_t> covered,
                           std::span<const std::uint8_t> coveredPrev, int w, int h) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  PENUMBRA_CHECK(v.size() == n && vPrev.size() == n && ref.size() == n && refPrev.size() == n && covered.size() == n &&
                     coveredPrev.size() == n,
                 "buffers for ", w, "x", h);
  std::vector<float> packed(n, 0.0f);
  std::vector<std::vector<float>> values(1);
  for (std::size_t i = 0; i < n; ++i)
    if (covered[i] && coveredPrev[i]) {
      const float dv = v[i] - vPrev[i], dr = ref[i] - refPrev[i];
      packed[i] = std::abs(dv - dr);
      values[0].push_back(packed[i]);
    }
  return packedStats(packed, 1, w, h, values)[0].mae;
}

ErrorStats regionErrorStats(std::span<const float> v, std::span<const float> ref, std::span<const std::uint8_t> region,
                            int w, int h) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  PENUMBRA_CHECK(region.size() == n && v.size() == n && ref.size() == n, "region ", region.size(), " for ", w, "x", h);
  std::vector<float> packed(n, 0.0f);
  std::vector<std::vector<float>> values(1);
  for (std::size_t i = 0; i < n; ++i)
    if (region[i]) {
      packed[i] = std::abs(v[i] - ref[i]);
      values[0].push_back(packed[i]);
    }
  return packedStats(packed, 1, w, h, values)[0];
}

ArtifactCount countArtifacts(std::span<const float> v, std::span<const float> ref, std::span<const std::uint8_t> covered,
                             int w, int h, float threshold, std::uint64_t minPixels) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  PENUMBRA_CHECK(v.size() == n && ref.size() == n && covered.size() == n, "buffers for ", w, "x", h);
  // Flood fill over the pixels above the threshold, in scan order (deterministic).
  std::vector<std::uint8_t> bad(n), seen(n);
  for (std::size_t i = 0; i < n; ++i) bad[i] = covered[i] && std::abs(v[i] - ref[i]) > threshold;
  ArtifactCount out;
  std::vector<std::size_t> stack;
  for (std::size_t start = 0; start < n; ++start) {
    if (!bad[start] || seen[start]) continue;
    std::uint64_t size = 0;
    stack.assign(1, start);
    seen[start] = 1;
    while (!stack.empty()) {
      const std::size_t p = stack.back();
      stack.pop_back();
      ++size;
      const int x = static_cast<int>(p % w), y = static_cast<int>(p / w);
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
          const std::size_t q = static_cast<std::size_t>(ny) * w + nx;
          if (bad[q] && !seen[q]) {
            seen[q] = 1;
            stack.push_back(q);
          }
        }
    }
    if (size >= minPixels) {
      ++out.regions;
      out.pixels += size;
      out.largest = std::max(out.largest, size);
    }
  }
  return out;
}

double sampleAgreement(std::span<const std::uint64_t> a, std::span<const std::uint64_t> b,
                       std::span<const std::uint8_t> covered, int samples, int wordsPerPixel) {
  PENUMBRA_CHECK(a.size() == b.size() && a.size() == covered.size() * static_cast<std::size_t>(wordsPerPixel),
                 "mask words ", a.size(), " / ", b.size(), " for ", covered.size(), " pixels x ", wordsPerPixel);
  std::uint64_t differ = 0, pairs = 0;
  const std::uint64_t lastBits = samples % 64 == 0 ? ~0ull : (1ull << (samples % 64)) - 1ull;
  for (std::size_t p = 0; p < covered.size(); ++p) {
    if (!covered[p]) continue;
    for (int k = 0; k < wordsPerPixel; ++k) {
      std::uint64_t x = a[p * wordsPerPixel + k] ^ b[p * wordsPerPixel + k];
      if (k == wordsPerPixel - 1) x &= lastBits;
      differ += static_cast<std::uint64_t>(std::popcount(x));
    }
    pairs += static_cast<std::uint64_t>(samples);
  }
  return pairs ? 1.0 - static_cast<double>(differ) / static_cast<double>(pairs) : 1.0;
}

std::vector<float> combinedVisibility(std::span<const std::span<const float>> visibility,
                                      std::span<const std::span<const float>> weights) {
  PENUMBRA_CHECK(visibility.size() == weights.size() && !visibility.empty(), "lights ", visibility.size(), " / ",
                 weights.size());
  const std::size_t n = visibility[0].size();
  std::vector<float> out(n, 1.0f);
  for (std::size_t i = 0; i < n; ++i) {
    double num = 0.0, den = 0.0;
    for (std::size_t l = 0; l < visibility.size(); ++l) {
      num += static_cast<double>(weights[l][i]) * visibility[l][i];
      den += weights[l][i];
    }
    if (den > 0.0) out[i] = static_cast<float>(num / den);
  }
  return out;
}

std::vector<std::pair<std::string, double>> metricColumns(const VisibilityMetrics& m, const std::string& prefix) {
  std::vector<std::pair<std::string, double>> cols;
  auto region = [&](const std::string& part, const ErrorStats& s) {
    cols.emplace_back(prefix + part + "rmse", s.rmse);
    cols.emplace_back(prefix + part + "mae", s.mae);
    cols.emplace_back(prefix + part + "max_abs", s.maxAbs);
    cols.emplace_back(prefix + part + "p99_abs", s.p99Abs);
    cols.emplace_back(prefix + part + "pixels", static_cast<double>(s.pixels));
  };
  region("", m.all);
  region("umbra_", m.umbra);
  region("lit_", m.lit);
  region("penumbra_", m.penumbra);
  cols.emplace_back(prefix + "light_leak", m.lightLeak);
  cols.emplace_back(prefix + "over_darkening", m.overDarkening);
  return cols;
}

std::vector<std::uint8_t> regionMask(std::span<const std::uint8_t> covered, std::span<const std::uint8_t> region) {
  PENUMBRA_CHECK(covered.size() == region.size(), "covered ", covered.size(), " region ", region.size());
  std::vector<std::uint8_t> m(covered.size());
  for (std::size_t i = 0; i < m.size(); ++i) m[i] = covered[i] && region[i] ? 1 : 0;
  return m;
}

}  // namespace penumbra
