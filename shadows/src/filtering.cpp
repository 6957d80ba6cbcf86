#include "penumbra/shadows/filtering.h"

#include "penumbra/core/parallel.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "penumbra/core/error.h"
#include "penumbra/core/simd.h"
#include "penumbra/shadows/hard.h"
#include "row_kernels.h"

namespace penumbra {

ReceiverLookup lookupReceiver(const ViewSample& s, const LightCentre& light, const RasterView& lv,
                              const DepthBias& bias, bool receiverPlane) {
  ReceiverLookup r;
  const glm::dvec3 p(s.wsPos), n(s.wsGeomNormal);
  const glm::dvec3 toLight = light.toLight(p);
  const double dist = glm::length(toLight);
  const double cosTheta = dist > 0.0 ? glm::dot(n, toLight) / dist : 1.0;
  if (cosTheta <= 0.0) {
    r.kind = ReceiverLookup::Kind::BackFacing;
    return r;
  }
  const glm::dvec3 ls = lv.project(p);
  if (!lv.inDepthRange(p) || !(ls.x >= 0.0 && ls.x < lv.width && ls.y >= 0.0 && ls.y < lv.height)) return r;
  r.kind = ReceiverLookup::Kind::Inside;
  r.sx = ls.x;
  r.sy = ls.y;
  r.z = ls.z;
  r.texelWorld = lv.texelWorldSize(p);
  const double tanTheta = std::min(slopeTangent(s, lv, cosTheta), bias.maxSlope);  // hard.h: the map's ray
  r.bias = r.texelWorld * (bias.constant + bias.slope * tanTheta);
  r.base = r.z - r.bias;
  if (receiverPlane) {
    // Depth of the receiver's tangent plane along the light rays one texel away, in
    // closed form. Perspective: the ray through texel-space s has direction
    // dir(s) = forward + right a(s) + up b(s) (dot(dir, forward) = 1), so the plane
    // n.x = n.p is met at depth k / D(s), k = n.(p - eye), D = n.dir(s); one texel
    // changes D by n.right 2 tanX / W (x) or -n.up 2 tanY / H (y). Orthographic: the
    // rays are parallel and depth changes linearly.
    const double nr = glm::dot(n, lv.basis.right), nu = glm::dot(n, lv.basis.up), nf = glm::dot(n, lv.basis.forward);
    double gx, gy;
    if (lv.kind == ProjectionKind::General) {
      // The plane's depth along the texel rays one texel away, minus at the receiver.
      auto planeDepth = [&](double x, double y) {
        const Ray ray = lv.ray(x, y);
        const double den = glm::dot(n, ray.dir);
        if (!(std::abs(den) > 1e-12 * glm::length(ray.dir))) return std::numeric_limits<double>::infinity();
        return lv.viewDepth(ray.origin + ray.dir * (glm::dot(n, p - ray.origin) / den));
      };
      const double d0 = planeDepth(ls.x, ls.y);
      gx = planeDepth(ls.x + 1.0, ls.y) - d0;
      gy = planeDepth(ls.x, ls.y + 1.0) - d0;
    } else if (lv.kind == ProjectionKind::Perspective) {
      const double a = (2.0 * ls.x / lv.width - 1.0) * lv.tanHalfX, b = (1.0 - 2.0 * ls.y / lv.height) * lv.tanHalfY;
      const double D = nf + nr * a + nu * b, k = glm::dot(n, p - lv.wsEye);
      const double Dx = D + nr * (2.0 * lv.tanHalfX / lv.width), Dy = D - nu * (2.0 * lv.tanHalfY / lv.height);
      gx = (std::abs(Dx) > 1e-12 && std::abs(D) > 1e-12) ? k / Dx - k / D : std::numeric_limits<double>::infinity();
      gy = (std::abs(Dy) > 1e-12 && std::abs(D) > 1e-12) ? k / Dy - k / D : std::numeric_limits<double>::infinity();
    } else {
      gx = std::abs(nf) > 1e-12 ? -nr * (2.0 * lv.halfWidth / lv.width) / nf : std::numeric_limits<double>::infinity();
      gy = std::abs(nf) > 1e-12 ? nu * (2.0 * lv.halfHeight / lv.height) / nf : std::numeric_limits<double>::infinity();
    }
    const double limit = bias.maxSlope * r.texelWorld;
    r.gx = std::isfinite(gx) ? std::clamp(gx, -limit, limit) : 0.0;
    r.gy = std::isfinite(gy) ? std::clamp(gy, -limit, limit) : 0.0;
    r.base += r.gx * (0.5 - r.sx) + r.gy * (0.5 - r.sy);
  }
  return r;
}

DepthRange depthRange(const LightDepthMap& map) {
  // Bands of 64 K texels, reduced in band order (min/max are exact: any order gives
  // the same range).
  constexpr std::size_t kBand = std::size_t{1} << 16;
  const std::size_t n = map.lsDepth.size(), bands = (n + kBand - 1) / kBand;
  std::vector<float> bandLo(bands), bandHi(bands);
  const detail::RowKernels& k = detail::rowKernels(selectSimdPath());
  parallelFor(0, bands, 4, [&](std::size_t b) {
    const std::size_t i0 = b * kBand;
    k.finiteMinMax(map.lsDepth.data() + i0, std::min(kBand, n - i0), bandLo[b], bandHi[b]);
  });
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t b = 0; b < bands; ++b) {
    lo = std::min(lo, static_cast<double>(bandLo[b]));
    hi = std::max(hi, static_cast<double>(bandHi[b]));
  }
  if (!std::isfinite(lo)) return {map.view.nearPlane, map.view.nearPlane * 2.0};
  // The SIMD min/max keep a different one of two equal zeros (+0, -0) than the
  // scalar ones: adding +0 makes either +0, so the range's bits are the same on
  // every path.
  lo += 0.0;
  hi += 0.0;
  // A map holding (nearly) one depth, e.g. a lone floor facing the light, would
  // otherwise normalise by a range of a few float ulps, and the receivers' own
  // rounding (1e-7 relative) would become shadows. Depth differences below 0.1% of
  // the depth are far below any map's resolution, so the range is at least that.
  const double minSpan = std::max(1e-3 * std::max(std::abs(lo), std::abs(hi)), 1e-12);
  if (!(hi - lo >= minSpan)) hi = lo + minSpan;
  return {lo, hi};
}

namespace {

std::vector<float> kernelWeights(int taps, PrefilterKind kind) {
  PENUMBRA_CHECK(taps >= 1 && taps % 2 == 1, "taps=", taps);
  const int r = taps / 2;
  std::vector<float> w(taps);
  double sum = 0.0;
  const double sigma = taps / 4.0;
  for (int i = -r; i <= r; ++i) {
    const double v = kind == PrefilterKind::Box ? 1.0 : std::exp(-(i * i) / (2.0 * sigma * sigma));
    w[i + r] = static_cast<float>(v);
    sum += v;
  }
  for (float& v : w) v = static_cast<float>(v / sum);
  return w;
}

/// The box filter as running sums in double (O(1) per texel), in place on `img`
/// with `tmp` for the horizontal pass. Each column's sum runs from the top of the
/// image, so the result does not depend on how the columns are split.
void prefilterRunning(MapImage& img, int taps, MapImage& tmp) {
  const int r = taps / 2, W = img.width, H = img.height, C = img.channels;
  PENUMBRA_CHECK(C <= 64, "channels ", C);
  tmp.resize(W, H, C);
  auto pass1d = [&](const float* src, float* dst, int count, std::size_t step) {
    double sum[64];
    auto at = [&](int i, int c) {
      return static_cast<double>(src[static_cast<std::size_t>(std::clamp(i, 0, count - 1)) * step + c]);
    };
    for (int c = 0; c < C; ++c) {
      sum[c] = 0.0;
      for (int i = -r; i <= r; ++i) sum[c] += at(i, c);
    }
    for (int i = 0; i < count; ++i) {
      float* out = dst + static_cast<std::size_t>(i) * step;
      for (int c = 0; c < C; ++c) {
        out[c] = static_cast<float>(sum[c] / taps);
        sum[c] += at(i + r + 1, c) - at(i - r, c);
      }
    }
  };
  parallelForRange(0, H, 1, [&](std::size_t rowsLo, std::size_t rowsHi) {
    for (int y = static_cast<int>(rowsLo); y != static_cast<int>(rowsHi); ++y)
      pass1d(img.at(0, y), tmp.at(0, y), W, static_cast<std::size_t>(C));
  });
  // Vertical pass over blocks of columns, walking rows in order so that memory is
  // read row by row (a column-at-a-time walk would miss the cache on every texel).
  constexpr int kBlock = 32;
  parallelForRange(0, static_cast<std::size_t>((W + kBlock - 1) / kBlock), 1, [&](std::size_t bLo, std::size_t bHi) {
    std::vector<double> sum(static_cast<std::size_t>(kBlock) * C);
    for (int b = static_cast<int>(bLo); b != static_cast<int>(bHi); ++b) {
      const int x0 = b * kBlock, x1 = std::min(W, x0 + kBlock), n = (x1 - x0) * C;
      auto row = [&](int y) { return tmp.at(x0, std::clamp(y, 0, H - 1)); };
      std::fill(sum.begin(), sum.begin() + n, 0.0);
      for (int i = -r; i <= r; ++i) {
        const float* src = row(i);
        for (int k = 0; k < n; ++k) sum[k] += src[k];
      }
      for (int y = 0; y < H; ++y) {
        float* out = img.at(x0, y);
        const float* add = row(y + r + 1);
        const float* sub = row(y - r);
        for (int k = 0; k < n; ++k) {
          out[k] = static_cast<float>(sum[k] / taps);
          sum[k] += static_cast<double>(add[k]) - static_cast<double>(sub[k]);
        }
      }
    }
  });
}

/// An image's own rows as a PayloadRows (the input of an in-place prefilter).
class ImageRows final : public PayloadRows {
 public:
  explicit ImageRows(const MapImage& img) : img_(img) {}
  [[nodiscard]] int width() const override { return img_.width; }
  [[nodiscard]] int height() const override { return img_.height; }
  [[nodiscard]] int channels() const override { return img_.channels; }
  void row(int y, float* out, std::span<float>) const override {
    std::copy_n(img_.at(0, y), static_cast<std::size_t>(img_.width) * img_.channels, out);
  }

 private:
  const MapImage& img_;
};

}  // namespace

void prefilterRows(const PayloadRows& src, int taps, PrefilterKind kind, MapImage& out, PrefilterScratch& scratch,
                   bool runningSum) {
  const int W = src.width(), H = src.height(), C = src.channels();
  PENUMBRA_CHECK(W > 0 && H > 0 && C > 0 && taps >= 1 && taps % 2 == 1, "size ", W, " x ", H, " x ", C, ", taps ", taps);
  PENUMBRA_CHECK(&out != &scratch.image, "prefilterRows: out is the scratch image");
  out.resize(W, H, C);
  const std::size_t rowFloats = static_cast<std::size_t>(W) * C;
  scratch.rows.prepare();
  if (taps <= 1 || (kind == PrefilterKind::Box && runningSum && taps > kPrefilterDirectMaxTaps)) {
    parallelForRange(0, H, 4, [&](std::size_t lo, std::size_t hi) {
      std::vector<float>& work = scratch.rows.local();
      work.assign(src.scratchFloats(), 0.0f);
      for (int y = static_cast<int>(lo); y != static_cast<int>(hi); ++y) src.row(y, out.at(0, y), work);
    });
    if (taps > 1) prefilterRunning(out, taps, scratch.image);
    return;
  }
  const std::vector<float> w = kernelWeights(taps, kind);
  const int r = taps / 2;
  const auto rows = detail::rowKernels(selectSimdPath()).weightedRows;
  // Bands of output rows; each needs its source rows and r more on either side
  // (edges clamped), filtered horizontally into a ring of `taps` rows, from which
  // every output row of the band is one vertical sum. The r rows beyond each band
  // edge are made twice; the band height only trades that against parallel slack.
  const int kBand = std::max(64, 4 * taps);  // at most a quarter more rows made
  const std::size_t padded = static_cast<std::size_t>(W + 2 * r) * C;
  parallelForRange(0, static_cast<std::size_t>((H + kBand - 1) / kBand), 1, [&](std::size_t bLo, std::size_t bHi) {
    std::vector<float>& work = scratch.rows.local();
    work.resize(padded + static_cast<std::size_t>(taps) * rowFloats + src.scratchFloats());
    float* pad = work.data();
    float* ring = pad + padded;
    const std::span<float> rowScratch(ring + static_cast<std::size_t>(taps) * rowFloats, src.scratchFloats());
    std::vector<const float*> tapRows(static_cast<std::size_t>(taps));
    for (int b = static_cast<int>(bLo); b != static_cast<int>(bHi); ++b) {
      const int y0 = b * kBand, y1 = std::min(H, y0 + kBand);
      std::fill(rowScratch.begin(), rowScratch.end(), 0.0f);
      for (int s = y0 - r; s < y1 + r; ++s) {
        // Source row s (clamped) into the middle of the padded row, its first and
        // last texel repeated r times on either side, then filtered into the ring.
        float* mid = pad + static_cast<std::size_t>(r) * C;
        src.row(std::clamp(s, 0, H - 1), mid, rowScratch);
        for (int i = 0; i < r; ++i) {
          std::copy_n(mid, C, pad + static_cast<std::size_t>(i) * C);
          std::copy_n(mid + rowFloats - C, C, mid + rowFloats + static_cast<std::size_t>(i) * C);
        }
        for (int k = 0; k < taps; ++k) tapRows[k] = pad + static_cast<std::size_t>(k) * C;
        rows(tapRows.data(), w.data(), taps, ring + static_cast<std::size_t>((s - y0 + r) % taps) * rowFloats, rowFloats);
        const int y = s - r;  // the output row whose window this source row completes
        if (y < y0) continue;
        for (int k = 0; k < taps; ++k) tapRows[k] = ring + static_cast<std::size_t>((y - y0 + k) % taps) * rowFloats;
        rows(tapRows.data(), w.data(), taps, out.at(0, y), rowFloats);
      }
    }
  });
}

void prefilter(MapImage& img, int taps, PrefilterKind kind, PrefilterScratch& scratch, bool runningSum) {
  if (taps <= 1) return;
  if (kind == PrefilterKind::Box && runningSum && taps > kPrefilterDirectMaxTaps) {
    prefilterRunning(img, taps, scratch.image);
    return;
  }
  std::swap(img.data, scratch.image.data);
  scratch.image.resize(img.width, img.height, img.channels);
  prefilterRows(ImageRows(scratch.image), taps, kind, img, scratch, runningSum);
}

void prefilterLogSpace(MapImage& img, int taps, PrefilterKind kind, MapImage& tmp) {
  if (taps <= 1) return;
  PENUMBRA_CHECK(img.channels == 1, "log-space prefilter is single-channel, got ", img.channels);
  const std::vector<float> w = kernelWeights(taps, kind);
  const int r = taps / 2, W = img.width, H = img.height;
  tmp.resize(W, H, 1);
  auto pass = [&](const MapImage& src, MapImage& dst, bool horizontal) {
    parallelForRange(0, H, 1, [&](std::size_t rowsLo, std::size_t rowsHi) {
      for (int y = static_cast<int>(rowsLo); y != static_cast<int>(rowsHi); ++y)
        for (int x = 0; x < W; ++x) {
          auto value = [&](int i) {
            return horizontal ? *src.at(std::clamp(x + i, 0, W - 1), y) : *src.at(x, std::clamp(y + i, 0, H - 1));
          };
          double m = -std::numeric_limits<double>::infinity();
          for (int i = -r; i <= r; ++i) m = std::max(m, static_cast<double>(value(i)));
          double sum = 0.0;
          for (int i = -r; i <= r; ++i) sum += w[i + r] * std::exp(static_cast<double>(value(i)) - m);
          *dst.at(x, y) = static_cast<float>(m + std::log(sum));
        }
    });
  };
  pass(img, tmp, true);
  pass(tmp, img, false);
}

double sampleBilinearLog(const MapImage& img, double sx, double sy) {
  const BilinearTaps t = bilinearTaps(sx, sy);
  const int xa = std::clamp(t.x0, 0, img.width - 1), xb = std::clamp(t.x0 + 1, 0, img.width - 1);
  const int ya = std::clamp(t.y0, 0, img.height - 1), yb = std::clamp(t.y0 + 1, 0, img.height - 1);
  const double l[4] = {*img.at(xa, ya), *img.at(xb, ya), *img.at(xa, yb), *img.at(xb, yb)};
  const double w[4] = {(1 - t.wx) * (1 - t.wy), t.wx * (1 - t.wy), (1 - t.wx) * t.wy, t.wx * t.wy};
  const double m = std::max({l[0], l[1], l[2], l[3]});
  double sum = 0.0;
  for (int k = 0; k < 4; ++k) sum += w[k] * std::exp(l[k] - m);
  return m + std::log(sum);
}

void sampleBilinear(const MapImage& img, double sx, double sy, float* out) {
  const double fx = sx - 0.5, fy = sy - 0.5;
  const int x0 = fastFloor(fx), y0 = fastFloor(fy);
  const float ax = static_cast<float>(fx - x0), ay = static_cast<float>(fy - y0);
  const int xa = std::clamp(x0, 0, img.width - 1), xb = std::clamp(x0 + 1, 0, img.width - 1);
  const int ya = std::clamp(y0, 0, img.height - 1), yb = std::clamp(y0 + 1, 0, img.height - 1);
  const float *p00 = img.at(xa, ya), *p10 = img.at(xb, ya), *p01 = img.at(xa, yb), *p11 = img.at(xb, yb);
  for (int c = 0; c < img.channels; ++c) {
    const float top = p00[c] + (p10[c] - p00[c]) * ax;
    const float bot = p01[c] + (p11[c] - p01[c]) * ax;
    out[c] = top + (bot - top) * ay;
  }
}

void MinMaxPyramid::build(const LightDepthMap& map) {
  levels_.clear();
  levels_.push_back({map.width(), map.height(), map.lsDepth.data(), map.lsDepth.data()});
  // Storage is reused across builds: two vectors (lo, hi) per coarser level.
  std::size_t slot = 0;
  while (levels_.back().width > 1 || levels_.back().height > 1) {
    const Level prev = levels_.back();
    const int w = (prev.width + 1) / 2, h = (prev.height + 1) / 2;
    if (storage_.size() < slot + 2) storage_.resize(slot + 2);
    std::vector<float>& lo = storage_[slot];
    std::vector<float>& hi = storage_[slot + 1];
    slot += 2;
    lo.resize(static_cast<std::size_t>(w) * h);
    hi.resize(lo.size());
    // Each texel is min/max over its 2 x 2 block, edges clamped, taken in the order
    // (x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1) as std::min(l, v) (which keeps l
    // on ties and ignores a NaN v): the order fixes which of +0 and -0 survives. The
    // columns whose block lies inside the row are one branch-free loop the compiler
    // vectorises; an odd row's last texel repeats its last column.
    parallelForRange(0, h, 1, [&](std::size_t rowsLo, std::size_t rowsHi) {
      const int pw = prev.width, full = pw / 2;
      for (int y = static_cast<int>(rowsLo); y != static_cast<int>(rowsHi); ++y) {
        const std::size_t r0 = static_cast<std::size_t>(2 * y) * pw,
                          r1 = static_cast<std::size_t>(std::min(2 * y + 1, prev.height - 1)) * pw;
        const float *lo0 = prev.lo + r0, *lo1 = prev.lo + r1, *hi0 = prev.hi + r0, *hi1 = prev.hi + r1;
        float* __restrict outLo = lo.data() + static_cast<std::size_t>(y) * w;
        float* __restrict outHi = hi.data() + static_cast<std::size_t>(y) * w;
        // Texel x from columns a and b (b = a + 1, or a at the clamped edge).
        auto reduce = [&](int x, int a, int b) {
          constexpr float inf = std::numeric_limits<float>::infinity();
          outLo[x] = std::min(std::min(std::min(std::min(inf, lo0[a]), lo0[b]), lo1[a]), lo1[b]);
          outHi[x] = std::max(std::max(std::max(std::max(-inf, hi0[a]), hi0[b]), hi1[a]), hi1[b]);
        };
        for (int x = 0; x < full; ++x) reduce(x, 2 * x, 2 * x + 1);
        for (int x = full; x < w; ++x) reduce(x, 2 * x, std::min(2 * x + 1, pw - 1));
      }
    });
    levels_.push_back({w, h, lo.data(), hi.data()});
  }
}

void SummedAreaTable::build(const MapImage& img) {
  build(img, [](double v) { return v; });
}

void SummedAreaTable::build(const PayloadRows& src) {
  width_ = src.width();
  height_ = src.height();
  channels_ = src.channels();
  table_.resize(static_cast<std::size_t>(width_ + 1) * (height_ + 1) * channels_);
  std::fill_n(table_.begin(), static_cast<std::size_t>(width_ + 1) * channels_, 0.0);
  const std::size_t rowFloats = static_cast<std::size_t>(width_) * channels_;
  // The row sums of build(image, fn) in the same order, rows in parallel; a source's
  // scratch is zeroed per chunk of rows, which is a band as PayloadRows defines it.
  parallelForRange(0, static_cast<std::size_t>(height_), 16, [&](std::size_t rowsLo, std::size_t rowsHi) {
    std::vector<float> row(rowFloats), scratch(src.scratchFloats(), 0.0f);
    for (int y = static_cast<int>(rowsLo); y != static_cast<int>(rowsHi); ++y) {
      src.row(y, row.data(), scratch);
      sumRow(y, [&](int x, int c) { return static_cast<double>(row[static_cast<std::size_t>(x) * channels_ + c]); });
    }
  });
  columnSums();
}

void SummedAreaTable::columnSums() {
  const int W = width_, H = height_, C = channels_;
  // Column sums row by row (cache-friendly), over blocks of columns.
  parallelForRange(1, W + 1, 64, [&](std::size_t colsLo, std::size_t colsHi) {
    for (int y = 2; y <= H; ++y) {
      double* cur = &cell(static_cast<int>(colsLo), y, 0);
      const double* prev = &cell(static_cast<int>(colsLo), y - 1, 0);
      const int n = (static_cast<int>(colsHi) - static_cast<int>(colsLo)) * C;
      for (int k = 0; k < n; ++k) cur[k] += prev[k];
    }
  });
}

void SummedAreaTable::integral(double x, double y, double* out) const {
  x = std::clamp(x, 0.0, static_cast<double>(width_));
  y = std::clamp(y, 0.0, static_cast<double>(height_));
  const int x0 = std::min(static_cast<int>(x), width_ - 1), y0 = std::min(static_cast<int>(y), height_ - 1);
  const double fx = x - x0, fy = y - y0;
  for (int c = 0; c < channels_; ++c) {
    const double a = tableAt(x0, y0, c), b = tableAt(x0 + 1, y0, c);
    const double d = tableAt(x0, y0 + 1, c), e = tableAt(x0 + 1, y0 + 1, c);
    out[c] = (a + (b - a) * fx) + ((d + (e - d) * fx) - (a + (b - a) * fx)) * fy;
  }
}

void SummedAreaTable::boxMean(double x0, double y0, double x1, double y1, double* out) const {
  x0 = std::clamp(x0, 0.0, static_cast<double>(width_));
  x1 = std::clamp(x1, 0.0, static_cast<double>(width_));
  y0 = std::clamp(y0, 0.0, static_cast<double>(height_));
  y1 = std::clamp(y1, 0.0, static_cast<double>(height_));
  const double area = (x1 - x0) * (y1 - y0);
  double s11[32], s01[32], s10[32], s00[32];  // up to 32 channels (CSM's 2 x 16 terms)
  PENUMBRA_CHECK(channels_ <= 32, "channels ", channels_);
  integral(x1, y1, s11);
  integral(x0, y1, s01);
  integral(x1, y0, s10);
  integral(x0, y0, s00);
  for (int c = 0; c < channels_; ++c) out[c] = area > 0.0 ? ((s11[c] - s01[c]) - (s10[c] - s00[c])) / area : 0.0;
}

namespace {

using Fixed = ExactSummedAreaTable::Fixed;

void addTo(Fixed& a, const Fixed& b) {
  std::uint64_t carry = 0;
  for (int k = 0; k < 3; ++k) {
    const std::uint64_t s = a.w[k] + b.w[k];
    const std::uint64_t c1 = s < a.w[k];
    const std::uint64_t t = s + carry;
    carry = c1 | (t < s);
    a.w[k] = t;
  }
}

Fixed minus(const Fixed& a, const Fixed& b) {
  Fixed r;
  std::uint64_t borrow = 0;
  for (int k = 0; k < 3; ++k) {
    const std::uint64_t d = a.w[k] - b.w[k];
    const std::uint64_t b1 = a.w[k] < b.w[k];
    const std::uint64_t e = d - borrow;
    borrow = b1 | (d < borrow);
    r.w[k] = e;
  }
  return r;
}

/// Sum of the integer box [x0, x1) x [y0, y1), exact until the final conversion to double.
template <typename At>
double rectSum(const At& at, int x0, int y0, int x1, int y1) {
  if (x1 <= x0 || y1 <= y0) return 0.0;
  Fixed s = at(x1, y1);
  addTo(s, at(x0, y0));
  return ExactSummedAreaTable::toDouble(minus(minus(s, at(x0, y1)), at(x1, y0)));
}

}  // namespace

ExactSummedAreaTable::Fixed ExactSummedAreaTable::toFixed(double v) {
  PENUMBRA_CHECK(v >= 0.0 && v <= 1.0, "exact summed-area table value ", v, " outside [0, 1]");
  Fixed f;
  if (v == 0.0) return f;
  int e = 0;
  const double m = std::frexp(v, &e);  // v = m 2^e, m in [0.5, 1)
  const auto mant = static_cast<std::uint64_t>(std::ldexp(m, 53));  // exact: 53 bits
  const int shift = e - 53 + 160;  // v 2^160 = mant 2^shift
  if (shift >= 0) {
    const int word = shift / 64, bit = shift % 64;
    f.w[word] |= mant << bit;
    if (bit > 0 && word + 1 < 3) f.w[word + 1] |= mant >> (64 - bit);
  } else if (-shift <= 53) {
    f.w[0] = (mant + (std::uint64_t(1) << (-shift - 1))) >> -shift;  // round half up
  }
  return f;
}

double ExactSummedAreaTable::toDouble(const Fixed& f) {
  // Exact words scaled down by 2^160; each step rounds once (the same way on every
  // machine: IEEE doubles, no contraction).
  const double hi = static_cast<double>(f.w[2]), mid = static_cast<double>(f.w[1]), lo = static_cast<double>(f.w[0]);
  return std::ldexp(hi, 128 - 160) + std::ldexp(mid, 64 - 160) + std::ldexp(lo, -160);
}

void ExactSummedAreaTable::prefixSums() {
  const int W = width_, H = height_;
  parallelForRange(1, H + 1, 1, [&](std::size_t rowsLo, std::size_t rowsHi) {
    for (int y = static_cast<int>(rowsLo); y != static_cast<int>(rowsHi); ++y)
      for (int x = 2; x <= W; ++x) addTo(at(x, y), at(x - 1, y));
  });
  parallelForRange(1, W + 1, 64, [&](std::size_t colsLo, std::size_t colsHi) {
    for (int y = 2; y <= H; ++y)
      for (int x = static_cast<int>(colsLo); x != static_cast<int>(colsHi); ++x) addTo(at(x, y), at(x, y - 1));
  });
}

double ExactSummedAreaTable::boxMean(double x0, double y0, double x1, double y1) const {
  x0 = std::clamp(x0, 0.0, static_cast<double>(width_));
  x1 = std::clamp(x1, 0.0, static_cast<double>(width_));
  y0 = std::clamp(y0, 0.0, static_cast<double>(height_));
  y1 = std::clamp(y1, 0.0, static_cast<double>(height_));
  const double area = (x1 - x0) * (y1 - y0);
  if (!(area > 0.0)) return 0.0;
  // The integral of the piecewise-constant image over [x0, x1] is, along one axis,
  //   (1 - f1) S[a, b) + f1 S[a, b + 1) - f0 S[a, a + 1)
  // with a = floor(x0), f0 = x0 - a, b = floor(x1), f1 = x1 - b (what bilinear
  // interpolation of the table gives), and S exact integer-box sums; in 2-D the
  // product of the two axes' three terms. No term is a difference of large sums.
  auto split = [](double v, int n, int& i, double& f) {
    i = std::min(static_cast<int>(v), n - 1);
    f = v - i;
  };
  int a, b, c, d;
  double fa, fb, fc, fd;
  split(x0, width_, a, fa);
  split(x1, width_, b, fb);
  split(y0, height_, c, fc);
  split(y1, height_, d, fd);
  const int xs[3][2] = {{a, b}, {a, b + 1}, {a, a + 1}};
  const double wx[3] = {1.0 - fb, fb, -fa};
  const int ys[3][2] = {{c, d}, {c, d + 1}, {c, c + 1}};
  const double wy[3] = {1.0 - fd, fd, -fc};
  auto get = [&](int x, int y) -> const Fixed& { return at(x, y); };
  double sum = 0.0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (wx[i] != 0.0 && wy[j] != 0.0) sum += wx[i] * wy[j] * rectSum(get, xs[i][0], ys[j][0], xs[i][1], ys[j][1]);
  return std::max(sum, 0.0) / area;
}

}  // namespace penumbra
