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
constexpr int kHistogramBins = 10000;

OIIO::ImageSpec floatSpec(int w, int h) { return OIIO::ImageSpec(w, h, 1, OIIO::TypeDesc::FLOAT); }

/// Wraps caller memory without copying (read-only use).
OIIO::ImageBuf wrap(std::span<const float> data, int w, int h) {
  PENUMBRA_CHECK(data.size() == static_cast<std::size_t>(w) * h, "buffer ", data.size(), " for ", w, "x", h);
  return OIIO::ImageBuf(floatSpec(w, h), const_cast<float*>(data.data()));
}

OIIO::ImageBuf maskImage(const std::vector<float>& m, int w, int h) {
  OIIO::ImageBuf b(floatSpec(w, h));
  b.set_pixels(b.roi(), OIIO::TypeDesc::FLOAT, m.data());
  return b;
}

/// Statistics of `maskedDiff` (zero outside the region) over `n` region pixels.
ErrorStats regionStats(const OIIO::ImageBuf& maskedDiff, const OIIO::ImageBuf& zero, std::uint64_t n) {
  ErrorStats s;
  s.pixels = n;
  if (n == 0) return s;
  const double total = static_cast<double>(maskedDiff.spec().image_pixels());
  const auto c = IBA::compare(maskedDiff, zero, 0.0f, 0.0f, OIIO::ROI::All(), kThreads);
  s.mae = c.meanerror * total / n;
  s.rmse = std::sqrt(c.rms_error * c.rms_error * total / n);
  s.maxAbs = c.maxerror;
  const OIIO::ImageBuf a = IBA::abs(maskedDiff, {}, kThreads);
  std::vector<OIIO::imagesize_t> hist = IBA::histogram(a, 0, kHistogramBins, 0.0f, 1.0f, false, {}, kThreads);
  hist[0] -= static_cast<OIIO::imagesize_t>(total) - n;  // the zeros outside the region
  const double target = 0.99 * n;
  double acc = 0.0;
  for (int b = 0; b < kHistogramBins; ++b) {
    acc += static_cast<double>(hist[b]);
    if (acc >= target) {
      s.p99Abs = std::min(s.maxAbs, (b + 1.0) / kHistogramBins);
      break;
    }
  }
  return s;
}

/// Fraction of region pixels where the masked value exceeds `threshold`.
double fractionAbove(const OIIO::ImageBuf& masked, const OIIO::ImageBuf& zero, float threshold, std::uint64_t n) {
  if (n == 0) return 0.0;
  const OIIO::ImageBuf positive = IBA::clamp(masked, 0.0f, 1.0f, false, {}, kThreads);
  const auto c = IBA::compare(positive, zero, threshold, threshold, OIIO::ROI::All(), kThreads);
  return static_cast<double>(c.nfail) / n;
}

}  // namespace

VisibilityMetrics computeMetrics(std::span<const float> v, std::span<const float> ref,
                                 std::span<const std::uint8_t> covered, int w, int h, const MetricThresholds& t) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  PENUMBRA_CHECK(covered.size() == n, "covered ", covered.size(), " for ", w, "x", h);
  const OIIO::ImageBuf V = wrap(v, w, h), R = wrap(ref, w, h);
  OIIO::ImageBuf zero(floatSpec(w, h));
  IBA::zero(zero);
  const OIIO::ImageBuf diff = IBA::sub(V, R, {}, kThreads);

  // Region masks (1 inside, 0 outside), classified by the reference value.
  std::vector<float> mAll(n), mUmbra(n), mLit(n), mPen(n);
  std::uint64_t nAll = 0, nUmbra = 0, nLit = 0, nPen = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!covered[i]) continue;
    mAll[i] = 1.0f;
    ++nAll;
    if (ref[i] <= t.umbra) {
      mUmbra[i] = 1.0f;
      ++nUmbra;
    } else if (ref[i] >= t.lit) {
      mLit[i] = 1.0f;
      ++nLit;
    } else {
      mPen[i] = 1.0f;
      ++nPen;
    }
  }
  VisibilityMetrics m;
  m.covered = nAll;
  const OIIO::ImageBuf dAll = IBA::mul(diff, maskImage(mAll, w, h), {}, kThreads);
  m.all = regionStats(dAll, zero, nAll);
  m.umbra = regionStats(IBA::mul(diff, maskImage(mUmbra, w, h), {}, kThreads), zero, nUmbra);
  m.lit = regionStats(IBA::mul(diff, maskImage(mLit, w, h), {}, kThreads), zero, nLit);
  m.penumbra = regionStats(IBA::mul(diff, maskImage(mPen, w, h), {}, kThreads), zero, nPen);
  m.lightLeak = fractionAbove(dAll, zero, t.leak, nAll);
  m.overDarkening = fractionAbove(IBA::mul(dAll, -1.0f, {}, kThreads), zero, t.overDarkening, nAll);
  return m;
}

double temporalInstability(std::span<const float> v, std::span<const float> vPrev, std::span<const float> ref,
                           std::span<const float> refPrev, std::span<const std::uint8_t> covered,
                           std::span<const std::uint8_t> coveredPrev, int w, int h) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  std::vector<float> mask(n);
  std::uint64_t both = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (covered[i] && coveredPrev[i]) {
      mask[i] = 1.0f;
      ++both;
    }
  if (both == 0) return 0.0;
  const OIIO::ImageBuf dv = IBA::sub(wrap(v, w, h), wrap(vPrev, w, h), {}, kThreads);
  const OIIO::ImageBuf dr = IBA::sub(wrap(ref, w, h), wrap(refPrev, w, h), {}, kThreads);
  const OIIO::ImageBuf d = IBA::mul(IBA::sub(dv, dr, {}, kThreads), maskImage(mask, w, h), {}, kThreads);
  OIIO::ImageBuf zero(floatSpec(w, h));
  IBA::zero(zero);
  const auto c = IBA::compare(d, zero, 0.0f, 0.0f, OIIO::ROI::All(), kThreads);
  return c.meanerror * static_cast<double>(n) / both;
}

ErrorStats regionErrorStats(std::span<const float> v, std::span<const float> ref, std::span<const std::uint8_t> region,
                            int w, int h) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  PENUMBRA_CHECK(region.size() == n, "region ", region.size(), " for ", w, "x", h);
  std::vector<float> mask(n);
  std::uint64_t count = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (region[i]) {
      mask[i] = 1.0f;
      ++count;
    }
  OIIO::ImageBuf zero(floatSpec(w, h));
  IBA::zero(zero);
  const OIIO::ImageBuf diff = IBA::sub(wrap(v, w, h), wrap(ref, w, h), {}, kThreads);
  return regionStats(IBA::mul(diff, maskImage(mask, w, h), {}, kThreads), zero, count);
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
