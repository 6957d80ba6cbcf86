#include "penumbra/study/figures.h"

#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "penumbra/study/outputs.h"
#include "penumbra/core/error.h"

namespace penumbra {

namespace IBA = OIIO::ImageBufAlgo;

namespace {

// Moreland cool-warm, 5 knots from e = -scale (t = 0) to e = +scale (t = 1), sRGB.
const float kCoolWarm[] = {0.230f, 0.299f, 0.754f, 0.552f, 0.690f, 0.996f, 0.865f, 0.865f, 0.865f,
                           0.958f, 0.604f, 0.483f, 0.706f, 0.016f, 0.150f};
const float kBackground[3] = {0.15f, 0.15f, 0.15f};

std::string findFont() {
  for (const char* p : {"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/TTF/DejaVuSans.ttf"})
    if (std::filesystem::exists(p)) return p;
  return "";
}

OIIO::ImageBuf fromFloats(const std::vector<float>& data, int w, int h, int channels) {
  OIIO::ImageBuf b(OIIO::ImageSpec(w, h, channels, OIIO::TypeDesc::FLOAT));
  b.set_pixels(b.roi(), OIIO::TypeDesc::FLOAT, data.data());
  return b;
}

}  // namespace

OIIO::ImageBuf errorHeatmap(std::span<const float> v, std::span<const float> ref, std::span<const std::uint8_t> covered,
                            int w, int h) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  std::vector<float> t(n);
  for (std::size_t i = 0; i < n; ++i) t[i] = std::clamp((v[i] - ref[i]) / (2.0f * kErrorScale) + 0.5f, 0.0f, 1.0f);
  const OIIO::ImageBuf scalar = fromFloats(t, w, h, 1);
  OIIO::ImageBuf rgb = IBA::color_map(scalar, 0, 5, 3, kCoolWarm);
  for (std::size_t i = 0; i < n; ++i)
    if (!covered[i])
      rgb.setpixel(static_cast<int>(i % w), static_cast<int>(i / w), kBackground, 3);
  return rgb;
}

OIIO::ImageBuf footprintHeatmap(std::span<const float> fp, std::span<const std::uint8_t> covered, int w, int h) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  std::vector<float> t(n);
  for (std::size_t i = 0; i < n; ++i)
    t[i] = fp[i] > 0.0f ? std::clamp(static_cast<float>(std::log2(static_cast<double>(fp[i])) / 6.0 + 0.5), 0.0f, 1.0f)
                        : 0.5f;
  OIIO::ImageBuf rgb = IBA::color_map(fromFloats(t, w, h, 1), 0, 5, 3, kCoolWarm);
  const float none[3] = {0.0f, 0.0f, 0.0f};
  for (std::size_t i = 0; i < n; ++i) {
    if (!covered[i]) rgb.setpixel(static_cast<int>(i % w), static_cast<int>(i / w), kBackground, 3);
    else if (!(fp[i] > 0.0f)) rgb.setpixel(static_cast<int>(i % w), static_cast<int>(i / w), none, 3);
  }
  return rgb;
}

OIIO::ImageBuf visibilityImage(std::span<const float> v, int w, int h) {
  const std::vector<float> data(v.begin(), v.end());
  const OIIO::ImageBuf grey = fromFloats(data, w, h, 1);
  const int channels[3] = {0, 0, 0};
  return IBA::channels(grey, 3, channels);
}

OIIO::ImageBuf rgbImage(const std::vector<std::uint8_t>& rgb, int w, int h) {
  OIIO::ImageBuf b(OIIO::ImageSpec(w, h, 3, OIIO::TypeDesc::UINT8));
  b.set_pixels(b.roi(), OIIO::TypeDesc::UINT8, rgb.data());
  return b;
}

OIIO::ImageBuf contactSheet(const std::string& title, const std::vector<std::string>& columns,
                            const std::vector<SheetRow>& rows, std::string& warning) {
  PENUMBRA_CHECK(!rows.empty() && !rows[0].cells.empty(), "empty contact sheet");
  const std::string font = findFont();
  if (font.empty()) warning = "no TrueType font found (install fonts-dejavu-core): sheet.png has no labels";
  // Cells are scaled to at most 480 pixels wide.
  const OIIO::ImageSpec& first = rows[0].cells[0].spec();
  const double scale = std::min(1.0, 480.0 / first.width);
  const int cw = std::max(1, static_cast<int>(first.width * scale)), ch = std::max(1, static_cast<int>(first.height * scale));
  const int pad = 8, label = 26, head = 40, legendH = 50;
  const int ncol = static_cast<int>(columns.size());
  const int W = pad + ncol * (cw + pad);
  const int H = head + label + static_cast<int>(rows.size()) * (ch + label + pad) + legendH;
  OIIO::ImageBuf sheet(OIIO::ImageSpec(W, H, 3, OIIO::TypeDesc::FLOAT));
  const float bg[3] = {0.08f, 0.08f, 0.08f};
  IBA::fill(sheet, bg);
  const float white[3] = {0.95f, 0.95f, 0.95f};
  auto text = [&](int x, int y, const std::string& s, int size) {
    if (!font.empty()) IBA::render_text(sheet, x, y, s, size, font, white);
  };
  text(pad, 28, title, 20);
  for (int c = 0; c < ncol; ++c) text(pad + c * (cw + pad), head + 18, columns[c], 16);
  int y = head + label;
  for (const SheetRow& r : rows) {
    text(pad, y + 18, r.label, 16);
    y += label;
    for (int c = 0; c < ncol && c < static_cast<int>(r.cells.size()); ++c) {
      OIIO::ImageBuf cell = IBA::resize(r.cells[c], "", 0.0f, OIIO::ROI(0, cw, 0, ch, 0, 1, 0, 3));
      IBA::paste(sheet, pad + c * (cw + pad), y, 0, 0, cell);
    }
    y += ch + pad;
  }
  // Legend for the error column: the heat-map scale, -0.5 .. +0.5.
  const int lx = pad + (ncol - 1) * (cw + pad), ly = y + 4, lw = cw, lh = 14;
  std::vector<float> ramp(static_cast<std::size_t>(lw) * lh);
  for (int yy = 0; yy < lh; ++yy)
    for (int xx = 0; xx < lw; ++xx) ramp[static_cast<std::size_t>(yy) * lw + xx] = (xx + 0.5f) / lw;
  const OIIO::ImageBuf bar = IBA::color_map(fromFloats(ramp, lw, lh, 1), 0, 5, 3, kCoolWarm);
  IBA::paste(sheet, lx, ly, 0, 0, bar);
  text(lx, ly + lh + 16, "-0.5 too dark", 13);
  text(lx + lw / 2 - 6, ly + lh + 16, "0", 13);
  text(lx + lw - 90, ly + lh + 16, "+0.5 too bright", 13);
  return sheet;
}

void writePngImage(const std::filesystem::path& path, const OIIO::ImageBuf& image) {
  const OIIO::ImageSpec& s = image.spec();
  std::vector<std::uint8_t> px(static_cast<std::size_t>(s.width) * s.height * 3);
  const int ch[3] = {0, s.nchannels > 1 ? 1 : 0, s.nchannels > 2 ? 2 : 0};
  const OIIO::ImageBuf rgb = s.nchannels == 3 ? image : IBA::channels(image, 3, ch);
  rgb.get_pixels(rgb.roi(), OIIO::TypeDesc::UINT8, px.data());
  writePng(path, s.width, s.height, px);
}

}  // namespace penumbra
