// The study report: DIR/report/index.html, an offline folder that opens from
// file:// with no network access.
//
// This side (C++) picks what to show and writes the images: per scene, for each
// algorithm configuration (its first cell: the scene's first frame, the first value
// of every sweep axis), the shaded image, the visibility and the error heat map
// against the truth (light 0), a zoomed crop of the penumbra region where the
// summed error of all configurations is largest (the same crop for every row), and
// the AOVs of the worst configuration (the highest penumbra RMSE among those that
// expose AOVs) beside its error. It writes report/data.json describing them, then
// runs study/report/make_report.py with /usr/bin/python3, which draws the plots
// with matplotlib and writes index.html. The report is built in a temporary
// sibling directory and swapped in when complete.
#pragma once

#include <filesystem>

#include <nlohmann/json.hpp>

#include "penumbra/study/plan.h"
#include "penumbra/study/store.h"

namespace penumbra {

struct ReportTimes {
  double imageSeconds = 0.0;  // choosing crops and writing images (C++)
  double plotSeconds = 0.0;   // the Python half: plots and HTML
};

/// Builds `dir` (usually DIR/report) from the stored cells and the results.json
/// document. Throws InputError when Python or matplotlib is missing (naming the
/// Debian package to install).
ReportTimes buildReport(const StudyPlan& plan, StudyStore& store, const nlohmann::json& results,
                        const std::filesystem::path& dir, bool quiet);

/// The penumbra region's crop: the square window (side `size`) maximising the sum
/// of `error` over `penumbra` pixels, searched on a grid of size / 4 steps; the
/// top-left corner. Pure function (tested).
struct CropWindow {
  int x = 0, y = 0, size = 0;
};
CropWindow largestErrorWindow(std::span<const float> error, std::span<const std::uint8_t> penumbra, int width,
                              int height, int size);

}  // namespace penumbra
