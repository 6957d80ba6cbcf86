// Images for comparisons: error heat maps, visibility images and contact sheets.
//
// Error heat map of e = V - V_ref: a fixed diverging scale from e = -0.5 (saturated
// blue: too dark) through e = 0 (light grey) to e = +0.5 (saturated red: too bright),
// following Moreland's cool-warm map (Moreland 2009, "Diverging Color Maps for
// Scientific Visualization"); |e| > 0.5 saturates. Pixels with no surface are dark
// grey. The contact sheet draws the same scale as a labelled legend bar.
#pragma once

#include <OpenImageIO/imagebuf.h>

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace penumbra {

inline constexpr float kErrorScale = 0.5f;  // |V - V_ref| at which the heat map saturates

OIIO::ImageBuf errorHeatmap(std::span<const float> v, std::span<const float> ref, std::span<const std::uint8_t> covered,
                            int width, int height);
/// Texel footprint heat map (raster/footprint.h): log2 of the footprint on the same
/// cool-warm scale, from 1/8 pixel (blue: oversampled) through 1 pixel (grey) to 8
/// pixels and more (red: undersampled, jagged). Pixels no map decides are black,
/// background dark grey.
OIIO::ImageBuf footprintHeatmap(std::span<const float> footprint, std::span<const std::uint8_t> covered, int width,
                                int height);
/// V as grey levels (0 black, 1 white).
OIIO::ImageBuf visibilityImage(std::span<const float> v, int width, int height);
/// 8-bit sRGB RGB bytes as an image.
OIIO::ImageBuf rgbImage(const std::vector<std::uint8_t>& rgb, int width, int height);

struct SheetRow {
  std::string label;                  // drawn above the row
  std::vector<OIIO::ImageBuf> cells;  // same size each
};
/// Rows of cells under a title, with column headings and the error legend. Text
/// needs a TrueType font (DejaVu Sans, from Debian's fonts-dejavu-core); without one
/// the sheet is drawn without text and `warning` says so.
OIIO::ImageBuf contactSheet(const std::string& title, const std::vector<std::string>& columns,
                            const std::vector<SheetRow>& rows, std::string& warning);

/// Writes any OIIO image as 8-bit PNG, atomically (temporary name, then rename).
void writePngImage(const std::filesystem::path& path, const OIIO::ImageBuf& image);

}  // namespace penumbra
