#include "penumbra/study/store.h"

#include <unistd.h>

#include <cstring>
#include <fstream>
#include <sstream>

#include "penumbra/core/error.h"
#include "penumbra/study/outputs.h"

namespace penumbra {

namespace {

using nlohmann::json;

/// Planes (one per channel) into one interleaved EXR.
void writePlanes(const std::filesystem::path& path, int w, int h, const std::vector<std::string>& names,
                 const std::vector<const std::vector<float>*>& planes) {
  const std::size_t n = static_cast<std::size_t>(w) * h, nc = planes.size();
  std::vector<float> data(n * nc);
  for (std::size_t c = 0; c < nc; ++c)
    for (std::size_t i = 0; i < n; ++i) data[i * nc + c] = (*planes[c])[i];
  writeExr(path, w, h, names, data);
}

std::string readBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) fileError(p.string(), "", "cannot read the study store's file (is the output directory intact?)");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

json readJson(const std::filesystem::path& p) {
  try {
    return json::parse(readBytes(p));
  } catch (const json::exception& e) {
    fileError(p.string(), "", "corrupt study store entry: ", e.what());
  }
}

/// Writes an entry's files into a temporary sibling, then renames it into place.
template <typename Fn>
void writeEntry(const std::filesystem::path& finalDir, Fn&& fill) {
  const std::filesystem::path tmp =
      finalDir.parent_path() / (".tmp-" + std::to_string(::getpid()) + "-" + finalDir.filename().string());
  std::error_code ec;
  std::filesystem::remove_all(tmp, ec);
  std::filesystem::create_directories(tmp, ec);
  if (ec) inputError(tmp.string(), ": cannot create a directory in the study's output: ", ec.message());
  try {
    fill(tmp);
  } catch (...) {
    std::filesystem::remove_all(tmp, ec);
    throw;
  }
  std::filesystem::remove_all(finalDir, ec);  // a stale entry of the same key (e.g. one left incomplete by hand)
  std::filesystem::rename(tmp, finalDir, ec);
  if (ec) {
    std::filesystem::remove_all(tmp, ec);
    inputError(finalDir.string(), ": cannot move the finished entry into place: ", ec.message());
  }
}

void removeTemporaries(const std::filesystem::path& dir) {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.path().filename().string().rfind(".tmp-", 0) == 0) std::filesystem::remove_all(e.path(), ec);
}

std::string masksBytes(const SampleMasks& m) {
  std::string out = "PNMBMASK";
  auto put = [&](std::uint64_t v) { out.append(reinterpret_cast<const char*>(&v), 8); };
  put(static_cast<std::uint64_t>(m.width));
  put(static_cast<std::uint64_t>(m.height));
  put(static_cast<std::uint64_t>(m.samples));
  put(m.sampleSet);
  out.append(reinterpret_cast<const char*>(m.bits.data()), m.bits.size() * 8);
  return out;
}

SampleMasks masksFrom(const std::string& bytes, const std::filesystem::path& p) {
  SampleMasks m;
  if (bytes.size() < 40 || bytes.compare(0, 8, "PNMBMASK") != 0) fileError(p.string(), "", "corrupt mask file");
  std::uint64_t v[4];
  std::memcpy(v, bytes.data() + 8, 32);
  m.resize(static_cast<int>(v[0]), static_cast<int>(v[1]), static_cast<int>(v[2]));
  m.sampleSet = v[3];
  if (bytes.size() != 40 + m.bits.size() * 8) fileError(p.string(), "", "corrupt mask file (size)");
  std::memcpy(m.bits.data(), bytes.data() + 40, m.bits.size() * 8);
  return m;
}

class DiskStore final : public StudyStore {
 public:
  explicit DiskStore(std::filesystem::path dir) : dir_(std::move(dir)) {
    for (const char* sub : {"truths", "renders", "cells"}) {
      std::error_code ec;
      std::filesystem::create_directories(dir_ / sub, ec);
      if (ec) inputError((dir_ / sub).string(), ": cannot create the study's output directory: ", ec.message());
      removeTemporaries(dir_ / sub);
    }
  }

  std::filesystem::path directory() const override { return dir_; }

  bool hasTruth(const std::string& key) override { return exists(dir_ / "truths" / key / "truth.json"); }

  TruthData loadTruth(const std::string& key, bool withMasks) override {
    const auto d = dir_ / "truths" / key;
    const json meta = readJson(d / "truth.json");
    const int lights = meta.at("lights").get<int>();
    TruthData t;
    const FloatImage vis = readImage(d / "visibility.exr");
    t.width = vis.width;
    t.height = vis.height;
    for (int l = 0; l < lights; ++l) t.visibility.push_back(vis.channel(static_cast<std::size_t>(l)));
    const std::vector<float> cov = vis.channel(static_cast<std::size_t>(lights));
    t.covered.resize(cov.size());
    for (std::size_t i = 0; i < cov.size(); ++i) t.covered[i] = cov[i] > 0.5f ? 1 : 0;
    const FloatImage w = readImage(d / "weights.exr");
    for (int l = 0; l < lights; ++l) t.weights.push_back(w.channel(static_cast<std::size_t>(l)));
    t.masks.resize(lights);
    for (int l = 0; l < lights && withMasks; ++l) {
      const auto mp = d / ("masks_L" + std::to_string(l) + ".bin");
      if (exists(mp)) t.masks[l] = masksFrom(readBytes(mp), mp);
    }
    if (exists(d / "overlap.exr")) {
      const FloatImage o = readImage(d / "overlap.exr");
      for (int l = 0; l < lights; ++l) {
        const std::vector<float> plane = o.channel(static_cast<std::size_t>(l));
        std::vector<std::uint8_t> m(plane.size());
        for (std::size_t i = 0; i < plane.size(); ++i) m[i] = plane[i] > 0.5f ? 1 : 0;
        t.overlap.push_back(std::move(m));
      }
    }
    return t;
  }

  void saveTruth(const std::string& key, const TruthData& t, const json& meta) override {
    writeEntry(dir_ / "truths" / key, [&](const std::filesystem::path& d) {
      const std::size_t nl = t.visibility.size();
      std::vector<std::string> names;
      std::vector<const std::vector<float>*> planes;
      for (std::size_t l = 0; l < nl; ++l) {
        names.push_back("V" + std::to_string(l));
        planes.push_back(&t.visibility[l]);
      }
      std::vector<float> cov(t.covered.begin(), t.covered.end());
      names.push_back("covered");
      planes.push_back(&cov);
      writePlanes(d / "visibility.exr", t.width, t.height, names, planes);
      names.clear();
      planes.clear();
      for (std::size_t l = 0; l < nl; ++l) {
        names.push_back("W" + std::to_string(l));
        planes.push_back(&t.weights[l]);
      }
      writePlanes(d / "weights.exr", t.width, t.height, names, planes);
      for (std::size_t l = 0; l < t.masks.size(); ++l)
        if (!t.masks[l].empty()) writeTextFile(d / ("masks_L" + std::to_string(l) + ".bin"), masksBytes(t.masks[l]));
      if (!t.overlap.empty()) {
        std::vector<std::vector<float>> o;
        names.clear();
        planes.clear();
        for (std::size_t l = 0; l < t.overlap.size(); ++l) o.emplace_back(t.overlap[l].begin(), t.overlap[l].end());
        for (std::size_t l = 0; l < o.size(); ++l) {
          names.push_back("O" + std::to_string(l));
          planes.push_back(&o[l]);
        }
        writePlanes(d / "overlap.exr", t.width, t.height, names, planes);
      }
      json m = meta;
      m["lights"] = nl;
      writeTextFile(d / "truth.json", m.dump(2) + "\n");  // last: marks the entry complete
    });
  }

  bool hasRender(const std::string& key) override { return exists(dir_ / "renders" / key / "render.json"); }

  StoredRender loadRender(const std::string& key) override {
    const auto d = dir_ / "renders" / key;
    StoredRender r;
    r.meta = readJson(d / "render.json");
    const FloatImage vis = readImage(d / "visibility.exr");
    for (std::size_t c = 0; c < vis.channels.size(); ++c) r.visibility.push_back(vis.channel(c));
    r.image = d / "image.png";
    if (exists(d / "aovs.exr")) r.aovs = d / "aovs.exr";
    return r;
  }

  void saveRender(const std::string& key, const RunResult&, const FrameOutput& f, const json& meta) override {
    writeEntry(dir_ / "renders" / key, [&](const std::filesystem::path& d) {
      const int w = f.view.width, h = f.view.height;
      writePng(d / "image.png", w, h, toneMap(f));
      std::vector<std::string> names;
      std::vector<const std::vector<float>*> planes;
      for (std::size_t l = 0; l < f.lights.size(); ++l) {
        names.push_back("V" + std::to_string(l));
        planes.push_back(&f.lights[l].visibility);
      }
      writePlanes(d / "visibility.exr", w, h, names, planes);
      (void)writeAovs(d / "aovs.exr", f);
      writeTextFile(d / "render.json", meta.dump(2) + "\n");  // last
    });
  }

  std::optional<json> loadCell(const std::string& key) override {
    const auto p = dir_ / "cells" / (key + ".json");
    if (!exists(p)) return std::nullopt;
    return readJson(p);
  }

  void saveCell(const std::string& key, const json& cell) override {
    writeTextFile(dir_ / "cells" / (key + ".json"), cell.dump(2) + "\n");  // atomic (temporary + rename)
  }

 private:
  static bool exists(const std::filesystem::path& p) {
    std::error_code ec;
    return std::filesystem::exists(p, ec);
  }
  std::filesystem::path dir_;
};

class MemoryStore final : public StudyStore {
 public:
  bool hasTruth(const std::string& key) override { return truths_.count(key) != 0; }
  TruthData loadTruth(const std::string& key, bool) override { return truths_.at(key); }
  void saveTruth(const std::string& key, const TruthData& t, const json&) override { truths_[key] = t; }
  bool hasRender(const std::string& key) override { return renders_.count(key) != 0; }
  StoredRender loadRender(const std::string& key) override { return renders_.at(key); }
  void saveRender(const std::string& key, const RunResult& run, const FrameOutput&, const json& meta) override {
    StoredRender r;
    r.meta = meta;
    for (const LightRun& l : run.lights) r.visibility.push_back(l.visibility);
    renders_[key] = std::move(r);
  }
  std::optional<json> loadCell(const std::string& key) override {
    auto it = cells_.find(key);
    if (it == cells_.end()) return std::nullopt;
    return it->second;
  }
  void saveCell(const std::string& key, const json& cell) override { cells_[key] = cell; }

 private:
  std::map<std::string, TruthData> truths_;
  std::map<std::string, StoredRender> renders_;
  std::map<std::string, json> cells_;
};

}  // namespace

std::unique_ptr<StudyStore> openDiskStore(const std::filesystem::path& dir) { return std::make_unique<DiskStore>(dir); }
std::unique_ptr<StudyStore> makeMemoryStore() { return std::make_unique<MemoryStore>(); }

}  // namespace penumbra
