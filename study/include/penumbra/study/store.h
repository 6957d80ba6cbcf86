// Where a study keeps its finished work, keyed by content (study/plan.h):
//
//   DIR/truths/<truth key>/   truth.json, visibility.bin (a plane per light), covered.bin,
//                             weights.bin (raw float planes), receiver.bin, overlap.bin when
//                             computed, masks_L<l>.bin when stored (truth.json "masks_stored")
//   DIR/renders/<render key>/ render.json, visibility.bin (+ image.png, aovs.exr for the report's
//                             rows); a truth's own render has no visibility.bin: its render.json
//                             names the truth ("visibility_in_truth") whose planes are its own
//   DIR/cells/<cell key>.json metrics of one render against one truth
//
// visibility.bin, covered.bin, receiver.bin and overlap.bin are the runner's cache, not
// images for a viewer (`penumbra render` writes those): a 48-byte header ("PNMBZPLN",
// then width, height, plane count, element size and deflated size as u64 in the host's
// byte order, little-endian on x86-64) and one zlib stream of the planes, row-major, top
// row first: visibility as float32, the coverage, receiver and overlap regions as one
// byte a pixel (0 or 1). weights.bin and the per-sample masks_L<l>.bin are raw
// ("PNMBFLTS" / "PNMBMASK" headers).
//
// Every entry is written whole into a temporary sibling (`.tmp-<pid>-<key>`) and
// renamed into place, so an entry either exists completely or not at all: a
// SIGKILL at any moment loses at most the entries in flight, and the next run
// removes the temporaries it left. The memory store keeps the same things in
// memory (`penumbra compare`, which caches nothing).
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "penumbra/study/run.h"

namespace penumbra {

/// A render as stored: what the metrics and the report need.
struct StoredRender {
  nlohmann::json meta;                          // render.json
  std::vector<std::vector<float>> visibility;   // per light
  std::filesystem::path image;                  // image.png (empty in memory)
  std::filesystem::path aovs;                   // aovs.exr, when present
};

class StudyStore {
 public:
  virtual ~StudyStore() = default;
  virtual bool hasTruth(const std::string& key) = 0;
  /// Whether a stored truth also has its per-sample masks.
  virtual bool hasTruthMasks(const std::string& key) = 0;
  /// `withMasks` false skips the per-sample masks (large; only sample agreement needs them).
  virtual TruthData loadTruth(const std::string& key, bool withMasks = true) = 0;
  /// Only the visibility and the coverage (width, height, covered, visibility): what
  /// temporal instability and the report read, without the weights and regions.
  virtual TruthData loadTruthVisibility(const std::string& key) = 0;
  /// `withMasks` stores the truth's per-sample masks too. They are 32 bytes per pixel
  /// at 256 samples (10 MB for 640 x 480, most of a truth's size and writing time), and
  /// needed on disk only when cells compare against them in another run (another
  /// shard or stage): the runner evaluates a truth's own cells from memory.
  virtual void saveTruth(const std::string& key, const TruthData& truth, const nlohmann::json& meta,
                         bool withMasks) = 0;

  virtual bool hasRender(const std::string& key) = 0;
  /// Whether a stored render also has its images (image.png, aovs.exr when the
  /// render had AOVs), which only the report's rows need.
  virtual bool hasRenderImages(const std::string& key) = 0;
  virtual StoredRender loadRender(const std::string& key) = 0;
  /// `frame` is the renderer's output of this run. The visibility (unless it is the
  /// truth's, below) and the metadata are always stored; the images (tone-mapped image.png, aovs.exr) only `withImages`,
  /// for the report's rows: encoding them for every cell cost more than most renders.
  /// Saving with images a render stored without them adds them to the entry.
  /// A `meta` with "visibility_in_truth": <truth key> is the render of that truth's
  /// own configuration: its visibility is the truth's, read from the truth's entry
  /// rather than stored twice.
  virtual void saveRender(const std::string& key, const RunResult& run, const FrameOutput& frame,
                          const nlohmann::json& meta, bool withImages) = 0;

  virtual std::optional<nlohmann::json> loadCell(const std::string& key) = 0;
  virtual void saveCell(const std::string& key, const nlohmann::json& cell) = 0;

  /// The directory entries live in (empty for the memory store).
  [[nodiscard]] virtual std::filesystem::path directory() const { return {}; }
};

/// The on-disk store under `dir` (created if needed). Removes temporaries left by
/// killed runs.
std::unique_ptr<StudyStore> openDiskStore(const std::filesystem::path& dir);
std::unique_ptr<StudyStore> makeMemoryStore();

}  // namespace penumbra
