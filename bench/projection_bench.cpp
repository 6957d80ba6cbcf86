// Calibration of the projection-shadow cost model (shadows/projection_cost_model.h).
//
//   ./build/bench/bench_projection --benchmark_min_time=0.05
//
// Renders synthetic scenes (a receiver plane under a rect light with n boxes or
// n spheres of a given tessellation) with `vague`, `correct` and `detailed` (K = 4,
// 8, 16, scissored; K = 8 unscissored) at three resolutions, through the frame
// pipeline with 2 threads, exactly as `penumbra render` does. For each case it keeps
// the median over iterations of the three stage times the model predicts
// (map_build = beginFrame, light_raster = the polygon passes, shadow =
// computeVisibility) and the plan's counts (stats.json's algorithm_report.features).
// After the benchmarks it fits each stage's coefficients by non-negative least
// squares on relative errors to each stage's least disturbed iteration (the machine
// is shared; other processes only add time), prints the C++ block of
// projection_cost_model.h, and a table of measured against predicted frame times
// with the fit's own coefficients and with the ones compiled in.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/projection_shadows.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {
namespace {

struct SceneSpec {
  const char* label;
  int occluders;
  int segments;  // 0: boxes; else spheres with `segments` x segments/2
};
const std::vector<SceneSpec>& scenes() {
  static const std::vector<SceneSpec> s = {
      {"boxes 2", 2, 0}, {"boxes 6", 6, 0}, {"boxes 10", 10, 0},
      {"spheres 4 x 16", 4, 16}, {"spheres 4 x 64", 4, 64}, {"spheres 4 x 192", 4, 192},
  };
  return s;
}

std::string sceneJson(const SceneSpec& s) {
  std::string objs = R"({"name": "ground", "primitive": "plane", "size": [12, 12], "receiver": true})";
  for (int i = 0; i < s.occluders; ++i) {
    const double x = -2.4 + 1.2 * (i % 5), z = -1.0 + 1.4 * (i / 5), y = 0.7 + 0.1 * (i % 3);
    char buf[256];
    if (s.segments == 0)
      std::snprintf(buf, sizeof buf,
                    R"(, {"name": "o%d", "primitive": "box", "size": 0.5, "transform": {"translate": [%g, %g, %g], "rotate_deg": [0, %d, 0]}})",
                    i, x, y, z, 17 * i);
    else
      std::snprintf(buf, sizeof buf,
                    R"(, {"name": "o%d", "primitive": "sphere", "radius": 0.3, "segments": %d, "rings": %d, "transform": {"translate": [%g, %g, %g]}})",
                    i, s.segments, s.segments / 2, x, y, z);
    objs += buf;
  }
  return std::string(R"({"camera": {"position": [0, 5.5, 7], "look_at": [0, 0.3, -0.4], "fov_y_deg": 50},
    "objects": [)") + objs + R"(],
    "lights": [{"name": "key", "type": "rect", "position": [0.4, 4.5, 0.6], "normal": [0, -1, 0], "up": [0, 0, -1], "size": [1, 1]}]})";
}

struct Variant {
  const char* label;
  const char* algo;
  std::vector<std::pair<std::string, std::string>> params;
};
const std::vector<Variant>& variants() {
  static const std::vector<Variant> v = {
      {"vague", "vague", {}},
      {"correct", "correct", {}},
      {"detailed K=4", "detailed", {{"positions", "4"}}},
      {"detailed K=8", "detailed", {{"positions", "8"}}},
      {"detailed K=16", "detailed", {{"positions", "16"}}},
      {"detailed K=8 unclipped", "detailed", {{"positions", "8"}, {"clip", "false"}}},
  };
  return v;
}

constexpr std::array<std::array<int, 2>, 3> kResolutions = {{{320, 240}, {640, 480}, {1280, 720}}};

struct Sample {
  std::string label;
  CostFeatures f;
  double build = 0, raster = 0, shadow = 0;           // median ms over the iterations
  double buildMin = 0, rasterMin = 0, shadowMin = 0;  // the least disturbed iteration
  double totalMedian = 0;                             // median of the per-iteration sums
};
std::vector<Sample>& samples() {
  static std::vector<Sample> s;
  return s;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

CostFeatures featuresOf(const nlohmann::json& j) {
  CostFeatures f;
  f.lights = j["lights"];
  f.shadowPixels = j["shadow_pixels"];
  f.shadows = j["shadows"];
  f.projectedVertices = j["projected_vertices"];
  f.passes = j["passes"];
  f.passPixels = j["pass_pixels"];
  f.passTriangles = j["pass_triangles"];
  f.accumulatedPixels = j["accumulated_pixels"];
  return f;
}

void BM_ProjectionFrame(benchmark::State& state) {
  const SceneSpec& spec = scenes()[state.range(0)];
  const Variant& var = variants()[state.range(1)];
  const auto res = kResolutions[state.range(2)];
  Scene scene = parseScene(sceneJson(spec), "bench.json");
  RenderOptions o;
  o.threads = 2;
  o.resolution = glm::ivec2(res[0], res[1]);
  FrameRenderer renderer(o);
  ConfiguredAlgorithm a = makeAlgorithm(var.algo, var.params);
  (void)renderer.render(scene, 0, *a.algorithm);  // warm-up: buffers reach their size
  std::vector<double> build, raster, shadow, total;
  CostFeatures f;
  for (auto _ : state) {
    const FrameOutput& out = renderer.render(scene, 0, *a.algorithm);
    build.push_back(out.timings.mapBuild);
    raster.push_back(out.timings.lightRaster);
    shadow.push_back(out.timings.shadow);
    total.push_back(out.timings.mapBuild + out.timings.lightRaster + out.timings.shadow);
    f = featuresOf(out.algorithmReport["features"]);
  }
  auto least = [](const std::vector<double>& v) { return v.empty() ? 0.0 : *std::min_element(v.begin(), v.end()); };
  Sample s{std::string(spec.label) + ", " + var.label + ", " + std::to_string(res[0]) + "x" + std::to_string(res[1]), f,
           median(build), median(raster), median(shadow), least(build), least(raster), least(shadow), median(total)};
  state.counters["build_ms"] = s.build;
  state.counters["raster_ms"] = s.raster;
  state.counters["shadow_ms"] = s.shadow;
  state.counters["predicted_ms"] = kCalibratedCostModel.totalMs(f);
  state.SetLabel(s.label);
  // Google Benchmark calls this several times while it sizes the run; the last call
  // is the measured one.
  auto it = std::find_if(samples().begin(), samples().end(), [&](const Sample& x) { return x.label == s.label; });
  if (it != samples().end()) *it = s;
  else samples().push_back(s);
}

void args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"scene", "variant", "res"});
  for (int s = 0; s < static_cast<int>(scenes().size()); ++s)
    for (int v = 0; v < static_cast<int>(variants().size()); ++v)
      for (int r = 0; r < static_cast<int>(kResolutions.size()); ++r) b->Args({s, v, r});
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}
BENCHMARK(BM_ProjectionFrame)->Apply(args);

/// Weighted least squares over the columns in `use` (Gaussian elimination on the
/// normal equations); false if singular.
bool solve(const std::vector<std::vector<double>>& X, const std::vector<double>& y, const std::vector<double>& w,
           const std::vector<int>& use, std::vector<double>& coef) {
  const std::size_t m = use.size();
  std::vector<std::vector<double>> A(m, std::vector<double>(m + 1, 0.0));
  for (std::size_t i = 0; i < y.size(); ++i)
    for (std::size_t a = 0; a < m; ++a) {
      for (std::size_t b = 0; b < m; ++b) A[a][b] += w[i] * X[i][use[a]] * X[i][use[b]];
      A[a][m] += w[i] * X[i][use[a]] * y[i];
    }
  for (std::size_t c = 0; c < m; ++c) {
    std::size_t p = c;
    for (std::size_t r = c + 1; r < m; ++r)
      if (std::abs(A[r][c]) > std::abs(A[p][c])) p = r;
    if (std::abs(A[p][c]) < 1e-300) return false;
    std::swap(A[p], A[c]);
    for (std::size_t r = 0; r < m; ++r) {
      if (r == c) continue;
      const double k = A[r][c] / A[c][c];
      for (std::size_t q = c; q <= m; ++q) A[r][q] -= k * A[c][q];
    }
  }
  coef.assign(X[0].size(), 0.0);
  for (std::size_t a = 0; a < m; ++a) coef[use[a]] = A[a][m] / A[a][a];
  return true;
}

/// Non-negative least squares on relative errors, by trying every subset of columns.
std::vector<double> fitStage(const std::vector<std::vector<double>>& X, const std::vector<double>& y) {
  const int n = static_cast<int>(X[0].size());
  std::vector<double> w(y.size());
  for (std::size_t i = 0; i < y.size(); ++i) w[i] = 1.0 / std::max(y[i] * y[i], 1e-4);
  std::vector<double> best(n, 0.0);
  double bestErr = 1e300;
  for (int mask = 1; mask < (1 << n); ++mask) {
    std::vector<int> use;
    for (int c = 0; c < n; ++c)
      if (mask & (1 << c)) use.push_back(c);
    std::vector<double> coef;
    if (!solve(X, y, w, use, coef)) continue;
    if (std::any_of(coef.begin(), coef.end(), [](double c) { return c < 0.0; })) continue;
    double err = 0.0;
    for (std::size_t i = 0; i < y.size(); ++i) {
      double p = 0.0;
      for (int c = 0; c < n; ++c) p += coef[c] * X[i][c];
      err += w[i] * (p - y[i]) * (p - y[i]);
    }
    if (err < bestErr) {
      bestErr = err;
      best = coef;
    }
  }
  return best;
}

void fitAndPrint() {
  const std::vector<Sample>& S = samples();
  if (S.size() < 6) return;
  std::vector<std::vector<double>> Xb, Xr, Xs;
  std::vector<double> yb, yr, ys;
  // Fitted to each stage's least disturbed iteration: the machine is shared, and
  // other processes only ever add time (bench/README.md).
  for (const Sample& s : S) {
    Xb.push_back({1.0, s.f.shadows, s.f.projectedVertices});
    yb.push_back(s.buildMin);
    Xr.push_back({s.f.passes, s.f.passPixels, s.f.passTriangles});
    yr.push_back(s.rasterMin);
    Xs.push_back({s.f.lights, s.f.shadowPixels, s.f.accumulatedPixels});
    ys.push_back(s.shadowMin);
  }
  const std::vector<double> b = fitStage(Xb, yb), r = fitStage(Xr, yr), sh = fitStage(Xs, ys);
  const CostModel fit{b[0], b[1], b[2], r[0], r[1], r[2], sh[0], sh[1], sh[2]};
  std::printf("\n// BEGIN calibrated by bench_projection\ninline constexpr CostModel kCalibratedCostModel{\n");
  std::printf("    /*build0=*/%.4g, /*perShadow=*/%.4g, /*perVertex=*/%.4g,\n", fit.build0, fit.perShadow, fit.perVertex);
  std::printf("    /*perPass=*/%.4g, /*perPassPixel=*/%.4g, /*perTriangle=*/%.4g,\n", fit.perPass, fit.perPassPixel,
              fit.perTriangle);
  std::printf("    /*perLight=*/%.4g, /*perPixel=*/%.4g, /*perAccumulated=*/%.4g,\n};\n// END calibrated by bench_projection\n\n",
              fit.perLight, fit.perPixel, fit.perAccumulated);
  std::printf("ms; 'min' = sum of the stages' least disturbed iterations, 'median' = median of the frames' sums\n");
  std::printf("%-50s %8s %8s %8s %8s %8s %8s %8s %9s %8s\n", "case", "build", "raster", "shadow", "min", "median", "fit",
              "fit/min", "compiled", "comp/min");
  std::vector<double> relFit, relCompiled, relMedian;
  for (const Sample& s : S) {
    const double m = s.buildMin + s.rasterMin + s.shadowMin, p = fit.totalMs(s.f), c = kCalibratedCostModel.totalMs(s.f);
    relFit.push_back(std::abs(p / m - 1.0));
    relCompiled.push_back(std::abs(c / m - 1.0));
    relMedian.push_back(std::abs(c / s.totalMedian - 1.0));
    std::printf("%-50s %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %8.2f %9.3f %8.2f\n", s.label.c_str(), s.buildMin,
                s.rasterMin, s.shadowMin, m, s.totalMedian, p, p / m, c, c / m);
  }
  std::printf("median |predicted/min - 1|: fit %.3f, compiled-in %.3f (max %.3f, %.3f); "
              "compiled-in against the medians: %.3f\n",
              median(relFit), median(relCompiled), *std::max_element(relFit.begin(), relFit.end()),
              *std::max_element(relCompiled.begin(), relCompiled.end()), median(relMedian));
}

}  // namespace
}  // namespace penumbra

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  penumbra::fitAndPrint();
  benchmark::Shutdown();
  return 0;
}
