#include "penumbra/study/bands.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "penumbra/core/error.h"
#include "penumbra/core/hash.h"
#include "penumbra/study/outputs.h"

namespace penumbra {

namespace {

using nlohmann::json;

std::string readBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) fileError(p.string(), "", "cannot read the band's file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Band {
  std::filesystem::path dir;
  json stats;
  int index = 0, count = 0, y0 = 0, y1 = 0;
};

/// The fields that must agree between bands of one render.
json identity(const json& s) {
  json id = {{"scene", s.at("scene").at("content_hash")}, {"algorithm", s.at("algorithm")},
             {"resolution", s.at("resolution")}, {"frame", s.at("frame")}, {"cull", s.at("cull")},
             {"seed", s.at("seed")}, {"overrides", s.value("overrides", json())},
             {"git_revision", s.at("git_revision")}};
  for (const auto& l : s.at("raster").at("lights")) id["passes"].push_back(l.at("passes").size());
  return id;
}

/// Rows [y0, y1) of `part` copied into `whole` (same layout: width x height x channels).
template <typename T>
void copyRows(std::vector<T>& whole, const std::vector<T>& part, std::size_t rowValues, int y0, int y1) {
  std::copy(part.begin() + static_cast<std::ptrdiff_t>(y0 * rowValues),
            part.begin() + static_cast<std::ptrdiff_t>(y1 * rowValues),
            whole.begin() + static_cast<std::ptrdiff_t>(y0 * rowValues));
}

}  // namespace

void mergeRenderBands(const std::vector<std::filesystem::path>& dirs, const std::filesystem::path& out) {
  if (dirs.empty()) inputError("merge: give the band folders of one render");
  std::vector<Band> bands;
  for (const auto& d : dirs) {
    Band b;
    b.dir = d;
    const auto sp = d / "stats.json";
    std::error_code ec;
    if (!std::filesystem::exists(sp, ec)) fileError(sp.string(), "", "not a finished render folder (no stats.json)");
    try {
      b.stats = json::parse(readBytes(sp));
      const json& sh = b.stats.at("shard");
      b.index = sh.at("index").get<int>();
      b.count = sh.at("count").get<int>();
      b.y0 = sh.at("rows").at(0).get<int>();
      b.y1 = sh.at("rows").at(1).get<int>();
    } catch (const json::exception&) {
      fileError(sp.string(), "/shard", "not a band of a render split into shards of rows");
    }
    bands.push_back(std::move(b));
  }
  std::sort(bands.begin(), bands.end(), [](const Band& a, const Band& b) { return a.index < b.index; });
  const int n = bands.front().count;
  const json id = identity(bands.front().stats);
  const int width = bands.front().stats.at("resolution").at(0).get<int>();
  const int height = bands.front().stats.at("resolution").at(1).get<int>();
  if (static_cast<int>(bands.size()) != n)
    inputError("merge: the render has ", n, " bands, ", bands.size(), " folders given");
  for (int i = 0; i < n; ++i) {
    const Band& b = bands[i];
    if (b.index != i) fileError((b.dir / "stats.json").string(), "/shard/index", "band ", i, " is missing or given twice");
    if (b.count != n || identity(b.stats) != id)
      fileError((b.dir / "stats.json").string(), "", "a band of another render (scene, algorithm, settings or "
                                                      "build differ from ", bands.front().dir.string(), ")");
    if (b.y0 != (i == 0 ? 0 : bands[i - 1].y1) || (i == n - 1 && b.y1 != height))
      fileError((b.dir / "stats.json").string(), "/shard/rows", "the bands' rows do not tile the image");
  }
  prepareOutputDir(out);

  // Images: every file of the first band, rows from their bands.
  std::vector<std::string> files;
  for (const char* name : {"visibility.exr", "position.exr", "normal.exr", "aovs.exr"}) {
    if (!std::filesystem::exists(bands.front().dir / name)) continue;
    FloatImage whole = readImage(bands.front().dir / name);
    if (whole.width != width || whole.height != height)
      fileError((bands.front().dir / name).string(), "", "size differs from the render's");
    const std::size_t rowValues = static_cast<std::size_t>(width) * whole.channels.size();
    for (int i = 1; i < n; ++i) {
      const FloatImage part = readImage(bands[i].dir / name);
      if (part.channels != whole.channels || part.width != width || part.height != height)
        fileError((bands[i].dir / name).string(), "", "channels or size differ from the first band's");
      copyRows(whole.data, part.data, rowValues, bands[i].y0, bands[i].y1);
    }
    writeExr(out / name, width, height, whole.channels, whole.data);
    files.push_back(name);
  }
  {
    std::vector<std::uint8_t> whole(static_cast<std::size_t>(width) * height * 3);
    for (const Band& b : bands) {
      auto in = OIIO::ImageInput::open((b.dir / "image.png").string());
      if (!in) fileError((b.dir / "image.png").string(), "", "cannot read image");
      std::vector<std::uint8_t> part(whole.size());
      if (!in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, part.data()))
        fileError((b.dir / "image.png").string(), "", "cannot read image");
      copyRows(whole, part, static_cast<std::size_t>(width) * 3, b.y0, b.y1);
    }
    writePng(out / "image.png", width, height, whole);
    files.insert(files.begin(), "image.png");
  }
  if (std::filesystem::exists(bands.front().dir / "occlusion_masks.bin")) {
    // PNMBMASK v1: 8 bytes magic, u32 version, width, height, lights, samples,
    // words; then per light a u32 present flag and its words.
    std::string whole = readBytes(bands.front().dir / "occlusion_masks.bin");
    auto u32 = [](const std::string& s, std::size_t at) {
      std::uint32_t v;
      std::memcpy(&v, s.data() + at, 4);
      return v;
    };
    const std::uint32_t lights = u32(whole, 20), words = u32(whole, 28);
    const std::size_t rowBytes = static_cast<std::size_t>(width) * words * 8;
    for (int i = 1; i < n; ++i) {
      const std::string part = readBytes(bands[i].dir / "occlusion_masks.bin");
      if (part.size() != whole.size())
        fileError((bands[i].dir / "occlusion_masks.bin").string(), "", "size differs from the first band's");
      std::size_t at = 32;
      for (std::uint32_t l = 0; l < lights; ++l) {
        const bool present = u32(whole, at) != 0;
        at += 4;
        if (!present) continue;
        std::memcpy(whole.data() + at + bands[i].y0 * rowBytes, part.data() + at + bands[i].y0 * rowBytes,
                    (bands[i].y1 - bands[i].y0) * rowBytes);
        at += static_cast<std::size_t>(height) * rowBytes;
      }
    }
    writeTextFile(out / "occlusion_masks.bin", whole);
    files.push_back("occlusion_masks.bin");
  }

  // stats.json: the first band's, the band removed, the merged visibility's hash.
  json stats = bands.front().stats;
  stats.erase("shard");
  {
    const FloatImage vis = readImage(out / "visibility.exr");
    std::uint64_t h = kFnvOffset;
    for (std::size_t c = 0; c < vis.channels.size(); ++c) {
      const std::vector<float> plane = vis.channel(c);
      h = fnv1a64(plane.data(), plane.size() * sizeof(float), h);
    }
    std::ostringstream hs;
    hs << std::hex << h;
    stats["visibility_hash"] = "fnv1a64:" + hs.str();
  }
  json perBand = json::array();
  for (const Band& b : bands) {
    json e = {{"folder", std::filesystem::absolute(b.dir).lexically_normal().string()}, {"rows", {b.y0, b.y1}}};
    // (render --reproducible writes no timings, and its counters without times)
    if (b.stats.contains("timings_ms")) e["timings_ms"] = b.stats.at("timings_ms");
    e["algorithm_counters"] = b.stats.at("algorithm_counters");
    perBand.push_back(std::move(e));
  }
  stats["merged_from"] = perBand;
  files.push_back("stats.json");
  stats["outputs"] = files;
  writeTextFile(out / "stats.json", stats.dump(2) + "\n");
}

}  // namespace penumbra
