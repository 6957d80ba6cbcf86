#include "penumbra/shadows/pcf.h"
#include "penumbra/shadows/registry.h"

#include <cmath>
#include <map>
#include <mutex>
#include <numbers>

#include "penumbra/core/error.h"
#include "penumbra/core/random.h"

namespace penumbra {

namespace {

/// Lit fraction of one tap at texel-space point (qx, qy).
inline double tapLit(const LightDepthMap& map, const ReceiverLookup& r, double qx, double qy, bool bilinear) {
  const int W = map.width(), H = map.height();
  const float* depth = map.lsDepth.data();
  auto litAt = [&](int tx, int ty) -> double {
    if (tx < 0 || ty < 0 || tx >= W || ty >= H) return 1.0;  // no information outside the map
    return depth[static_cast<std::size_t>(ty) * W + tx] >= r.compareDepth(tx, ty) ? 1.0 : 0.0;
  };
  if (!bilinear) return litAt(fastFloor(qx), fastFloor(qy));
  const BilinearTaps t = bilinearTaps(qx, qy);
  const double a = litAt(t.x0, t.y0), b = litAt(t.x0 + 1, t.y0), c = litAt(t.x0, t.y0 + 1), d = litAt(t.x0 + 1, t.y0 + 1);
  return (a * (1 - t.wx) + b * t.wx) * (1 - t.wy) + (c * (1 - t.wx) + d * t.wx) * t.wy;
}

}  // namespace

const std::vector<glm::dvec2>& poissonDisk(int n) {
  static std::mutex m;
  static std::map<int, std::vector<glm::dvec2>> cache;
  std::lock_guard lock(m);
  auto& pts = cache[n];
  if (!pts.empty()) return pts;
  // Mitchell's best-candidate algorithm with counter-based random numbers: each new
  // point is the farthest of 16 * k candidates from the points placed so far.
  for (int i = 0; i < n; ++i) {
    glm::dvec2 best(0.0);
    double bestDist = -1.0;
    const int candidates = 16 * (i + 1);
    for (int c = 0; c < candidates; ++c) {
      const double u = randomFloat(0x9e3779b9ull, static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(i),
                                   static_cast<std::uint64_t>(c), 0);
      const double v = randomFloat(0x9e3779b9ull, static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(i),
                                   static_cast<std::uint64_t>(c), 1);
      const double rad = std::sqrt(u), phi = 2.0 * std::numbers::pi * v;
      const glm::dvec2 p(rad * std::cos(phi), rad * std::sin(phi));
      double d = 1e9;
      for (const auto& q : pts) d = std::min(d, glm::length(p - q));
      if (d > bestDist) {
        bestDist = d;
        best = p;
      }
    }
    pts.push_back(best);
  }
  return pts;
}

int pcfEarlyOut(const LightDepthMap& map, const ReceiverLookup& r, double width, const MinMaxPyramid& pyramid) {
  // Every texel any tap can read: taps lie within width/2 of the receiver, and a
  // bilinear tap reads up to one texel further.
  const int x0 = fastFloor(r.sx - 0.5 * width - 0.5), x1 = fastFloor(r.sx + 0.5 * width + 0.5);
  const int y0 = fastFloor(r.sy - 0.5 * width - 0.5), y1 = fastFloor(r.sy + 0.5 * width + 0.5);
  const int W = map.width(), H = map.height();
  const int cx0 = std::max(x0, 0), cy0 = std::max(y0, 0), cx1 = std::min(x1, W - 1), cy1 = std::min(y1, H - 1);
  if (cx0 > cx1 || cy0 > cy1) return 1;  // entirely outside the map: every tap is lit
  float lo, hi;
  pyramid.query(cx0, cy0, cx1, cy1, lo, hi);
  if (lo >= r.maxCompare(cx0, cy0, cx1, cy1)) return 1;
  const bool inside = x0 >= 0 && y0 >= 0 && x1 < W && y1 < H;
  if (inside && hi < r.minCompare(x0, y0, x1, y1)) return 0;
  return -1;
}

double pcfFilter(const LightDepthMap& map, const ReceiverLookup& r, double width, const PcfKernel& k, double rotation,
                 const MinMaxPyramid* pyramid) {
  if (pyramid && pcfUsesPyramid(k)) {
    // Callers build the pyramid exactly when pcfUsesPyramid says so; one passed but
    // never built is their bug, not a reason to fall back to the taps silently.
    PENUMBRA_CHECK(!pyramid->empty(), "pcfFilter: ", k.taps, " taps per side and a pyramid that was never built");
    const int e = pcfEarlyOut(map, r, width, *pyramid);
    if (e >= 0) return e;
  }
  const int n = std::max(k.taps, 1);
  if (k.sampling == PcfSampling::Grid) {
    const double cell = width / n;
    auto offset = [&](int i) { return (i + 0.5) * cell - 0.5 * width; };
    const int W = map.width(), H = map.height();
    // Fast path: the whole kernel inside the map, no early-out ring. Per-column and
    // per-row terms are computed once; each tap is then 4 loads and 4 compares.
    const int fx0 = fastFloor(r.sx - 0.5 * width - 0.5), fx1 = fastFloor(r.sx + 0.5 * width + 0.5);
    const int fy0 = fastFloor(r.sy - 0.5 * width - 0.5), fy1 = fastFloor(r.sy + 0.5 * width + 0.5);
    if (!k.earlyOut && n <= 64 && fx0 >= 0 && fy0 >= 0 && fx1 + 1 < W && fy1 + 1 < H) {
      int tx[64], ty[64];
      double wx[64], wy[64], cx0[64], cx1[64];
      for (int i = 0; i < n; ++i) {
        if (k.bilinear) {
          const BilinearTaps bx = bilinearTaps(r.sx + offset(i), 0.5), by = bilinearTaps(0.5, r.sy + offset(i));
          tx[i] = bx.x0;
          wx[i] = bx.wx;
          ty[i] = by.y0;
          wy[i] = by.wy;
        } else {
          tx[i] = fastFloor(r.sx + offset(i));
          ty[i] = fastFloor(r.sy + offset(i));
          wx[i] = wy[i] = 0.0;
        }
        cx0[i] = r.gx * tx[i];
        cx1[i] = r.gx * (tx[i] + 1);
      }
      const float* depth = map.lsDepth.data();
      double sum = 0.0;
      for (int j = 0; j < n; ++j) {
        const double row0 = r.base + r.gy * ty[j], row1 = r.base + r.gy * (ty[j] + 1);
        const float* d0 = depth + static_cast<std::size_t>(ty[j]) * W;
        const float* d1 = d0 + W;
        for (int i = 0; i < n; ++i) {
          const int x = tx[i];
          if (!k.bilinear) {
            sum += d0[x] >= row0 + cx0[i] ? 1.0 : 0.0;
            continue;
          }
          const double a = d0[x] >= row0 + cx0[i] ? 1.0 : 0.0, b = d0[x + 1] >= row0 + cx1[i] ? 1.0 : 0.0;
          const double c = d1[x] >= row1 + cx0[i] ? 1.0 : 0.0, d = d1[x + 1] >= row1 + cx1[i] ? 1.0 : 0.0;
          sum += (a * (1 - wx[i]) + b * wx[i]) * (1 - wy[j]) + (c * (1 - wx[i]) + d * wx[i]) * wy[j];
        }
      }
      return sum / (n * n);
    }
    double sum = 0.0;
    int count = 0;
    if (k.earlyOut && n >= 3) {
      // Outer ring first.
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          if (i != 0 && j != 0 && i != n - 1 && j != n - 1) continue;
          sum += tapLit(map, r, r.sx + offset(i), r.sy + offset(j), k.bilinear);
          ++count;
        }
      if (sum == 0.0 || sum == count) return sum / count;
      for (int j = 1; j < n - 1; ++j)
        for (int i = 1; i < n - 1; ++i) sum += tapLit(map, r, r.sx + offset(i), r.sy + offset(j), k.bilinear);
      return sum / (n * n);
    }
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) sum += tapLit(map, r, r.sx + offset(i), r.sy + offset(j), k.bilinear);
    return sum / (n * n);
  }
  const std::vector<glm::dvec2>& disk = poissonDisk(n * n);
  const double c = std::cos(rotation), s = std::sin(rotation), radius = 0.5 * width;
  double sum = 0.0;
  const int total = static_cast<int>(disk.size());
  const int ring = k.earlyOut ? std::max(1, total / 3) : total;
  for (int i = 0; i < total; ++i) {
    const glm::dvec2 p = disk[i];
    sum += tapLit(map, r, r.sx + radius * (c * p.x - s * p.y), r.sy + radius * (s * p.x + c * p.y), k.bilinear);
    if (i + 1 == ring && ring < total && (sum == 0.0 || sum == ring)) return sum / ring;
  }
  return sum / total;
}

std::vector<ParamSpec> pcfCommonParams() {
  return {
      {"bias", ParamType::Float, "0.5", "texels", "constant depth bias, in texel footprints at the receiver", {}, 0.0, 1e4},
      {"slope_bias", ParamType::Float, "1", "texels", "slope-scaled bias: texel footprints per unit tan(theta)", {}, 0.0, 1e4},
      {"max_slope", ParamType::Float, "10", "", "clamp on tan(theta), and on the receiver-plane slope, in texels per texel",
       {}, 0.0, 1e6},
      {"receiver_plane", ParamType::Bool, "true", "", "compare each texel against the receiver's tangent plane at that "
                                                      "texel (Isidoro 2006) instead of one depth", {}},
      {"bilinear", ParamType::Bool, "true", "", "weight the four texels around each tap bilinearly", {}},
      {"sampling", ParamType::Choice, "grid", "", "tap pattern: regular grid, or a per-pixel rotated Poisson disk",
       {"grid", "poisson"}},
      {"early_out", ParamType::Bool, "false", "", "stop after the outer ring of taps when it agrees (heuristic)", {}},
  };
}

DepthBias depthBiasFrom(const ParamSet& ps) {
  DepthBias b;
  b.constant = ps.getFloat("bias");
  b.slope = ps.getFloat("slope_bias");
  b.maxSlope = ps.getFloat("max_slope");
  return b;
}

namespace {

class Pcf final : public ShadowAlgorithm {
 public:
  Pcf(const PcfKernel& k, double spacing, const DepthBias& b, bool receiverPlane)
      : k_(k), spacing_(spacing), bias_(b), receiverPlane_(receiverPlane) {}
  [[nodiscard]] AlgorithmMemory estimateMemory(const MemoryEstimateContext& ctx) const override {
    return {ctx.allMaps(), false, 0, pcfUsesPyramid(k_) ? 3 * ctx.largestMap() : 0};  // the min-max pyramid
  }
  void buildMaps(const ShadowInputs& in) override {
    if (pcfUsesPyramid(k_)) pyramid_.build(in.map());
  }
  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const double width = k_.taps * spacing_;
    forEachReceiver(in, vis, bias_, receiverPlane_, [&](const ReceiverLookup& r, std::size_t pixel) {
      const double rot = k_.sampling == PcfSampling::Poisson
                             ? 2.0 * std::numbers::pi * randomFloat(in.seed, pixel, in.lightIndex, 0, 0)
                             : 0.0;
      return pcfFilter(in.map(), r, width, k_, rot, &pyramid_);
    });
  }

 private:
  MinMaxPyramid pyramid_;
  PcfKernel k_;
  double spacing_;
  DepthBias bias_;
  bool receiverPlane_;
};

}  // namespace

AlgorithmInfo pcfAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "pcf";
  info.summary = "percentage-closer filtering: grid or Poisson taps, bilinear, receiver-plane depth";
  info.reference = "W. T. Reeves, D. H. Salesin, R. L. Cook, Rendering antialiased shadows with depth maps, SIGGRAPH 1987";
  info.params = {
      {"taps", ParamType::Int, "5", "taps", "kernel taps per side (3, 5, 7, ... as in the mobile study); Poisson uses taps^2",
       {}, 1, 63},
      {"spacing", ParamType::Float, "1", "texels", "distance between neighbouring grid taps (kernel width = taps x spacing)",
       {}, 0.01, 1e3},
  };
  for (auto& p : pcfCommonParams()) info.params.push_back(p);
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    PcfKernel k;
    k.taps = ps.getInt("taps");
    k.sampling = ps.getChoice("sampling") == "poisson" ? PcfSampling::Poisson : PcfSampling::Grid;
    k.bilinear = ps.getBool("bilinear");
    k.earlyOut = ps.getBool("early_out");
    return std::make_unique<Pcf>(k, ps.getFloat("spacing"), depthBiasFrom(ps), ps.getBool("receiver_plane"));
  };
  return info;
}

}  // namespace penumbra
