#include "penumbra/raster/tiled_gpu.h"

#include <array>

#include "penumbra/core/error.h"

namespace penumbra {

namespace {
constexpr std::array<GpuPreset, 5> kPresets = {{
    {"Adreno 610", (128u + 4u) << 10, "Linux drivers/gpu/drm/msm/adreno/a6xx_catalog.c: .gmem = SZ_128K + SZ_4K"},
    {"Adreno 618", 512u << 10, "Linux drivers/gpu/drm/msm/adreno/a6xx_catalog.c: .gmem = SZ_512K"},
    {"Adreno 630", 1u << 20, "Linux drivers/gpu/drm/msm/adreno/a6xx_catalog.c: .gmem = SZ_1M (Galaxy Note 9)"},
    {"Adreno 640", 1u << 20, "Linux drivers/gpu/drm/msm/adreno/a6xx_catalog.c: .gmem = SZ_1M"},
    {"Adreno 650", (1u << 20) + (128u << 10), "Linux drivers/gpu/drm/msm/adreno/a6xx_catalog.c: .gmem = SZ_1M + SZ_128K"},
}};
constexpr std::array<const char*, 5> kLayouts = {"depth", "vsm", "vsm_rgba", "esm", "csm"};
}  // namespace

std::span<const GpuPreset> tiledGpuPresets() { return kPresets; }
std::span<const char* const> payloadLayoutNames() { return kLayouts; }

double PayloadLayout::bytesPerSample() const {
  double b = 0.0;
  for (const Attachment& a : attachments) b += a.bytesPerSample;
  return b;
}

double PayloadLayout::storedBytesPerPixel() const {
  double b = 0.0;
  for (const Attachment& a : attachments)
    if (a.store) b += a.bytesPerSample;
  return b;
}

PayloadLayout payloadLayout(const std::string& name, int csmTerms) {
  const Attachment transientDepth{"depth", 4.0, true, false, false};
  if (name == "depth") return {name, {{"depth", 4.0, true, true, false}}};
  if (name == "vsm") return {name, {{"moments RG32F", 8.0, false, true, false}, transientDepth}};
  if (name == "vsm_rgba") return {name, {{"moments RGBA32F", 16.0, false, true, false}, transientDepth}};
  if (name == "esm") return {name, {{"exp R32F", 4.0, false, true, false}, transientDepth}};
  if (name == "csm") {
    if (csmTerms < 1 || csmTerms > 64) inputError("CSM terms must be in [1, 64], got ", csmTerms);
    return {name, {{"coefficients", 8.0 * csmTerms, false, true, false}, transientDepth}};
  }
  inputError("unknown payload layout '", name, "' (depth, vsm, vsm_rgba, esm, csm)");
}

PassTraffic passTraffic(const RasterStats& s, const PayloadLayout& layout, const TiledGpuConfig& cfg) {
  if (layout.attachments.empty()) inputError("payload layout '", layout.name, "' has no attachments");
  if (cfg.msaa != 1 && cfg.msaa != 2 && cfg.msaa != 4 && cfg.msaa != 8)
    inputError("MSAA factor must be 1, 2, 4 or 8, got ", cfg.msaa);
  PassTraffic t;
  const double msaa = cfg.msaa;
  const double pixels = static_cast<double>(s.width) * static_cast<double>(s.height);
  const double entries = static_cast<double>(s.binEntries), tris = static_cast<double>(s.trianglesBinned);
  // Binning: one list entry per (triangle, tile) pair and the set-up triangle once;
  // the tile pass reads each entry and the triangle it names.
  t.binWrite = entries * cfg.listEntryBytes + tris * cfg.triangleBytes;
  t.binRead = entries * (cfg.listEntryBytes + cfg.triangleBytes);
  double depthBytes = 0.0, colourBytes = 0.0, allBytes = 0.0;
  for (const Attachment& a : layout.attachments) {
    if (a.load) t.tileLoad += pixels * a.bytesPerSample * msaa;
    if (a.store) t.tileStore += pixels * a.bytesPerSample;  // resolved: one sample per pixel
    (a.isDepth ? depthBytes : colourBytes) += a.bytesPerSample;
    allBytes += a.bytesPerSample;
  }
  const double tested = static_cast<double>(s.fragmentsTested), written = static_cast<double>(s.fragmentsWritten);
  t.immDepthRead = tested * depthBytes * msaa;
  t.immDepthWrite = written * depthBytes * msaa;
  t.immColourWrite = written * colourBytes * msaa;
  if (cfg.immediateClears) t.immClear = pixels * allBytes * msaa;
  const double perPixel = allBytes * msaa;
  t.maxTilePixels = static_cast<std::uint64_t>(static_cast<double>(cfg.gmemBytes) / perPixel);
  for (int side = 1; static_cast<std::uint64_t>(side) * side <= t.maxTilePixels; side *= 2) t.maxSquareTile = side;
  t.tileFits = static_cast<std::uint64_t>(s.tileWidth) * static_cast<std::uint64_t>(s.tileHeight) <= t.maxTilePixels;
  return t;
}

}  // namespace penumbra
