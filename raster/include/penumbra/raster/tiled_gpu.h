// A memory-traffic model of a mobile tiled GPU (docs/tiled-gpu.md), fed by the
// rasterizer's exact counters (RasterStats): what a tile-based GPU would move to
// and from system memory (DRAM) to draw one pass, against an immediate-mode GPU
// drawing the same triangles in the same order.
//
// Tiled GPU (Adreno's GMEM, Mali's tile buffer):
//   binning   writes a primitive list entry per (triangle, tile) pair and the set-up
//             triangle once; the tile pass reads, per entry, the entry and the
//             triangle;
//   per tile  loads its attachments (none when the pass clears them, as a light
//             pass does) and, at resolve, stores the attachments that must survive
//             (a shadow map is sampled later: stored; a depth buffer used only for
//             the depth test of a colour payload is transient: not stored).
//   All depth testing and overdraw stay on chip.
// Immediate mode: every depth test reads depth from memory, every written fragment
//   writes depth and every colour payload (overdraw included), and each attachment
//   is cleared once in memory. Caches and framebuffer compression are ignored in
//   both (an upper bound for immediate mode, exact in the model's terms for tiled).
//
// Vertex fetch is the same in both and left out. MSAA multiplies the on-chip
// footprint and the immediate-mode per-sample traffic; tiles store the resolved
// (one-sample) attachment, as a shadow map is sampled per texel.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "penumbra/raster/rasterizer.h"

namespace penumbra {

/// A real GPU's on-chip tile memory.
struct GpuPreset {
  const char* name;
  std::uint64_t gmemBytes;
  const char* source;
};

/// Adreno 610, 618, 630 (the mobile study's Galaxy Note 9), 640, 650: GMEM sizes
/// from the Linux kernel's msm driver (drivers/gpu/drm/msm/adreno/a6xx_catalog.c,
/// formerly adreno_device.c, the `.gmem` field).
std::span<const GpuPreset> tiledGpuPresets();

/// One render target of a pass.
struct Attachment {
  std::string name;
  double bytesPerSample = 4.0;  // bytes per sample (per pixel without MSAA)
  bool isDepth = false;         // the depth buffer (read by every depth test in immediate mode)
  bool store = true;            // stored to memory at resolve (it must survive the pass)
  bool load = false;            // loaded at the start of each tile (false: the pass clears it)
};

/// The attachments of a pass.
struct PayloadLayout {
  std::string name;
  std::vector<Attachment> attachments;
  [[nodiscard]] double bytesPerSample() const;  // all attachments, on chip
  [[nodiscard]] double storedBytesPerPixel() const;
};

/// The shadow-map payload formats of the mobile study and Penumbra's algorithms:
///  depth     a depth map: D32 (4 B), stored (PCF, PCSS, hard shadows);
///  vsm       VSM's two moments as declared (GL_RG32F, 8 B) + a transient D32;
///  vsm_rgba  the same padded to RGBA32F (16 B), the mobile study's explanation of
///            its 4x write total (its section 4.2.2: "storing four values (RGBA)");
///  esm       ESM's one exponential (R32F, 4 B) + a transient D32;
///  csm       CSM's 2M Fourier coefficients (2M x 4 B, M = `csmTerms`) + a transient D32.
PayloadLayout payloadLayout(const std::string& name, int csmTerms = 8);
/// The names payloadLayout accepts, in the order above.
std::span<const char* const> payloadLayoutNames();

struct TiledGpuConfig {
  std::uint64_t gmemBytes = 1u << 20;  // bytes of on-chip tile memory; default: Adreno 630 (1 MiB)
  int msaa = 1;                        // samples per pixel, 1, 2, 4 or 8
  double listEntryBytes = 4.0;         // bytes per primitive-list entry (a triangle index)
  double triangleBytes = 48.0;         // bytes per set-up triangle written by binning and read per entry
                                       // (three float4 clip-space positions)
  bool immediateClears = true;         // immediate mode clears each attachment in memory once
};

/// External bytes of one pass. Tiled: bin* + tile*; immediate: the rest.
struct PassTraffic {
  double binWrite = 0.0, binRead = 0.0;      // primitive lists and set-up triangles
  double tileLoad = 0.0, tileStore = 0.0;    // attachments at the start and end of each tile
  double immDepthRead = 0.0, immDepthWrite = 0.0, immColourWrite = 0.0, immClear = 0.0;
  std::uint64_t maxTilePixels = 0;   // largest tile (pixels) whose attachments fit GMEM
  int maxSquareTile = 0;             // largest power-of-two square tile side that fits (0: none)
  bool tileFits = false;             // the pass's tile (RasterStats tileWidth x tileHeight) fits

  [[nodiscard]] double tiledRead() const { return binRead + tileLoad; }
  [[nodiscard]] double tiledWrite() const { return binWrite + tileStore; }
  [[nodiscard]] double tiled() const { return tiledRead() + tiledWrite(); }
  [[nodiscard]] double immediateRead() const { return immDepthRead; }
  [[nodiscard]] double immediateWrite() const { return immDepthWrite + immColourWrite + immClear; }
  [[nodiscard]] double immediate() const { return immediateRead() + immediateWrite(); }
};

/// The model for one pass with `stats`' counters (image size, tile, triangles
/// binned, bin entries, fragments tested and written). Throws InputError for a
/// layout without attachments or an MSAA factor other than 1, 2, 4 or 8.
PassTraffic passTraffic(const RasterStats& stats, const PayloadLayout& layout, const TiledGpuConfig& config = {});

}  // namespace penumbra
