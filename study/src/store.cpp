#include "penumbra/study/store.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>

#include <cstring>
#include <fstream>
#include <span>
#include <sstream>

#include <zlib.h>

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

/// Planes of one element type, deflated: header "PNMBZPLN", width, height, plane
/// count, element size, deflated size; then one zlib stream of the planes one after
/// another. The cache's visibility and region planes: an OpenEXR file of one 640 x 480
/// plane took 10-20 ms to write through OpenImageIO, zlib at level 1 takes about 4 ms
/// for about the same size (visibility is mostly runs of 0 and 1), and a reader
/// checks every size before it trusts one.
template <typename T>
std::string deflatePlanes(int w, int h, const std::vector<std::span<const T>>& planes) {
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  std::string raw;
  raw.reserve(n * planes.size() * sizeof(T));
  for (const std::span<const T> p : planes) {
    PENUMBRA_CHECK(p.size() == n, "plane ", p.size(), " for ", w, "x", h);
    raw.append(reinterpret_cast<const char*>(p.data()), n * sizeof(T));
  }
  uLongf packed = compressBound(static_cast<uLong>(raw.size()));
  std::string out(48 + packed, '\0');
  const int rc = compress2(reinterpret_cast<Bytef*>(out.data() + 48), &packed,
                           reinterpret_cast<const Bytef*>(raw.data()), static_cast<uLong>(raw.size()), 1);
  PENUMBRA_CHECK(rc == Z_OK, "zlib compress2 returned ", rc, " for ", raw.size(), " bytes");
  out.resize(48 + packed);
  const std::uint64_t head[5] = {static_cast<std::uint64_t>(w), static_cast<std::uint64_t>(h), planes.size(),
                                 sizeof(T), static_cast<std::uint64_t>(packed)};
  std::memcpy(out.data(), "PNMBZPLN", 8);
  std::memcpy(out.data() + 8, head, sizeof head);
  return out;
}

/// The planes of `p`. `w`, `h` and `count` are what the caller expects (0: any; then
/// they receive the file's). Every size is checked before anything is allocated: a
/// damaged header cannot ask for more than zlib's largest expansion (1032:1) of the
/// bytes actually present.
template <typename T>
std::vector<std::vector<T>> inflatePlanes(const std::filesystem::path& p, int& w, int& h, std::size_t count) {
  const std::string bytes = readBytes(p);
  std::uint64_t head[5] = {};
  if (bytes.size() < 48 || bytes.compare(0, 8, "PNMBZPLN") != 0) fileError(p.string(), "", "corrupt planes file");
  std::memcpy(head, bytes.data() + 8, sizeof head);
  const std::uint64_t n = head[0] * head[1];
  if (head[0] == 0 || head[1] == 0 || head[0] > 65536 || head[1] > 65536 || head[2] > 4096 || head[3] != sizeof(T) ||
      bytes.size() != 48 + head[4] || n * head[2] * sizeof(T) > head[4] * 1032 + 64)
    fileError(p.string(), "", "corrupt planes file (header)");
  if ((w > 0 && head[0] != static_cast<std::uint64_t>(w)) || (h > 0 && head[1] != static_cast<std::uint64_t>(h)) ||
      (count > 0 && head[2] != count))
    fileError(p.string(), "", "corrupt planes file: ", head[2], " planes of ", head[0], " x ", head[1], " where ",
              count > 0 ? std::to_string(count) : std::string("some"), " of ", w > 0 ? std::to_string(w) : std::string("?"),
              " x ", h > 0 ? std::to_string(h) : std::string("?"), " belong");
  std::vector<T> raw(n * head[2]);
  uLongf size = static_cast<uLongf>(raw.size() * sizeof(T));
  if (uncompress(reinterpret_cast<Bytef*>(raw.data()), &size, reinterpret_cast<const Bytef*>(bytes.data() + 48),
                 static_cast<uLong>(head[4])) != Z_OK ||
      size != raw.size() * sizeof(T))
    fileError(p.string(), "", "corrupt planes file (data)");
  w = static_cast<int>(head[0]);
  h = static_cast<int>(head[1]);
  std::vector<std::vector<T>> planes(head[2]);
  for (std::uint64_t k = 0; k < head[2]; ++k)
    planes[k].assign(raw.begin() + static_cast<std::ptrdiff_t>(k * n), raw.begin() + static_cast<std::ptrdiff_t>((k + 1) * n));
  return planes;
}

/// The one plane of `p`, which must be `w` x `h`.
std::vector<std::uint8_t> inflateMask(const std::filesystem::path& p, int w, int h) {
  return std::move(inflatePlanes<std::uint8_t>(p, w, h, 1)[0]);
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
    const int lights = readJson(d / "truth.json").at("lights").get<int>();
    TruthData t;
    t.visibility = inflatePlanes<float>(d / "visibility.bin", t.width, t.height, static_cast<std::size_t>(lights));
    t.covered = inflateMask(d / "covered.bin", t.width, t.height);
    return t;
  }

  TruthData loadTruth(const std::string& key, bool withMasks) override {
    const auto d = dir_ / "truths" / key;
    TruthData t = loadTruthVisibility(key);
    const std::size_t lights = t.visibility.size();
    const auto wp = d / "weights.bin";
    t.weights = planesFrom(readBytes(wp), wp, t.width, t.height);
    if (t.weights.size() != lights) fileError(wp.string(), "", "corrupt planes file (lights)");
    t.masks.resize(lights);
    for (std::size_t l = 0; l < lights && withMasks; ++l) {
      const auto mp = d / (channelName("masks_L", l) + ".bin");
      if (exists(mp)) t.masks[l] = masksFrom(readBytes(mp), mp);
    }
    if (exists(d / "receiver.bin")) t.receiver = inflateMask(d / "receiver.bin", t.width, t.height);
    if (exists(d / "overlap.bin")) t.overlap = inflatePlanes<std::uint8_t>(d / "overlap.bin", t.width, t.height, lights);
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
      std::vector<std::span<const float>> vis(t.visibility.begin(), t.visibility.end());
      writeTextFile(d / "visibility.bin", deflatePlanes(t.width, t.height, vis));
      writeTextFile(d / "covered.bin", deflatePlanes<std::uint8_t>(t.width, t.height, {t.covered}));
      std::vector<const std::vector<float>*> planes;
      for (std::size_t l = 0; l < nl; ++l) planes.push_back(&t.weights[l]);
      writeTextFile(d / "weights.bin", planesBytes(t.width, t.height, planes));
      bool masksStored = false;
      for (std::size_t l = 0; l < t.masks.size() && withMasks; ++l)
        if (!t.masks[l].empty()) {
          writeTextFile(d / (channelName("masks_L", l) + ".bin"), masksBytes(t.masks[l]));
          masksStored = true;
        }
      if (!t.receiver.empty())
        writeTextFile(d / "receiver.bin", deflatePlanes<std::uint8_t>(t.width, t.height, {t.receiver}));
      if (!t.overlap.empty()) {
        const std::vector<std::span<const std::uint8_t>> o(t.overlap.begin(), t.overlap.end());
        writeTextFile(d / "overlap.bin", deflatePlanes(t.width, t.height, o));
      }
      json m = meta;
      m["lights"] = nl;
      m["masks_stored"] = masksStored;
      writeTextFile(d / "truth.json", m.dump(2) + "\n");  // last: marks the entry complete
    });
  }

  /// A render whose visibility is its truth's (saveRender) counts only while that
  /// truth is stored: otherwise it is rendered again.
  bool hasRender(const std::string& key) override {
    const auto d = dir_ / "renders" / key;
    if (!exists(d / "render.json")) return false;
    if (exists(d / "visibility.bin")) return true;
    const std::string truth = truthOfRender(d);
    return !truth.empty() && hasTruth(truth);
  }

  StoredRender loadRender(const std::string& key) override {
    const auto d = dir_ / "renders" / key;
    StoredRender r;
    r.meta = readJson(d / "render.json");
    int w = r.meta.value("width", 0), h = r.meta.value("height", 0);
    const std::size_t lights = r.meta.contains("lights") && r.meta["lights"].is_array() ? r.meta["lights"].size() : 0;
    if (exists(d / "visibility.bin")) {
      r.visibility = inflatePlanes<float>(d / "visibility.bin", w, h, lights);
    } else {
      const std::string truth = truthOfRender(d);
      if (truth.empty() || !hasTruth(truth))
        fileError((d / "render.json").string(), "/visibility_in_truth",
                  truth.empty() ? "no visibility.bin beside it and no truth key" : "its truth entry is missing: " + truth);
      r.visibility = inflatePlanes<float>(dir_ / "truths" / truth / "visibility.bin", w, h, lights);
    }
    r.meta.erase("visibility_in_truth");  // where the planes are, not what the render is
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
      if (!meta.contains("visibility_in_truth")) {
        std::vector<std::span<const float>> planes;
        for (const auto& L : f.lights) planes.emplace_back(L.visibility);
        writeTextFile(d / "visibility.bin", deflatePlanes(f.view.width, f.view.height, planes));
      }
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
  /// render.json's "visibility_in_truth" when it is a truth key (hex digits), else "".
  static std::string truthOfRender(const std::filesystem::path& d) {
    const json m = readJson(d / "render.json");
    const auto t = m.find("visibility_in_truth");
    if (t == m.end() || !t->is_string()) return "";
    const std::string k = t->get<std::string>();
    const bool hex = !k.empty() && std::all_of(k.begin(), k.end(), [](char c) {
      return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
    });
    return hex ? k : "";
  }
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
    r.meta.erase("visibility_in_truth");  // kept here with the render's own planes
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
