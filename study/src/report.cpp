#include "penumbra/study/report.h"

#include <OpenImageIO/imagebufalgo.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <set>

#include "penumbra/core/error.h"
#include "penumbra/eval/aliasing.h"
#include "penumbra/core/timer.h"
#include "penumbra/study/figures.h"
#include "penumbra/study/outputs.h"

namespace penumbra {

namespace IBA = OIIO::ImageBufAlgo;

namespace {

using nlohmann::json;

OIIO::ImageBuf crop(const OIIO::ImageBuf& src, const CropWindow& w, int outSize) {
  const OIIO::ROI roi(w.x, w.x + w.size, w.y, w.y + w.size, 0, 1, 0, src.nchannels());
  OIIO::ImageBuf cut = IBA::cut(src, roi);
  // Nearest-neighbour enlargement: texel-sized artifacts must stay visible.
  return IBA::resample(cut, /*interpolate=*/false, OIIO::ROI(0, outSize, 0, outSize, 0, 1, 0, src.nchannels()));
}

OIIO::ImageBuf fromPng(const std::filesystem::path& p) {
  OIIO::ImageBuf b(p.string());
  if (!b.read(0, 0, true, OIIO::TypeDesc::FLOAT)) fileError(p.string(), "", "cannot read image: ", b.geterror());
  return b;
}

/// An AOV as a false-colour image: values mapped from their 1st..99th percentile
/// (finite values) onto the "inferno" map; NaN (not applicable) dark grey.
OIIO::ImageBuf aovImage(const std::vector<float>& v, int w, int h, double& lo, double& hi) {
  std::vector<float> finite;
  for (float x : v)
    if (std::isfinite(x)) finite.push_back(x);
  lo = 0.0;
  hi = 1.0;
  if (!finite.empty()) {
    const auto lower = finite.begin() + static_cast<std::ptrdiff_t>(finite.size() / 100);
    const auto upper = finite.end() - 1 - static_cast<std::ptrdiff_t>(finite.size() / 100);
    std::nth_element(finite.begin(), lower, finite.end());
    lo = *lower;
    std::nth_element(lower, upper, finite.end());  // everything before `lower` is <= it
    hi = *upper;
    if (!(hi > lo)) hi = lo + 1.0;
  }
  std::vector<float> t(v.size());
  for (std::size_t i = 0; i < v.size(); ++i)
    t[i] = std::isfinite(v[i]) ? static_cast<float>(std::clamp((v[i] - lo) / (hi - lo), 0.0, 1.0)) : 0.0f;
  OIIO::ImageBuf scalar(OIIO::ImageSpec(w, h, 1, OIIO::TypeDesc::FLOAT));
  scalar.set_pixels(scalar.roi(), OIIO::TypeDesc::FLOAT, t.data());
  OIIO::ImageBuf rgb = IBA::color_map(scalar, 0, "inferno");
  const float grey[3] = {0.25f, 0.25f, 0.25f};
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i])) rgb.setpixel(static_cast<int>(i % w), static_cast<int>(i / w), grey, 3);
  return rgb;
}

std::string reportScript() {
  if (const char* env = std::getenv("PENUMBRA_REPORT_SCRIPT"); env && *env) return env;
  return PENUMBRA_REPORT_SCRIPT;
}

}  // namespace

CropWindow largestErrorWindow(std::span<const float> error, std::span<const std::uint8_t> penumbra, int w, int h,
                              int size) {
  size = std::clamp(size, 1, std::min(w, h));
  // Summed-area table of the error over penumbra pixels (double: exact enough for
  // any image size).
  std::vector<double> sat(static_cast<std::size_t>(w + 1) * (h + 1), 0.0);
  auto at = [&](int x, int y) -> double& { return sat[static_cast<std::size_t>(y) * (w + 1) + x]; };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      at(x + 1, y + 1) = (penumbra[i] ? static_cast<double>(error[i]) : 0.0) + at(x, y + 1) + at(x + 1, y) - at(x, y);
    }
  const int step = std::max(1, size / 4);
  CropWindow best{0, 0, size};
  double bestSum = -1.0;
  for (int y = 0; y + size <= h; y += step)
    for (int x = 0; x + size <= w; x += step) {
      const double s = at(x + size, y + size) - at(x, y + size) - at(x + size, y) + at(x, y);
      if (s > bestSum) {  // strict: the first (top-left-most) maximum wins
        bestSum = s;
        best = {x, y, size};
      }
    }
  return best;
}

ReportTimes buildReport(const StudyPlan& plan, StudyStore& store, const json& results, const std::filesystem::path& dir,
                        bool quiet) {
  ReportTimes times;
  const Stopwatch imageWatch;
  const StudySpec& spec = *plan.spec;
  std::error_code ec;
  const std::filesystem::path tmp = dir.parent_path() / (".tmp-" + std::to_string(::getpid()) + "-report");
  std::filesystem::remove_all(tmp, ec);
  std::filesystem::create_directories(tmp / "images", ec);
  if (ec) inputError(tmp.string(), ": cannot create the report directory: ", ec.message());

  json scenes = json::array();
  const std::vector<char> isRow = reportRows(plan);
  for (std::size_t si = 0; si < plan.scenes.size(); ++si) {
    const PlannedScene& ps = plan.scenes[si];
    const std::string sl = ps.spec->label;
    // The first cell of each configuration on this scene (reportRows: the runner
    // stored images for exactly these).
    std::vector<const PlannedCell*> rows;
    for (std::size_t k = 0; k < plan.cells.size(); ++k)
      if (isRow[k] && plan.cells[k].scene == si) rows.push_back(&plan.cells[k]);
    if (rows.empty()) continue;
    const PlannedTruth& T = plan.truths[rows.front()->truth];
    const TruthData truth = store.loadTruthVisibility(T.key);
    const int W = truth.width, H = truth.height;
    std::vector<std::uint8_t> penumbra(truth.covered.size());
    for (std::size_t i = 0; i < penumbra.size(); ++i)
      penumbra[i] = truth.covered[i] && truth.visibility[0][i] > 0.02f && truth.visibility[0][i] < 0.98f;
    // Summed |error| of every row, for the crop.
    std::vector<float> errSum(truth.covered.size(), 0.0f);
    std::vector<StoredRender> renders;
    for (const PlannedCell* c : rows) {
      renders.push_back(store.loadRender(c->renderKey));
      const std::vector<float>& v = renders.back().visibility[0];
      if (plan.truths[c->truth].key != T.key) continue;  // another truth (a sweep of the truth): not comparable
      for (std::size_t i = 0; i < errSum.size(); ++i) errSum[i] += std::abs(v[i] - truth.visibility[0][i]);
    }
    const CropWindow win = largestErrorWindow(errSum, penumbra, W, H, std::max(24, std::min(W, H) / 5));
    const int cropOut = std::clamp(win.size * 3, 96, 240);

    std::string prefix = "images/s";  // (built up, as above)
    prefix += std::to_string(si);
    prefix += "_";
    auto save = [&](const OIIO::ImageBuf& img, const std::string& name) {
      writePngImage(tmp / (prefix + name), img);
      return prefix + name;
    };
    // A stored PNG shown as it is: copied, not decoded and encoded again.
    auto copyPng = [&](const std::filesystem::path& from, const std::string& name) {
      std::error_code cec;
      std::filesystem::copy_file(from, tmp / (prefix + name), std::filesystem::copy_options::overwrite_existing, cec);
      if (cec) inputError(from.string(), ": cannot copy into the report: ", cec.message());
      return prefix + name;
    };
    const OIIO::ImageBuf truthVis = visibilityImage(truth.visibility[0], W, H);
    json truthRow = {{"label", "truth: " + spec.truth.algorithm +
                                  (spec.truth.algorithm == "reference" ? " N=" + std::to_string(spec.truth.samples) : "")},
                     {"visibility", save(truthVis, "truth_vis.png")},
                     {"visibility_crop", save(crop(truthVis, win, cropOut), "truth_vis_crop.png")}};
    json grid = json::array();
    double worst = -1.0;
    std::size_t worstRow = rows.size();
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const PlannedCell& c = *rows[k];
      const StoredRender& r = renders[k];
      std::string tag = "a";  // built up: GCC 12 -Wrestrict false positive on "a" + ... (PR 105329)
      tag += std::to_string(c.algorithm);
      PENUMBRA_CHECK(!r.image.empty(), "the report's row ", c.renderKey, " has no image.png (the runner stores one for every row)");
      const OIIO::ImageBuf image = fromPng(r.image);
      const OIIO::ImageBuf vis = visibilityImage(r.visibility[0], W, H);
      const TruthData& tr = truth;  // cells of the first row's truth group
      const bool comparable = plan.truths[c.truth].key == T.key;
      const OIIO::ImageBuf err = errorHeatmap(r.visibility[0], tr.visibility[0], tr.covered, W, H);
      json row = {{"label", spec.algorithms[c.algorithm].label},
                  {"algorithm", spec.algorithms[c.algorithm].name},
                  {"sweep", nlohmann::json(c.sweepJson)},
                  {"frame", c.frame},
                  {"image", copyPng(r.image, tag + "_image.png")},
                  {"visibility", save(vis, tag + "_vis.png")},
                  {"error", comparable ? json(save(err, tag + "_err.png")) : json(nullptr)},
                  {"image_crop", save(crop(image, win, cropOut), tag + "_image_crop.png")},
                  {"visibility_crop", save(crop(vis, win, cropOut), tag + "_vis_crop.png")},
                  {"error_crop", comparable ? json(save(crop(err, win, cropOut), tag + "_err_crop.png")) : json(nullptr)}};
      // The texel-footprint histogram of light 0 (studies with texel_footprint), with the
      // bins' lower edges in pixels.
      if (const json& fp = r.meta.at("lights").at(0).value("texel_footprint", json()); fp.is_object()) {
        json edges = json::array();
        for (int b = 0; b <= FootprintHistogram::kBins; ++b) edges.push_back(FootprintHistogram::binLow(b));
        row["footprint_histogram"] = {{"counts", fp.at("histogram")}, {"edges_px", edges}};
      }
      if (comparable && !r.aovs.empty()) {
        const ErrorStats pen = regionErrorStats(r.visibility[0], tr.visibility[0], penumbra, W, H);
        if (pen.rmse > worst) {
          worst = pen.rmse;
          worstRow = k;
        }
      }
      grid.push_back(row);
    }
    json aovs = nullptr;
    if (worstRow < rows.size()) {
      const StoredRender& r = renders[worstRow];
      const FloatImage img = readImage(r.aovs);
      json list = json::array();
      for (std::size_t ch = 0; ch < img.channels.size(); ++ch) {
        const std::string& name = img.channels[ch];
        if (name.rfind("L0.", 0) != 0) continue;  // light 0, as the grid
        const std::string aov = name.substr(3);
        double lo = 0, hi = 1;
        const OIIO::ImageBuf col = aovImage(img.channel(ch), W, H, lo, hi);
        std::string unit, description;
        for (const json& a : r.meta.at("lights").at(0).at("aovs"))
          if (a.at("name") == aov) {
            unit = a.at("unit");
            description = a.at("description");
          }
        list.push_back({{"name", aov},
                        {"unit", unit},
                        {"description", description},
                        {"range", {lo, hi}},
                        {"image", save(col, "aov_" + aov + ".png")},
                        {"crop", save(crop(col, win, cropOut), "aov_" + aov + "_crop.png")}});
      }
      aovs = {{"row", worstRow}, {"label", spec.algorithms[rows[worstRow]->algorithm].label},
              {"penumbra_rmse", worst}, {"list", list}};
    }
    scenes.push_back({{"label", sl},
                      {"frames", ps.frames.size()},
                      {"resolution", {W, H}},
                      {"triangles", ps.triangles},
                      {"crop", {{"x", win.x}, {"y", win.y}, {"size", win.size}}},
                      {"truth", truthRow},
                      {"grid", grid},
                      {"aovs", aovs}});
  }
  // The error legend, once.
  {
    std::vector<float> ramp(256 * 12);
    for (int y = 0; y < 12; ++y)
      for (int x = 0; x < 256; ++x) ramp[static_cast<std::size_t>(y) * 256 + x] = (x + 0.5f) / 256.0f - 0.5f;
    const std::vector<float> zero(ramp.size(), 0.0f);
    const std::vector<std::uint8_t> cov(ramp.size(), 1);
    writePngImage(tmp / "images" / "legend.png", errorHeatmap(ramp, zero, cov, 256, 12));
  }
  const json data = {{"scenes", scenes}, {"error_scale", kErrorScale}};
  writeTextFile(tmp / "data.json", data.dump(1) + "\n");
  writeTextFile(tmp / "results.json", results.dump(1) + "\n");
  times.imageSeconds = imageWatch.seconds();

  // The Python half: plots (matplotlib) and index.html.
  const Stopwatch plotWatch;
  const std::string script = reportScript();
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (quiet) {
      std::FILE* devnull = std::fopen("/dev/null", "w");
      if (devnull) ::dup2(::fileno(devnull), STDOUT_FILENO);
    }
    ::execl("/usr/bin/python3", "python3", script.c_str(), tmp.c_str(), static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  int status = 0;
  if (pid < 0 || ::waitpid(pid, &status, 0) < 0) inputError("cannot run /usr/bin/python3 for the report");
  times.plotSeconds = plotWatch.seconds();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::filesystem::remove_all(tmp, ec);
    if (WIFEXITED(status) && WEXITSTATUS(status) == 3)
      inputError("the report needs matplotlib for /usr/bin/python3: install Debian's python3-matplotlib "
                 "(scripts/install-deps.sh)");
    inputError("building the report failed (", script, " exited with status ",
               WIFEXITED(status) ? WEXITSTATUS(status) : -1, "); the results files are complete");
  }
  std::filesystem::remove_all(dir, ec);
  std::filesystem::rename(tmp, dir, ec);
  if (ec) inputError(dir.string(), ": cannot move the finished report into place: ", ec.message());
  return times;
}

}  // namespace penumbra
