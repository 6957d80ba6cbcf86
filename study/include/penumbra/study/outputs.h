// Files written by `penumbra render` (see docs/cli.md for the full list).
//
// Every file goes through core/files.h: written under a temporary name, every write
// and the close checked, renamed into place only when complete (a full disk gives
// an InputError, never a truncated file under its final name). Images are encoded
// in memory first and carry no capture time, so identical runs give byte-identical
// images. The directory these functions write into is the staging directory of an
// OutputDirectory (core/files.h): the command line commits it after the last file,
// so a run's output directory appears whole or not at all.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "penumbra/render/frame_renderer.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

/// Creates `dir` (a directory inside a staging directory) if needed. Throws
/// InputError if it cannot be created or is not a directory.
void prepareOutputDir(const std::filesystem::path& dir);

/// Writes a float image with the given channel names (EXR) atomically, with the
/// OpenEXR `compression`: by default zip at zlib level 1 ("zip:1": on a 640 x 480
/// penumbra buffer 4 ms against zip's default level's 16 ms, for 13% more bytes), or
/// "none" for data that does not compress. Throws InputError when the image cannot
/// be encoded or written.
void writeExr(const std::filesystem::path& path, int width, int height, const std::vector<std::string>& channels,
              const std::vector<float>& interleaved, const char* compression = "zip:1");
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

/// stats.json content for one rendered frame; `config` is the camera pass's raster
/// settings (each light pass reports its own).
nlohmann::json frameStatsJson(const FrameOutput& frame, const RasterConfig& config, int threads);
nlohmann::json rasterStatsJson(const RasterStats& s);

/// `stats` without what differs between identical runs: wall-clock times (every
/// "timings_ms" and "ms" object, counters named "ms_*" or "*_per_second") and
/// measured memory ("memory"). With it, `render --reproducible` writes a directory
/// whose every file is byte-identical across runs of the same inputs and build.
nlohmann::json withoutMeasurements(const nlohmann::json& stats);

/// Writes the per-sample occlusion masks of every light that has them to
/// occlusion_masks.bin (format in docs/cli.md). Returns false if no light has masks.
bool writeSampleMasks(const std::filesystem::path& path, const FrameOutput& frame);

/// Everything `render` writes for one frame: the images, occlusion masks when the
/// algorithm produced them, and stats.json (last). `extra` is merged into stats.json;
/// with `reproducible` stats.json goes through withoutMeasurements and records
/// "reproducible": true. Returns the file names written.
std::vector<std::string> writeRenderDirectory(const std::filesystem::path& dir, const FrameOutput& frame,
                                              const Scene& scene, const ConfiguredAlgorithm& algo,
                                              const RenderOptions& options, int threads,
                                              const nlohmann::json& extra = nlohmann::json::object(),
                                              bool reproducible = false);

}  // namespace penumbra
