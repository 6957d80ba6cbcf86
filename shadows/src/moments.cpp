#include "penumbra/shadows/moments.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <numbers>

#include "penumbra/scenes/error.h"

namespace penumbra {

namespace {

float normalizedDepth(const LightDepthMap& map, const DepthRange& range, int x, int y) {
  const float d = map.depthAt(x, y);
  return std::isfinite(d) ? static_cast<float>(std::clamp(range.normalize(d), 0.0, 1.0)) : 1.0f;
}

PrefilterKind prefilterFrom(const ParamSet& ps) {
  return ps.getChoice("filter") == "gaussian" ? PrefilterKind::Gaussian : PrefilterKind::Box;
}

int oddTaps(const ParamSet& ps, const char* key) {
  const int t = ps.getInt(key);
  if (t % 2 == 0) inputError("--param ", key, "=", t, ": the kernel must have an odd number of taps");
  return t;
}

std::vector<ParamSpec> filterParams() {
  return {
      {"kernel", ParamType::Int, "5", "texels", "prefilter width (odd): 1 = unfiltered, 3, 5, 7 as in the mobile study",
       {}, 1, 255},
      {"filter", ParamType::Choice, "box", "", "prefilter shape (Gaussian: sigma = kernel / 4)", {"box", "gaussian"}},
  };
}

}  // namespace

void buildMomentImage(const LightDepthMap& map, const DepthRange& range, bool derivativeBias, MapImage& out) {
  const int W = map.width(), H = map.height();
  out.resize(W, H, 2);
  // First moments everywhere, then second moments (which may need neighbours).
  tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y != rows.end(); ++y)
      for (int x = 0; x < W; ++x) out.at(x, y)[0] = normalizedDepth(map, range, x, y);
  });
  tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y != rows.end(); ++y)
      for (int x = 0; x < W; ++x) {
        float* o = out.at(x, y);
        const float z = o[0];
        float m2 = z * z;
        if (derivativeBias) {
          auto oneSided = [&](int dx, int dy) {
            const float a = z - out.at(std::clamp(x - dx, 0, W - 1), std::clamp(y - dy, 0, H - 1))[0];
            const float b = out.at(std::clamp(x + dx, 0, W - 1), std::clamp(y + dy, 0, H - 1))[0] - z;
            return std::abs(a) < std::abs(b) ? a : b;
          };
          const float ddx = oneSided(1, 0), ddy = oneSided(0, 1);
          m2 += 0.25f * (ddx * ddx + ddy * ddy);
        }
        o[1] = m2;
      }
  });
}

void buildExpLogImage(const LightDepthMap& map, const DepthRange& range, double c, MapImage& out) {
  const int W = map.width(), H = map.height();
  out.resize(W, H, 1);
  tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y != rows.end(); ++y)
      for (int x = 0; x < W; ++x) *out.at(x, y) = static_cast<float>(c * (normalizedDepth(map, range, x, y) - 1.0));
  });
}

double chebyshevVisibility(double z, double m1, double m2, double minVariance, double bleed) {
  if (z <= m1) return 1.0;
  const double var = std::max(m2 - m1 * m1, minVariance);
  const double d = z - m1;
  double p = var / (var + d * d);
  if (bleed > 0.0) p = std::clamp((p - bleed) / (1.0 - bleed), 0.0, 1.0);
  return p;
}

double esmVisibility(double z, double logMean, double c, bool studyClamp) {
  // logMean = log(mean of exp(c (z_i - 1))); V = exp(c (mu - z)) = exp(logMean - c (z - 1)).
  double v = std::min(1.0, std::exp(logMean - c * (z - 1.0)));
  if (studyClamp) v = 2.0 * std::clamp(v, 0.5, 1.0) - 1.0;
  return v;
}

namespace {

/// Common shape of the three: build a payload per light, then look it up.
class MomentAlgorithm : public ShadowAlgorithm {
 public:
  MomentAlgorithm(int kernel, PrefilterKind filter, bool sat) : kernel_(kernel), filter_(filter), sat_(sat) {}

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    forEachReceiver(in, vis, DepthBias{0.0, 0.0, 10.0}, false, [&](const ReceiverLookup& r, std::size_t) {
      return visibility(std::clamp(range_.normalize(r.z), 0.0, 1.0), r);
    });
  }

 protected:
  virtual double visibility(double zNorm, const ReceiverLookup& r) const = 0;
  /// Box mean over the kernel from the SAT (kernel texels wide, centred on the receiver).
  void satMean(const ReceiverLookup& r, double* out) const {
    const double h = 0.5 * kernel_;
    sat_table_.boxMean(r.sx - h, r.sy - h, r.sx + h, r.sy + h, out);
  }
  int kernel_;
  PrefilterKind filter_;
  bool sat_;
  DepthRange range_;
  MapImage image_, scratch_;  // kept across frames: rebuilding does not allocate
  SummedAreaTable sat_table_;
};

class Vsm final : public MomentAlgorithm {
 public:
  Vsm(int kernel, PrefilterKind f, bool sat, double minVar, double bleed, bool deriv)
      : MomentAlgorithm(kernel, f, sat), minVar_(minVar), bleed_(bleed), deriv_(deriv) {}
  void buildMaps(const ShadowInputs& in) override {
    range_ = depthRange(in.map);
    buildMomentImage(in.map, range_, deriv_, image_);
    if (sat_) sat_table_.build(image_);
    else prefilter(image_, kernel_, filter_, scratch_);
  }

 protected:
  double visibility(double z, const ReceiverLookup& r) const override {
    double m[2];
    if (sat_) {
      satMean(r, m);
    } else {
      float f[2];
      sampleBilinear(image_, r.sx, r.sy, f);
      m[0] = f[0];
      m[1] = f[1];
    }
    return chebyshevVisibility(z, m[0], m[1], minVar_, bleed_);
  }

 private:
  double minVar_, bleed_;
  bool deriv_;
};

class Esm final : public MomentAlgorithm {
 public:
  Esm(int kernel, PrefilterKind f, bool sat, double c, bool study) : MomentAlgorithm(kernel, f, sat), c_(c), study_(study) {}
  void buildMaps(const ShadowInputs& in) override {
    range_ = depthRange(in.map);
    buildExpLogImage(in.map, range_, c_, image_);
    if (sat_) {
      // exp(c (z - 1)) lies in (0, 1]: no overflow, and doubles keep its sums exact.
      sat_table_.build(image_, [](double l) { return std::exp(l); });
    } else if (linear()) {
      // exp(c (z - 1)) in (0, 1] stays a normal float for c <= kLinearMaxExponent, so
      // it can be filtered linearly (cheaper than log space, same result up to rounding).
      for (float& v : image_.data) v = std::exp(v);
      prefilter(image_, kernel_, filter_, scratch_);
    } else {
      prefilterLogSpace(image_, kernel_, filter_, scratch_);
    }
  }

 protected:
  double visibility(double z, const ReceiverLookup& r) const override {
    double logMean;
    if (sat_) {
      double m;
      satMean(r, &m);
      logMean = m > 0.0 ? std::log(m) : -1e30;
    } else if (linear()) {
      float m;
      sampleBilinear(image_, r.sx, r.sy, &m);
      logMean = m > 0.0f ? std::log(static_cast<double>(m)) : -1e30;
    } else {
      logMean = sampleBilinearLog(image_, r.sx, r.sy);
    }
    return esmVisibility(z, logMean, c_, study_);
  }

 private:
  static constexpr double kLinearMaxExponent = 80.0;  // exp(-80) = 1.8e-35 > FLT_MIN
  [[nodiscard]] bool linear() const { return c_ <= kLinearMaxExponent; }
  double c_;
  bool study_;
};

class Csm final : public MomentAlgorithm {
 public:
  Csm(int kernel, PrefilterKind f, int terms, double alpha, double offset, double scale)
      : MomentAlgorithm(kernel, f, false), terms_(terms), alpha_(alpha), offset_(offset), scale_(scale) {}
  void buildMaps(const ShadowInputs& in) override {
    range_ = depthRange(in.map);
    const int W = in.map.width(), H = in.map.height(), M = terms_;
    image_.resize(W, H, 2 * M);
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rows) {
      for (int y = rows.begin(); y != rows.end(); ++y)
        for (int x = 0; x < W; ++x) {
          const double d = toCsmDepth(normalizedDepth(in.map, range_, x, y));
          float* o = image_.at(x, y);
          // cos and sin of (2k - 1) pi d by angle addition: one sincos per texel, then a
          // rotation by 2 pi d per term (in double; the error after 16 terms is ~1e-15).
          const double c1 = std::cos(std::numbers::pi * d), s1 = std::sin(std::numbers::pi * d);
          const double c2 = c1 * c1 - s1 * s1, s2 = 2.0 * s1 * c1;
          double ck = c1, sk = s1;
          for (int k = 1; k <= M; ++k) {
            o[2 * (k - 1)] = static_cast<float>(ck);
            o[2 * (k - 1) + 1] = static_cast<float>(sk);
            const double nc = ck * c2 - sk * s2, ns = sk * c2 + ck * s2;
            ck = nc;
            sk = ns;
          }
        }
    });
    prefilter(image_, kernel_, filter_, scratch_);
  }

 protected:
  double visibility(double z, const ReceiverLookup& r) const override {
    float basis[32];
    sampleBilinear(image_, r.sx, r.sy, basis);
    const double zr = toCsmDepth(z) - offset_;  // in [0, 1 - offset]: d - zr never leaves [-1, 1]
    double v = 0.5;
    for (int k = 1; k <= terms_; ++k) {
      const double ck = std::numbers::pi * (2 * k - 1);
      const double damp = std::exp(-alpha_ * (static_cast<double>(k) / terms_) * (static_cast<double>(k) / terms_));
      // sin(c_k (d - z)) = sin(c_k d) cos(c_k z) - cos(c_k d) sin(c_k z), with filtered basis values.
      v += 2.0 / ck * damp * (basis[2 * (k - 1) + 1] * std::cos(ck * zr) - basis[2 * (k - 1)] * std::sin(ck * zr));
    }
    return std::clamp(scale_ * (v - 0.5) + 0.5, 0.0, 1.0);
  }

 private:
  /// Normalised depth mapped into [offset, 1], so that the offset receiver depth stays
  /// >= 0 and the argument d - z of the periodic series never wraps around.
  [[nodiscard]] double toCsmDepth(double zn) const { return offset_ + (1.0 - offset_) * zn; }
  int terms_;
  double alpha_, offset_, scale_;
};

}  // namespace

AlgorithmInfo vsmAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "vsm";
  info.summary = "variance shadow maps: prefiltered moments, Chebyshev bound, light-bleeding reduction";
  info.reference = "W. Donnelly, A. Lauritzen, Variance Shadow Maps, I3D 2006; A. Lauritzen, GPU Gems 3 ch. 8, 2007";
  info.params = filterParams();
  info.params.push_back({"sat", ParamType::Bool, "false", "", "box-filter through a summed-area table instead of prefiltering", {}});
  info.params.push_back({"min_variance", ParamType::Float, "1e-5", "normalised depth^2",
                         "lower bound on the variance (against self-shadowing)", {}, 0.0, 1.0});
  info.params.push_back({"bleed", ParamType::Float, "0", "", "light-bleeding reduction threshold t in [0, 1); 0 = off",
                         {}, 0.0, 0.999});
  info.params.push_back({"derivative_bias", ParamType::Bool, "true", "", "add (dz/dx^2 + dz/dy^2)/4 to the second moment", {}});
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    return std::make_unique<Vsm>(oddTaps(ps, "kernel"), prefilterFrom(ps), ps.getBool("sat"), ps.getFloat("min_variance"),
                                 ps.getFloat("bleed"), ps.getBool("derivative_bias"));
  };
  return info;
}

AlgorithmInfo esmAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "esm";
  info.summary = "exponential shadow maps: exp(c z) filtered in log space";
  info.reference = "T. Annen, T. Mertens, H.-P. Seidel, E. Flerackers, J. Kautz, Exponential Shadow Maps, GI 2008";
  info.params = filterParams();
  info.params.push_back({"sat", ParamType::Bool, "false", "", "box-filter through a summed-area table instead of prefiltering", {}});
  info.params.push_back({"exponent", ParamType::Float, "80", "1 / normalised depth", "c: sharpness of the exponential test",
                         {}, 0.1, 1000.0});
  info.params.push_back({"clamp", ParamType::Choice, "none", "", "study: the mobile study's clamp(exp, 0.5, 1) remapped to V",
                         {"none", "study"}});
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    return std::make_unique<Esm>(oddTaps(ps, "kernel"), prefilterFrom(ps), ps.getBool("sat"), ps.getFloat("exponent"),
                                 ps.getChoice("clamp") == "study");
  };
  return info;
}

AlgorithmInfo csmAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "csm";
  info.summary = "convolution shadow maps: M Fourier terms of the depth test, prefiltered";
  info.reference = "T. Annen, T. Mertens, P. Bekaert, H.-P. Seidel, J. Kautz, Convolution Shadow Maps, EGSR 2007";
  info.params = filterParams();
  info.params.push_back({"terms", ParamType::Int, "8", "", "M: Fourier terms (2M channels)", {}, 4, 16});
  info.params.push_back({"alpha", ParamType::Float, "1", "", "ringing suppression: term k is scaled by exp(-alpha (k/M)^2)",
                         {}, 0.0, 100.0});
  info.params.push_back({"offset", ParamType::Float, "0.05", "normalised depth",
                         "receiver offset towards the light applied before reconstruction", {}, 0.0, 0.5});
  info.params.push_back({"scale", ParamType::Float, "2", "", "sharpening V = clamp(scale (f - 1/2) + 1/2); 1 = the pure "
                                                             "reconstruction, whose ripples reach 0.98 and 0.02", {}, 1.0, 16.0});
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    return std::make_unique<Csm>(oddTaps(ps, "kernel"), prefilterFrom(ps), ps.getInt("terms"), ps.getFloat("alpha"),
                                 ps.getFloat("offset"), ps.getFloat("scale"));
  };
  return info;
}

}  // namespace penumbra
