#include "penumbra/core/files.h"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

#include "penumbra/core/error.h"

namespace penumbra {

namespace fs = std::filesystem;

namespace {

std::atomic<std::uint64_t> g_counter{0};

std::string prefix() { return ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(g_counter++) + "-"; }

[[noreturn]] void cannotWrite(const fs::path& path, int err) {
  fileError(path.string(), "", "cannot write: ", std::strerror(err));
}

/// ".tmp-<digits>-..." -> pid, else 0.
long tempOwner(const std::string& name) {
  if (name.rfind(".tmp-", 0) != 0) return 0;
  long pid = 0;
  std::size_t i = 5;
  for (; i < name.size() && name[i] >= '0' && name[i] <= '9'; ++i) {
    pid = pid * 10 + (name[i] - '0');
    if (pid > 1L << 30) return 0;
  }
  if (i == 5 || i >= name.size() || name[i] != '-') return 0;
  return pid;
}

bool processAlive(long pid) { return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM; }

/// File names Penumbra versions without the marker wrote into output directories.
bool isLegacyOutputFile(const std::string& n) {
  static const char* known[] = {"image.png",   "visibility.exr", "position.exr", "normal.exr", "stats.json",
                                "occlusion_masks.bin", "metrics.csv", "metrics.json", "sheet.png", "error.png"};
  for (const char* k : known)
    if (n == k) return true;
  if (n.rfind("error_L", 0) == 0 && n.size() > 11 && n.compare(n.size() - 4, 4, ".png") == 0) return true;
  return n.rfind(".tmp-", 0) == 0;
}

/// Only Penumbra's file names, in subdirectories too (compare's truth/, <id>/, frame_NNNN/).
bool onlyLegacyOutput(const fs::path& dir, int depth) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string n = it->path().filename().string();
    const auto st = it->symlink_status(ec);
    if (ec) return false;
    if (fs::is_directory(st)) {
      if (depth >= 3 || !onlyLegacyOutput(it->path(), depth + 1)) return false;
    } else if (!fs::is_regular_file(st) || !isLegacyOutputFile(n)) {
      return false;
    }
  }
  return !ec;
}

bool replaceable(const fs::path& dir) {
  std::error_code ec;
  if (fs::is_empty(dir, ec) && !ec) return true;
  if (fs::exists(dir / kOutputMarker, ec)) return true;
  const bool legacyTop = fs::is_regular_file(dir / "stats.json", ec) || fs::is_regular_file(dir / "metrics.json", ec);
  return legacyTop && onlyLegacyOutput(dir, 0);
}

void writeAll(int fd, const unsigned char* p, std::size_t n, const fs::path& target) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, std::min<std::size_t>(n, std::size_t(1) << 30));
    if (w < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      cannotWrite(target, err);
    }
    if (w == 0) {
      ::close(fd);
      cannotWrite(target, EIO);
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
}

}  // namespace

bool containsWorkingDirectory(const fs::path& dir) {
  std::error_code ec;
  const fs::path cwd = fs::weakly_canonical(fs::current_path(ec), ec);
  const fs::path canon = fs::weakly_canonical(fs::absolute(dir, ec), ec);
  const fs::path rel = cwd.lexically_relative(canon);
  return !rel.empty() && *rel.begin() != "..";
}

fs::path temporaryPathFor(const fs::path& path) { return path.parent_path() / (prefix() + path.filename().string()); }

AtomicFile::AtomicFile(fs::path target)
    : target_(std::move(target)), temp_(temporaryPathFor(target_)), registration_(temp_) {}

AtomicFile::~AtomicFile() { discard(); }

void AtomicFile::discard() noexcept {
  if (done_) return;
  done_ = true;
  ::unlink(temp_.c_str());
}

void AtomicFile::commit() {
  PENUMBRA_CHECK(!done_, "AtomicFile committed twice: ", target_.string());
  struct stat st {};
  if (::lstat(temp_.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
    const int err = errno ? errno : ENOENT;
    discard();
    cannotWrite(target_, err);
  }
  if (::rename(temp_.c_str(), target_.c_str()) != 0) {
    const int err = errno;
    discard();
    fileError(target_.string(), "", "cannot move the finished file into place: ", std::strerror(err));
  }
  done_ = true;
}

void writeFileAtomic(const fs::path& path, std::span<const unsigned char> data, Durability durability) {
  checkInterrupt();
  AtomicFile file(path);
  int fd = ::open(file.temporary().c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0 && errno == EEXIST) {
    // Only a dead process with our pid can have left this name: it is ours.
    ::unlink(file.temporary().c_str());
    fd = ::open(file.temporary().c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  }
  if (fd < 0) cannotWrite(path, errno);
  writeAll(fd, data.data(), data.size(), path);
  if (durability == Durability::Sync && ::fdatasync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    cannotWrite(path, err);
  }
  if (::close(fd) != 0) cannotWrite(path, errno);  // NFS and some file systems report ENOSPC here
  file.commit();
}

void writeFileAtomic(const fs::path& path, std::string_view data, Durability durability) {
  writeFileAtomic(path, std::span<const unsigned char>(reinterpret_cast<const unsigned char*>(data.data()), data.size()),
                  durability);
}

std::size_t removeStaleTemporaries(const fs::path& dir) {
  std::size_t removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const long pid = tempOwner(it->path().filename().string());
    if (pid <= 0 || pid == ::getpid() || processAlive(pid)) continue;
    std::error_code rec;
    if (fs::remove_all(it->path(), rec) > 0 && !rec) ++removed;
  }
  return removed;
}

bool isCompleteOutputDirectory(const fs::path& dir) {
  std::error_code ec;
  return fs::is_directory(dir, ec) && fs::is_regular_file(dir / kOutputMarker, ec);
}

OutputDirectory::OutputDirectory(const fs::path& requested) {
  checkInterrupt();
  std::error_code ec;
  fs::path t = fs::absolute(requested, ec).lexically_normal();
  if (ec) fileError(requested.string(), "", "output directory: ", ec.message());
  if (!t.has_filename()) t = t.parent_path();  // "out/" -> "out"
  if (fs::is_symlink(t, ec)) {
    t = fs::weakly_canonical(t, ec);
    if (ec) fileError(requested.string(), "", "output directory: cannot resolve the symbolic link: ", ec.message());
  }
  const std::string shown = requested.string();
  if (t == t.root_path() || !t.has_filename() || t.filename() == "..")
    fileError(shown, "", "cannot be used as an output directory");
  if (fs::exists(fs::symlink_status(t, ec))) {
    if (!fs::is_directory(t, ec)) fileError(shown, "", "output path exists and is not a directory");
    if (containsWorkingDirectory(t))
      fileError(shown, "", "is the working directory or contains it; choose another output directory");
    if (!replaceable(t))
      fileError(shown, "", "exists and is not a Penumbra output directory (it holds other files); "
                "choose a new or empty directory");
  }
  const fs::path parent = t.parent_path();
  // Parents this run creates are removed again if it does not commit.
  for (fs::path p = parent; !p.empty() && !fs::exists(fs::symlink_status(p, ec)); p = p.parent_path()) {
    createdParents_.push_back(p);
    if (p == p.parent_path()) break;
  }
  fs::create_directories(parent, ec);
  if (ec) fileError(parent.string(), "", "cannot create the output directory's parent: ", ec.message());
  removeStaleTemporaries(parent);
  target_ = t;
  staging_ = parent / (prefix() + t.filename().string());
  if (::mkdir(staging_.c_str(), 0777) != 0)
    fileError(shown, "", "cannot create the output directory: ", std::strerror(errno));
}

fs::path OutputDirectory::shownPath(const fs::path& p) const {
  const fs::path rel = p.lexically_normal().lexically_relative(staging_);
  if (rel.empty() || *rel.begin() == "..") return p;
  return rel == "." ? target_ : target_ / rel;
}

OutputDirectory::~OutputDirectory() {
  if (committed_) return;
  std::error_code ec;
  if (!staging_.empty()) fs::remove_all(staging_, ec);
  for (const fs::path& p : createdParents_) fs::remove(p, ec);  // deepest first; only if still empty
}

void OutputDirectory::commit() {
  PENUMBRA_CHECK(!committed_, "OutputDirectory committed twice: ", target_.string());
  checkInterrupt();
  writeFileAtomic(staging_ / kOutputMarker, std::string_view("penumbra output directory: one complete run\n"));
  const std::string shown = target_.string();
  if (::rename(staging_.c_str(), target_.c_str()) == 0) {  // no previous run (or an empty one)
    committed_ = true;
    return;
  }
  if (errno != EEXIST && errno != ENOTEMPTY)
    fileError(shown, "", "cannot move the finished output directory into place: ", std::strerror(errno));
  if (!replaceable(target_))  // something else appeared there while we ran
    fileError(shown, "", "exists and is not a Penumbra output directory (it holds other files); "
              "the run is left in ", staging_.string());
  std::error_code ec;
  if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) == 0) {
    committed_ = true;
    fs::remove_all(staging_, ec);  // now the previous run
    return;
  }
  if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP)
    fileError(shown, "", "cannot swap in the finished output directory: ", std::strerror(errno));
  // No atomic exchange on this file system: two renames. There is a moment with no
  // directory at target_, never one with a mix of two runs.
  const fs::path old = target_.parent_path() / (prefix() + "old-" + target_.filename().string());
  if (::rename(target_.c_str(), old.c_str()) != 0)
    fileError(shown, "", "cannot move the previous run aside: ", std::strerror(errno));
  if (::rename(staging_.c_str(), target_.c_str()) != 0) {
    const int err = errno;
    ::rename(old.c_str(), target_.c_str());
    fileError(shown, "", "cannot move the finished output directory into place: ", std::strerror(err));
  }
  committed_ = true;
  fs::remove_all(old, ec);
}

}  // namespace penumbra
