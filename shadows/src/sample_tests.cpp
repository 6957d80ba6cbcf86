#include "sample_tests.h"

#include "penumbra/core/parallel.h"

namespace penumbra::detail {

/// The table's mask for half-plane l. Lines are normalised to L1 length 1 in the
/// light's normalised coordinates (X, Y in [-1, 1]), so that a X + b Y >= d with
/// d in [-1, 1] covers every line that crosses the light; outside that range the
/// answer is all or nothing. Indexing uses the diamond angle: no atan2 or sqrt.
void lutMask(const SampleTable& S, const Line& l, std::uint64_t* out) {
  const double a = l.A * S.hx, b = l.B * S.hy;
  const double len = std::abs(a) + std::abs(b);
  if (!(len > 0.0)) {
    const std::uint64_t fill = l.C >= 0.0 ? ~0ull : 0ull;
    for (int k = 0; k < S.words; ++k) out[k] = fill;
    return;
  }
  const double d = -l.C / len;  // (a/len) X + (b/len) Y >= d
  if (d > 1.0 || d < -1.0) {
    const std::uint64_t fill = d < -1.0 ? ~0ull : 0ull;
    for (int k = 0; k < S.words; ++k) out[k] = fill;
    return;
  }
  int ti = static_cast<int>(diamondAngle(a, b) * 0.25 * S.lutAngles);
  ti = std::clamp(ti, 0, S.lutAngles - 1);
  const int di = std::clamp(static_cast<int>((d + 1.0) * 0.5 * S.lutOffsets), 0, S.lutOffsets - 1);
  const std::uint64_t* m = S.lut.data() + (static_cast<std::size_t>(ti) * S.lutOffsets + di) * S.words;
  for (int k = 0; k < S.words; ++k) out[k] = m[k];
}

void buildLut(SampleTable& S) {
  S.lut.assign(static_cast<std::size_t>(S.lutAngles) * S.lutOffsets * S.words, 0ull);
  parallelFor(0, static_cast<std::size_t>(S.lutAngles), 1, [&](std::size_t angle) {
    const int ti = static_cast<int>(angle);
    double ca, sb;
    diamondDirection((ti + 0.5) * 4.0 / S.lutAngles, ca, sb);
    for (int di = 0; di < S.lutOffsets; ++di) {
      const double d = -1.0 + (di + 0.5) * 2.0 / S.lutOffsets;
      std::uint64_t* m = S.lut.data() + (static_cast<std::size_t>(ti) * S.lutOffsets + di) * S.words;
      for (int i = 0; i < S.n; ++i)
        if (ca * (S.x[i] / S.hx) + sb * (S.y[i] / S.hy) >= d) m[i >> 6] |= 1ull << (i & 63);
    }
  });
}


void prepareSampleTable(const LightSampleSet& set, const Emitter& light, int lutAngles, int lutOffsets, SampleTable& S) {
  S.n = set.count();
  S.words = (S.n + 63) / 64;
  S.cols = set.columns();
  S.rows = set.rows();
  const std::size_t padded = (S.n + 3) / 4 * 4;
  S.x.assign(padded, 0.0f);
  S.y.assign(padded, 0.0f);
  S.maxX = S.maxY = 0.0;
  for (int i = 0; i < S.n; ++i) {
    const glm::dvec2 q = LightSampleSet::mapToLightPlane(light, glm::dvec2(set.uv()[i]));
    S.x[i] = static_cast<float>(q.x);
    S.y[i] = static_cast<float>(q.y);
    S.maxX = std::max(S.maxX, std::abs(static_cast<double>(S.x[i])));
    S.maxY = std::max(S.maxY, std::abs(static_cast<double>(S.y[i])));
  }
  S.rectStrata = light.shape == EmitterShape::Rect && S.n > 1;
  S.w = light.size.x;
  S.h = light.size.y;
  S.hx = light.shape == EmitterShape::Rect ? 0.5 * light.size.x : light.shape == EmitterShape::Disk ? light.size.x : 1.0;
  S.hy = light.shape == EmitterShape::Rect ? 0.5 * light.size.y : light.shape == EmitterShape::Disk ? light.size.x : 1.0;
  if (!(S.hx > 0.0)) S.hx = 1.0;
  if (!(S.hy > 0.0)) S.hy = 1.0;
  S.lutAngles = lutAngles;
  S.lutOffsets = lutOffsets;
  S.lut.clear();
  if (lutAngles > 0) buildLut(S);
}

bool strataRange(const SampleTable& S, double x0, double x1, double y0, double y1, int& c0, int& c1, int& r0, int& r1) {
  c0 = 0;
  c1 = S.cols - 1;
  r0 = 0;
  r1 = S.rows - 1;
  if (!S.rectStrata) return true;
  auto col = [&](double x) { return static_cast<int>(std::floor(std::clamp(x / S.w + 0.5, -1.0, 2.0) * S.cols)); };
  auto row = [&](double y) { return static_cast<int>(std::floor(std::clamp(y / S.h + 0.5, -1.0, 2.0) * S.rows)); };
  c0 = std::max(c0, col(x0));
  c1 = std::min(c1, col(x1));
  r0 = std::max(r0, row(y0));
  r1 = std::min(r1, row(y1));
  return c0 <= c1 && r0 <= r1;
}

void blockInside(const SampleTable& S, const Line* lines, int nl, int c0, int c1, int r0, int r1,
                 std::span<std::uint64_t> mask) {
  float A[8], B[8], C[8];
  for (int l = 0; l < nl; ++l) {
    A[l] = static_cast<float>(lines[l].A);
    B[l] = static_cast<float>(lines[l].B);
    C[l] = static_cast<float>(lines[l].C);
  }
  // Rows of the sample grid hold a multiple of four samples for every N > 1 (and
  // groups of four never straddle a 64-bit word); otherwise test whole rows.
  const bool groups = S.cols % 4 == 0;
  if (!groups) {
    c0 = 0;
    c1 = S.cols - 1;
  }
  for (int r = r0; r <= r1; ++r) {
    const int base = r * S.cols;
    int i = groups ? base + (c0 / 4) * 4 : base + c0;
#if defined(__SSE2__)
    if (groups) {
      const __m128 zero = _mm_setzero_ps();
      const int gEnd = base + (c1 / 4) * 4;
      for (; i <= gEnd; i += 4) {
        const __m128 sx = _mm_loadu_ps(&S.x[i]), sy = _mm_loadu_ps(&S.y[i]);
        __m128 in = _mm_cmpge_ps(
            _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(A[0]), sx), _mm_mul_ps(_mm_set1_ps(B[0]), sy)), _mm_set1_ps(C[0])),
            zero);
        for (int l = 1; l < nl; ++l)
          in = _mm_and_ps(in, _mm_cmpge_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(A[l]), sx),
                                                                 _mm_mul_ps(_mm_set1_ps(B[l]), sy)),
                                                      _mm_set1_ps(C[l])),
                                           zero));
        mask[static_cast<std::size_t>(i) >> 6] |= static_cast<std::uint64_t>(_mm_movemask_ps(in)) << (i & 63);
      }
      continue;
    }
#endif
    for (; i <= base + c1; ++i) {
      bool in = true;
      for (int l = 0; l < nl && in; ++l) in = (A[l] * S.x[i] + B[l] * S.y[i]) + C[l] >= 0.0f;
      if (in) mask[static_cast<std::size_t>(i) >> 6] |= 1ull << (i & 63);
    }
  }
}

}  // namespace penumbra::detail
