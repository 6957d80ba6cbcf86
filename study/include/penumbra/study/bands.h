// One big render across nodes: `penumbra render ... --shard I/N` computes the
// shadow pass for a band of rows (render/frame_renderer.h, RenderOptions::rows)
// and writes the usual render folder, its stats.json recording the band;
// `penumbra merge --out DIR BAND_DIR...` assembles the bands into the files one
// whole render writes: image.png, visibility.exr, position.exr, normal.exr,
// aovs.exr and occlusion_masks.bin are the same as a whole render's, pixel for
// pixel; stats.json is the first band's with the band removed, the visibility hash
// of the assembled buffers, and every band's timings and counters listed.
#pragma once

#include <filesystem>
#include <vector>

namespace penumbra {

/// Validates that `bands` are the N bands of one render (same scene, frame,
/// algorithm, parameters and settings; shard indices 0..N-1 exactly once) and
/// writes the merged render into `out`. Throws InputError naming the offending
/// folder otherwise; nothing is written then.
void mergeRenderBands(const std::vector<std::filesystem::path>& bands, const std::filesystem::path& out);

}  // namespace penumbra
