#include "penumbra/study/store.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>

#include <cstring>
#include <fstream>
#include <sstream>

#include "penumbra/core/error.h"
#include "penumbra/study/outputs.h"

namespace penumbra {

namespace {

using nlohmann::json;

/// "<prefix><index>", built up (GCC 12 -Wrestrict false positive on "V" + ..., PR 105329).
std::string channelName(const char* prefix, std::size_t index) {
  std::string s = prefix;
  s += std::to_string(index);
  return s;
}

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

/// Temporaries are named `.tmp-<host>-<pid>-<name>`, so that a run can tell its own
/// host's dead processes' leftovers (removed) from the work in flight of other
/// shards on this host or elsewhere (kept; another host's are removed only when a
/// day old).
std::string hostName() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "host";
  std::string h = buf;
  for (char& c : h)
    if (c == '-' || c == '/') c = '_';
  return h;
}

std::string tempPrefix() { return ".tmp-" + hostName() + "-" + std::to_string(::getpid()) + "-"; }

/// Writes `bytes` to `path` through a temporary and a rename; checks every step.
void atomicWrite(const std::filesystem::path& path, const std::string& bytes) {
  const std::filesystem::path tmp = path.parent_path() / (tempPrefix() + path.filename().string());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    f.flush();
    if (!f) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      inputError(path.string(), ": cannot write the study store's file (disk full?)");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    inputError(path.string(), ": cannot move the finished file into place: ", ec.message());
  }
}

/// Writes an entry's files into a temporary sibling, then renames it into place.
/// Shards of a study may write the same entry at once on a shared filesystem: the
/// first complete one (with its `marker` file) wins and is never replaced, since
/// equal keys mean equal content.
template <typename Fn>
void writeEntry(const std::filesystem::path& finalDir, const char* marker, Fn&& fill) {
  const std::filesystem::path tmp = finalDir.parent_path() / (tempPrefix() + finalDir.filename().string());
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
  if (std::filesystem::exists(finalDir / marker, ec)) {  // another process finished it first
    std::filesystem::remove_all(tmp, ec);
    return;
  }
  std::filesystem::remove_all(finalDir, ec);  // an incomplete entry (left by hand): replace it
  std::filesystem::rename(tmp, finalDir, ec);
  if (ec) {
    std::error_code ec2;
    std::filesystem::remove_all(tmp, ec2);
    if (std::filesystem::exists(finalDir / marker, ec2)) return;  // lost a race to an identical entry
    inputError(finalDir.string(), ": cannot move the finished entry into place: ", ec.message());
  }
}

void removeTemporaries(const std::filesystem::path& dir) {
  std::error_code ec;
  const std::string host = hostName();
  const auto now = std::filesystem::file_time_type::clock::now();
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(".tmp-", 0) != 0) continue;
    // .tmp-<host>-<pid>-<rest>
    const std::string rest = name.substr(5);
    const auto dash = rest.find('-');
    const std::string h = dash == std::string::npos ? "" : rest.substr(0, dash);
    const long pid = dash == std::string::npos ? 0 : std::strtol(rest.c_str() + dash + 1, nullptr, 10);
    bool stale;
    if (h == host && pid > 0) {
      stale = ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH;  // that process is gone
    } else {
      std::error_code tec;
      const auto age = now - std::filesystem::last_write_time(e.path(), tec);
      stale = !tec && age > std::chrono::hours(24);
    }
    if (stale) std::filesystem::remove_all(e.path(), ec);
  }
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

/// Float planes as raw bytes after a header ("PNMBFLTS", width, height, planes):
/// cache data no viewer reads, written at memory speed (an uncompressed EXR took
/// 10 ms for one 640 x 480 plane, zip three times that for 10% less).
std::string planesBytes(int w, int h, const std::vector<const std::vector<float>*>& planes) {
  std::string out = "PNMBFLTS";
  auto put = [&](std::uint64_t v) { out.append(reinterpret_cast<const char*>(&v), 8); };
  put(static_cast<std::uint64_t>(w));
  put(static_cast<std::uint64_t>(h));
  put(planes.size());
  for (const std::vector<float>* p : planes) {
    PENUMBRA_CHECK(p->size() == static_cast<std::size_t>(w) * h, "plane ", p->size(), " for ", w, "x", h);
    out.append(reinterpret_cast<const char*>(p->data()), p->size() * sizeof(float));
  }
  return out;
}

std::vector<std::vector<float>> planesFrom(const std::string& bytes, const std::filesystem::path& p, int w, int h) {
  if (bytes.size() < 32 || bytes.compare(0, 8, "PNMBFLTS") != 0) fileError(p.string(), "", "corrupt planes file");
  std::uint64_t v[3];
  std::memcpy(v, bytes.data() + 8, 24);
  const std::uint64_t n = static_cast<std::uint64_t>(w) * static_cast<std::uint64_t>(h);
  if (v[0] != static_cast<std::uint64_t>(w) || v[1] != static_cast<std::uint64_t>(h) || v[2] > 4096 ||
      bytes.size() != 32 + v[2] * n * sizeof(float))
    fileError(p.string(), "", "corrupt planes file (size)");
  std::vector<std::vector<float>> planes(v[2], std::vector<float>(n));
  for (std::uint64_t k = 0; k < v[2]; ++k)
    std::memcpy(planes[k].data(), bytes.data() + 32 + k * n * sizeof(float), n * sizeof(float));
  return planes;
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
  bool hasTruthMasks(const std::string& key) override {
    const auto p = dir_ / "truths" / key / "truth.json";
    return exists(p) && readJson(p).value("masks_stored", false);
  }

  TruthData loadTruthVisibility(const std::string& key) override {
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
    return t;
  }

  TruthData loadTruth(const std::string& key, bool withMasks) override {
    const auto d = dir_ / "truths" / key;
    const int lights = readJson(d / "truth.json").at("lights").get<int>();
    TruthData t = loadTruthVisibility(key);
    const auto wp = d / "weights.bin";
    t.weights = planesFrom(readBytes(wp), wp, t.width, t.height);
    if (t.weights.size() != static_cast<std::size_t>(lights)) fileError(wp.string(), "", "corrupt planes file (lights)");
    t.masks.resize(lights);
    for (int l = 0; l < lights && withMasks; ++l) {
      const auto mp = d / (channelName("masks_L", l) + ".bin");
      if (exists(mp)) t.masks[l] = masksFrom(readBytes(mp), mp);
    }
    if (exists(d / "receiver.exr")) {
      const std::vector<float> plane = readImage(d / "receiver.exr").channel(0);
      t.receiver.resize(plane.size());
      for (std::size_t i = 0; i < plane.size(); ++i) t.receiver[i] = plane[i] > 0.5f ? 1 : 0;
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

  void saveTruth(const std::string& key, const TruthData& t, const json& meta, bool withMasks) override {
    const auto entry = dir_ / "truths" / key;
    if (withMasks && exists(entry / "truth.json") && !hasTruthMasks(key)) {
      // Stored before without masks: add them, then mark them in truth.json (each
      // file atomic; truth.json last, so an interrupted addition leaves it unmarked).
      json m = readJson(entry / "truth.json");
      bool stored = false;
      for (std::size_t l = 0; l < t.masks.size(); ++l)
        if (!t.masks[l].empty()) {
          writeTextFile(entry / (channelName("masks_L", l) + ".bin"), masksBytes(t.masks[l]));
          stored = true;
        }
      m["masks_stored"] = stored;
      writeTextFile(entry / "truth.json", m.dump(2) + "\n");
      return;
    }
    writeEntry(dir_ / "truths" / key, "truth.json", [&](const std::filesystem::path& d) {
      const std::size_t nl = t.visibility.size();
      std::vector<std::string> names;
      std::vector<const std::vector<float>*> planes;
      for (std::size_t l = 0; l < nl; ++l) {
        names.push_back(channelName("V", l));
        planes.push_back(&t.visibility[l]);
      }
      std::vector<float> cov(t.covered.begin(), t.covered.end());
      names.push_back("covered");
      planes.push_back(&cov);
      writePlanes(d / "visibility.exr", t.width, t.height, names, planes);
      planes.clear();
      for (std::size_t l = 0; l < nl; ++l) planes.push_back(&t.weights[l]);
      writeTextFile(d / "weights.bin", planesBytes(t.width, t.height, planes));
      bool masksStored = false;
      for (std::size_t l = 0; l < t.masks.size() && withMasks; ++l)
        if (!t.masks[l].empty()) {
          writeTextFile(d / (channelName("masks_L", l) + ".bin"), masksBytes(t.masks[l]));
          masksStored = true;
        }
      if (!t.receiver.empty()) {
        const std::vector<float> rec(t.receiver.begin(), t.receiver.end());
        writePlanes(d / "receiver.exr", t.width, t.height, {"receiver"}, {&rec});
      }
      if (!t.overlap.empty()) {
        std::vector<std::vector<float>> o;
        names.clear();
        planes.clear();
        for (std::size_t l = 0; l < t.overlap.size(); ++l) o.emplace_back(t.overlap[l].begin(), t.overlap[l].end());
        for (std::size_t l = 0; l < o.size(); ++l) {
          names.push_back(channelName("O", l));
          planes.push_back(&o[l]);
        }
        writePlanes(d / "overlap.exr", t.width, t.height, names, planes);
      }
      json m = meta;
      m["lights"] = nl;
      m["masks_stored"] = masksStored;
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
    if (exists(d / "image.png")) r.image = d / "image.png";
    if (exists(d / "aovs.exr")) r.aovs = d / "aovs.exr";
    return r;
  }

  bool hasRenderImages(const std::string& key) override {
    const auto d = dir_ / "renders" / key;
    return exists(d / "render.json") && exists(d / "image.png");
  }

  void saveRender(const std::string& key, const RunResult&, const FrameOutput& f, const json& meta,
                  bool withImages) override {
    const auto entry = dir_ / "renders" / key;
    if (exists(entry / "render.json")) {
      // Stored before; add the images if this save has them and the entry has not.
      // Each file is written atomically; image.png, written last, marks them complete.
      if (withImages && !exists(entry / "image.png")) writeImages(entry, f);
      return;
    }
    writeEntry(entry, "render.json", [&](const std::filesystem::path& d) {
      const int w = f.view.width, h = f.view.height;
      std::vector<std::string> names;
      std::vector<const std::vector<float>*> planes;
      for (std::size_t l = 0; l < f.lights.size(); ++l) {
        names.push_back(channelName("V", l));
        planes.push_back(&f.lights[l].visibility);
      }
      writePlanes(d / "visibility.exr", w, h, names, planes);
      if (withImages) writeImages(d, f);
      writeTextFile(d / "render.json", meta.dump(2) + "\n");  // last
    });
  }

  std::optional<json> loadCell(const std::string& key) override {
    const auto p = dir_ / "cells" / (key + ".json");
    if (!exists(p)) return std::nullopt;
    return readJson(p);
  }

  void saveCell(const std::string& key, const json& cell) override {
    atomicWrite(dir_ / "cells" / (key + ".json"), cell.dump(2) + "\n");
  }

 private:
  static void writeImages(const std::filesystem::path& d, const FrameOutput& f) {
    (void)writeAovs(d / "aovs.exr", f);
    writePng(d / "image.png", f.view.width, f.view.height, toneMap(f));
  }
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
  TruthData loadTruthVisibility(const std::string& key) override { return truths_.at(key); }
  bool hasTruthMasks(const std::string& key) override { return hasTruth(key); }
  void saveTruth(const std::string& key, const TruthData& t, const json&, bool) override { truths_[key] = t; }
  bool hasRender(const std::string& key) override { return renders_.count(key) != 0; }
  StoredRender loadRender(const std::string& key) override { return renders_.at(key); }
  bool hasRenderImages(const std::string& key) override { return hasRender(key); }
  void saveRender(const std::string& key, const RunResult& run, const FrameOutput&, const json& meta, bool) override {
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
