// Files written by `penumbra render` (see docs/cli.md for the full list).
//
// Every file is written to a temporary name in the output directory and renamed
// into place when complete, so a crash or error never leaves a truncated file
// under a final name. stats.json is written last: its presence marks a complete
// output directory, and an old one is removed before rendering starts.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

/// Creates `dir` if needed and removes a stale stats.json. Throws InputError if
/// the directory cannot be created or written.
void prepareOutputDir(const std::filesystem::path& dir);

/// Writes a float image with the given channel names (EXR) atomically.
void writeExr(const std::filesystem::path& path, int width, int height, const std::vector<std::string>& channels,
              const std::vector<float>& interleaved);
/// Reads a float image (any format OpenImageIO reads): its channel names and the
/// interleaved values. Throws InputError for a missing or unreadable file.
struct FloatImage {
  int width = 0, height = 0;
  std::vector<std::string> channels;
  std::vector<float> data;  // interleaved
  /// One channel as a plane (width * height values).
  [[nodiscard]] std::vector<float> channel(std::size_t c) const;
};
FloatImage readImage(const std::filesystem::path& path);
/// Writes an 8-bit sRGB RGB image (PNG) atomically.
void writePng(const std::filesystem::path& path, int width, int height, const std::vector<std::uint8_t>& rgb);
/// Writes text atomically.
void writeTextFile(const std::filesystem::path& path, const std::string& text);

/// image.png, visibility.exr, position.exr, normal.exr for one frame, and aovs.exr
/// when the algorithm exposed AOVs (channels `L<light>.<name>`). Returns the file
/// names written.
std::vector<std::string> writeFrameImages(const std::filesystem::path& dir, const FrameOutput& frame);
/// aovs.exr: every light's AOVs as channels `L<light>.<name>`; false (nothing
/// written) when there are none.
bool writeAovs(const std::filesystem::path& path, const FrameOutput& frame);

/// FNV-1a hash of the visibility buffers and of the tone-mapped image, for
/// checking determinism from the command line.
std::uint64_t hashVisibility(const FrameOutput& frame);
std::vector<std::uint8_t> toneMap(const FrameOutput& frame);

/// stats.json content for one rendered frame.
nlohmann::json frameStatsJson(const FrameOutput& frame, const RasterConfig& config, int threads);
nlohmann::json rasterStatsJson(const RasterStats& s);

/// Writes the per-sample occlusion masks of every light that has them to
/// occlusion_masks.bin (format in docs/cli.md). Returns false if no light has masks.
bool writeSampleMasks(const std::filesystem::path& path, const FrameOutput& frame);

/// Everything `render` writes for one frame: the images, occlusion masks when the
/// algorithm produced them, and stats.json (last). `extra` is merged into stats.json.
/// Returns the file names written.
std::vector<std::string> writeRenderDirectory(const std::filesystem::path& dir, const FrameOutput& frame,
                                              const Scene& scene, const ConfiguredAlgorithm& algo,
                                              const RenderOptions& options, int threads,
                                              const nlohmann::json& extra = nlohmann::json::object());

}  // namespace penumbra
