#include "penumbra/study/outputs.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <sstream>

#include "penumbra/core/error.h"
#include "penumbra/core/files.h"
#include "penumbra/core/interrupt.h"
#include "penumbra/core/memory.h"
#include "penumbra/core/hash.h"
#include "penumbra/render/shading.h"
#include "penumbra/core/version.h"

namespace penumbra {

void writeImageFile(const std::filesystem::path& path, const OIIO::ImageSpec& specIn, OIIO::TypeDesc type,
                    const void* data) {
  checkInterrupt();
  // Encoded in memory, then written through the checked atomic writer: every write
  // and the close are checked there, so a full disk can never leave a truncated
  // image under its final name. OpenImageIO picks the format from the extension.
  OIIO::ImageSpec spec = specIn;
  spec.attribute("DateTime", "");  // no capture time: identical runs give identical files
  std::vector<unsigned char> bytes;
  OIIO::Filesystem::IOVecOutput memory(bytes);
  const std::string name = path.filename().string();
  auto out = OIIO::ImageOutput::create(name, &memory);
  if (!out) inputError(path.string(), ": cannot create an image writer: ", OIIO::geterror());
  if (!out->open(name, spec) || !out->write_image(type, data) || !out->close()) {
    std::string why = out->geterror();
    std::replace(why.begin(), why.end(), '\n', ' ');
    fileError(path.string(), "", "cannot encode the image: ", why.empty() ? "unknown error" : why);
  }
  writeFileAtomic(path, std::span<const unsigned char>(bytes));
}

void prepareOutputDir(const std::filesystem::path& dir) {
  checkInterrupt();
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) inputError(dir.string(), ": cannot create output directory: ", ec.message());
  if (!std::filesystem::is_directory(dir, ec)) inputError(dir.string(), ": output path exists and is not a directory");
}

void writeExr(const std::filesystem::path& path, int width, int height, const std::vector<std::string>& channels,
              const std::vector<float>& data, const char* compression) {
  PENUMBRA_CHECK(data.size() == static_cast<std::size_t>(width) * height * channels.size(), "exr data ", data.size());
  OIIO::ImageSpec spec(width, height, static_cast<int>(channels.size()), OIIO::TypeDesc::FLOAT);
  spec.channelnames = channels;
  spec.alpha_channel = -1;
  for (std::size_t c = 0; c < channels.size(); ++c)
    if (channels[c] == "A") spec.alpha_channel = static_cast<int>(c);
  spec.attribute("compression", compression);
  writeImageFile(path, spec, OIIO::TypeDesc::FLOAT, data.data());
}

std::vector<float> FloatImage::channel(std::size_t c) const {
  PENUMBRA_CHECK(c < channels.size(), "channel ", c, " of ", channels.size());
  const std::size_t n = static_cast<std::size_t>(width) * height, nc = channels.size();
  std::vector<float> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = data[i * nc + c];
  return out;
}

FloatImage readImage(const std::filesystem::path& path) {
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) fileError(path.string(), "", "cannot read image: ", OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  FloatImage img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.channelnames;
  img.data.resize(static_cast<std::size_t>(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.data.data()))
    fileError(path.string(), "", "cannot read image: ", in->geterror());
  in->close();
  return img;
}

void writePng(const std::filesystem::path& path, int width, int height, const std::vector<std::uint8_t>& rgb) {
  PENUMBRA_CHECK(rgb.size() == static_cast<std::size_t>(width) * height * 3, "png data ", rgb.size());
  OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
  // Fast: zlib level 1 and the Sub filter alone (libpng otherwise tries every filter on
  // every row); the images are small and the content is unchanged.
  spec.attribute("png:compressionLevel", 1);
  spec.attribute("png:filter", 0x10);  // PNG_FILTER_SUB
  writeImageFile(path, spec, OIIO::TypeDesc::UINT8, rgb.data());
}

void writeTextFile(const std::filesystem::path& path, const std::string& text) { writeFileAtomic(path, text); }

std::vector<std::uint8_t> toneMap(const FrameOutput& f) {
  std::vector<std::uint8_t> rgb(f.linearRgb.size() * 3);
  for (std::size_t i = 0; i < f.linearRgb.size(); ++i)
    for (int c = 0; c < 3; ++c) rgb[i * 3 + c] = linearToSrgb8(f.linearRgb[i][c]);
  return rgb;
}

std::uint64_t hashVisibility(const FrameOutput& f) {
  std::uint64_t h = kFnvOffset;
  for (const auto& l : f.lights) h = fnv1a64(l.visibility.data(), l.visibility.size() * sizeof(float), h);
  return h;
}

bool writeAovs(const std::filesystem::path& path, const FrameOutput& f) {
  std::vector<std::string> names;
  std::vector<const std::vector<float>*> planes;
  for (std::size_t l = 0; l < f.lights.size(); ++l)
    for (const Aov& a : f.lights[l].aovs) {
      std::string name = "L";  // built up: GCC 12 -Wrestrict false positive on "L" + ... (PR 105329)
      name += std::to_string(l);
      name += ".";
      name += a.name;
      names.push_back(name);
      planes.push_back(&a.values);
    }
  if (names.empty()) return false;
  const std::size_t n = static_cast<std::size_t>(f.view.width) * f.view.height, nc = names.size();
  std::vector<float> data(n * nc);
  for (std::size_t c = 0; c < nc; ++c)
    for (std::size_t i = 0; i < n; ++i) data[i * nc + c] = (*planes[c])[i];
  writeExr(path, f.view.width, f.view.height, names, data);
  return true;
}

std::vector<std::string> writeFrameImages(const std::filesystem::path& dir, const FrameOutput& f) {
  const int w = f.view.width, h = f.view.height;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  writePng(dir / "image.png", w, h, toneMap(f));

  const std::size_t nl = f.lights.size();
  std::vector<std::string> vnames;
  for (std::size_t l = 0; l < nl; ++l) {
    std::string name = "V";  // (not "V" + ...: GCC 12 -Wrestrict false positive, PR 105329)
    name += std::to_string(l);
    vnames.push_back(name);
  }
  std::vector<float> vis(n * nl);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t l = 0; l < nl; ++l) vis[i * nl + l] = f.lights[l].visibility[i];
  writeExr(dir / "visibility.exr", w, h, vnames, vis);

  std::vector<float> pos(n * 4), nrm(n * 3);
  for (std::size_t i = 0; i < n; ++i) {
    const ViewSample& s = f.view.samples[i];
    const bool hit = s.covered();
    for (int c = 0; c < 3; ++c) {
      pos[i * 4 + c] = hit ? s.wsPos[c] : 0.0f;
      nrm[i * 3 + c] = hit ? s.wsNormal[c] : 0.0f;
    }
    pos[i * 4 + 3] = hit ? 1.0f : 0.0f;
  }
  writeExr(dir / "position.exr", w, h, {"R", "G", "B", "A"}, pos);
  writeExr(dir / "normal.exr", w, h, {"R", "G", "B"}, nrm);
  std::vector<std::string> files = {"image.png", "visibility.exr", "position.exr", "normal.exr"};
  if (writeAovs(dir / "aovs.exr", f)) files.push_back("aovs.exr");
  return files;
}

nlohmann::json rasterStatsJson(const RasterStats& s) {
  return {
      {"triangles_in", s.trianglesIn},
      {"culled_face", s.culledFace},
      {"culled_frustum", s.culledFrustum},
      {"clipped", s.clipped},
      {"degenerate", s.degenerate},
      {"triangles_binned", s.trianglesBinned},
      {"culled_no_pixel", s.culledNoPixel},
      {"bin_entries", s.binEntries},
      {"overlap_factor", s.overlapFactor},
      {"image", {s.width, s.height}},
      {"tiles", {s.tilesX, s.tilesY}},
      {"tile", {s.tileWidth, s.tileHeight}},
      {"tiles_drawn", s.tilesDrawn},
      {"mean_tris_per_tile", s.meanTrisPerTile},
      {"max_tris_per_tile", s.maxTrisPerTile},
      {"tris_per_tile_histogram", std::vector<std::uint64_t>(std::begin(s.trisPerTileHistogram),
                                                             std::end(s.trisPerTileHistogram))},
      {"fragments_tested", s.fragmentsTested},
      {"fragments_written", s.fragmentsWritten},
      {"max_tile_fragments", s.maxTileFragments},
      {"tile_imbalance", s.tileImbalance},
      {"bin_bytes", s.binBytes},
      {"tile_buffer_bytes", s.tileBufferBytes},
      {"ms", {{"transform_setup", s.msTransformSetup}, {"binning", s.msBinning}, {"raster", s.msRaster},
              {"resolve", s.msResolve}, {"thread_busy", s.threadBusyMs},
              {"tile_wall", s.msTileWall}}},
  };
}

nlohmann::json frameStatsJson(const FrameOutput& f, const RasterConfig& config, int threads) {
  nlohmann::json lights = nlohmann::json::array();
  for (std::size_t l = 0; l < f.lights.size(); ++l) {
    const Light& light = f.scene.lights[l];
    const LightOutput& L = f.lights[l];
    const char* shape = light.shape == LightShape::Rect          ? "rect"
                        : light.shape == LightShape::Disk        ? "disk"
                        : light.shape == LightShape::Directional ? "directional"
                                                                 : "point";
    nlohmann::json passes = nlohmann::json::array();
    for (std::size_t k = 0; k < L.passes.size(); ++k) {
      passes.push_back({{"label", L.passes[k].label},
                        {"resolution", {L.maps[k].width(), L.maps[k].height()}},
                        {"tile_size", L.passes[k].raster.tileSize},
                        {"tile", {L.passes[k].raster.tileWidth(), L.passes[k].raster.tileRows()}},
                        {"projection", L.maps[k].view.kind == ProjectionKind::Perspective    ? "perspective"
                                       : L.maps[k].view.kind == ProjectionKind::Orthographic ? "orthographic"
                                                                                              : "general"},
                        {"second_depth", L.passes[k].raster.secondDepth},
                        {"ms", L.passes[k].ms},
                        {"raster", rasterStatsJson(L.passes[k].stats)}});
      if (const auto& w = L.maps[k].window; L.passes[k].raster.scissor)
        passes.back()["scissor"] = {w.x0, w.y0, w.x1, w.y1};
    }
    lights.push_back({{"name", light.name}, {"shape", shape}, {"passes", passes}});
  }
  std::ostringstream vh;
  vh << std::hex << hashVisibility(f);
  return {
      {"resolution", {f.view.width, f.view.height}},
      {"tile_size", config.tileSize},
      {"tile", {config.tileWidth(), config.tileRows()}},
      {"threads", threads},
      {"frame", f.frame},
      {"triangles", f.world.triangles.size()},
      {"raster", {{"view", rasterStatsJson(f.viewStats)}, {"lights", lights}}},
      {"timings_ms",
       {{"world_build", f.timings.worldBuild},
        {"view_raster", f.timings.viewRaster},
        {"light_plan", f.timings.lightPlan},
        {"light_raster", f.timings.lightRaster},
        {"map_build", f.timings.mapBuild},
        {"shadow", f.timings.shadow},
        {"shade", f.timings.shade},
        {"total", f.timings.total}}},
      {"visibility_hash", "fnv1a64:" + vh.str()},
  };
}

}  // namespace penumbra

namespace penumbra {

nlohmann::json withoutMeasurements(const nlohmann::json& j) {
  if (j.is_array()) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& v : j) out.push_back(withoutMeasurements(v));
    return out;
  }
  if (!j.is_object()) return j;
  nlohmann::json out = nlohmann::json::object();
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const bool measured = k == "timings_ms" || k == "ms" || k == "memory" || k.rfind("ms_", 0) == 0 ||
                          (k.size() > 11 && k.compare(k.size() - 11, 11, "_per_second") == 0);
    if (!measured) out[k] = withoutMeasurements(it.value());
  }
  return out;
}

bool writeSampleMasks(const std::filesystem::path& path, const FrameOutput& f) {
  std::uint32_t lights = 0, samples = 0, words = 0;
  for (const LightOutput& L : f.lights)
    if (const SampleMasks& m = L.masks; !m.bits.empty()) {
      ++lights;
      samples = static_cast<std::uint32_t>(m.samples);
      words = static_cast<std::uint32_t>(m.wordsPerPixel);
    }
  if (lights == 0) return false;
  std::string data = "PNMBMASK";
  auto put32 = [&](std::uint32_t v) { data.append(reinterpret_cast<const char*>(&v), 4); };
  put32(1);  // version
  put32(static_cast<std::uint32_t>(f.view.width));
  put32(static_cast<std::uint32_t>(f.view.height));
  put32(static_cast<std::uint32_t>(f.lights.size()));
  put32(samples);
  put32(words);
  for (std::size_t l = 0; l < f.lights.size(); ++l) {
    const SampleMasks& m = f.lights[l].masks;
    put32(m.bits.empty() ? 0u : 1u);  // present flag per light
    if (!m.bits.empty()) data.append(reinterpret_cast<const char*>(m.bits.data()), m.bits.size() * 8);
  }
  writeTextFile(path, data);
  return true;
}

std::vector<std::string> writeRenderDirectory(const std::filesystem::path& dir, const FrameOutput& f,
                                              const Scene& scene, const ConfiguredAlgorithm& algo,
                                              const RenderOptions& opt, int threads, const nlohmann::json& extra,
                                              bool reproducible) {
  std::vector<std::string> files = writeFrameImages(dir, f);
  if (writeSampleMasks(dir / "occlusion_masks.bin", f)) files.push_back("occlusion_masks.bin");
  nlohmann::json stats = frameStatsJson(f, opt.cameraRaster(), threads);
  // The light passes' own tiles are in raster.lights[].passes[].tile; this is the
  // run's setting (an algorithm's pass may not draw at all).
  const RasterConfig light = opt.lightRaster();
  stats["light_tile"] = {light.tileWidth(), light.tileRows()};
  std::ostringstream hash;
  hash << std::hex << scene.contentHash;
  nlohmann::json meshes = nlohmann::json::array();
  for (const auto& m : scene.meshes)
    meshes.push_back({{"path", m.path}, {"declared_vertices", m.declaredVertices}, {"vertices", m.vertices},
                      {"triangles", m.triangles}, {"dropped_degenerate", m.droppedDegenerate}});
  stats["penumbra_version"] = penumbraVersion();
  stats["git_revision"] = gitRevision();
  stats["scene"] = {{"path", std::filesystem::absolute(scene.path).lexically_normal().string()},
                    {"name", scene.name},
                    {"content_hash", "fnv1a64:" + hash.str()},
                    {"frames", scene.frameCount()},
                    {"meshes", meshes}};
  stats["algorithm"] = {{"name", algo.info->name}, {"params", algo.params.values()}};
  stats["cull"] = opt.cull == CullMode::Back ? "back" : opt.cull == CullMode::Front ? "front" : "none";
  stats["seed"] = opt.seed;
  auto sizeJson = [](const std::optional<glm::ivec2>& v) {
    return v ? nlohmann::json::array({v->x, v->y}) : nlohmann::json(nullptr);
  };
  stats["overrides"] = {{"resolution", sizeJson(opt.resolution)}, {"map_size", sizeJson(opt.mapSize)}};
  nlohmann::json counters = nlohmann::json::array();
  for (const LightOutput& L : f.lights) {
    nlohmann::json c = nlohmann::json::object();
    for (const auto& [k, v] : L.counters) c[k] = v;
    counters.push_back(c);
  }
  stats["algorithm_counters"] = counters;
  // The process's peak so far, after the images were encoded: the run's peak (a
  // front end adds its estimate and limit under the same key).
  stats["memory"] = {{"peak_measured_bytes", peakResidentBytes()}};
  if (!f.algorithmReport.is_null()) stats["algorithm_report"] = f.algorithmReport;
  stats.merge_patch(extra);
  files.push_back("stats.json");
  stats["outputs"] = files;
  if (reproducible) {
    stats = withoutMeasurements(stats);
    stats["reproducible"] = true;
  }
  writeTextFile(dir / "stats.json", stats.dump(2) + "\n");
  return files;
}

}  // namespace penumbra
