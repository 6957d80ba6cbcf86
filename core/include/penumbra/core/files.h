// Files that cannot lie: atomic file writes, output directories that never mix two
// runs, and the removal of what killed runs left behind.
//
// Guarantees (each front end relies on them; docs/cli.md states them for users)
//
//  1. A file under its final name is complete. Writers write to a temporary name in
//     the same directory (".tmp-<pid>-<n>-<name>", the extension kept), check every
//     write(2) and the close(2), and rename(2) the file into place only when all of
//     them succeeded. rename within a directory is atomic: a reader sees the old
//     file or the new one, never a part. On any failure the temporary is removed and
//     an InputError is thrown, "<path>: cannot write: No space left on device", which
//     the command line reports with exit code 2. Producers that write files
//     themselves (image libraries) use AtomicFile and must check their own
//     close(); Penumbra's images are encoded in memory and written with
//     writeFileAtomic, so every byte goes through the checked path.
//
//  2. An output directory holds exactly one complete run. OutputDirectory stages a
//     run in a sibling directory, "<parent>/.tmp-<pid>-<n>-<name>", and commit()
//     swaps it in only after the last file landed: the Linux renameat2
//     RENAME_EXCHANGE swaps the two directories atomically (elsewhere, two renames
//     leave a moment with no directory, never a mixed one), and then the previous
//     run is deleted. Until commit() the previous run stays untouched; an error or
//     an interruption removes the staging directory (its destructor), and a killed
//     process leaves only the staging sibling, which the next run removes (3).
//     A committed directory contains the marker file kOutputMarker, written last;
//     isCompleteOutputDirectory() tests for it. Chosen over an "incomplete" marker
//     inside the directory because the previous run survives a failed or killed
//     rerun, and because no reader ever sees a directory being filled.
//     Safety: an existing directory is replaced only if it is empty, carries the
//     marker, or looks like the output of a Penumbra version without the marker
//     (only Penumbra's file names, and a stats.json or metrics.json); anything else
//     is refused with an InputError, as is the working directory or one of its
//     ancestors. Staging needs the parent to be writable and on the same file
//     system as the directory (it is its sibling, so it is unless the directory is
//     a mount point).
//
//  3. Temporaries of dead processes are removed. removeStaleTemporaries(dir)
//     deletes every ".tmp-<pid>-..." entry of `dir` (file or directory) whose
//     process no longer exists; OutputDirectory calls it on the parent before
//     staging. Entries of live processes are never touched, so concurrent runs into
//     one parent are safe (the last commit wins, each one whole).
//
// Durability against power loss is not promised by default (no fsync): the
// guarantees above hold for crashes, kills, full disks and errors of the process.
// Durability::Sync adds fdatasync before the rename.
//
// Every function checks for a pending interruption (core/interrupt.h) before it
// starts writing, and throws Interrupted if one is pending.
//
// For a study runner's cached, resumable cells: give each cell its own
// OutputDirectory (e.g. cells/<key>/); a cell directory that exists is complete
// (isCompleteOutputDirectory), so a resumed study skips it, and an interrupted
// cell leaves no trace but a staging sibling that the next run deletes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "penumbra/core/interrupt.h"

namespace penumbra {

enum class Durability {
  Flush,  // write(2) and close(2) checked; no fsync (the default)
  Sync,   // also fdatasync(2) before the rename
};

/// The temporary name used for `path`: ".tmp-<pid>-<n>-<filename>" in the same
/// directory, unique within the process (n counts up), the extension kept.
std::filesystem::path temporaryPathFor(const std::filesystem::path& path);

/// Writes `data` to `path` atomically (guarantee 1). Throws InputError on any
/// failure, with the temporary removed and any previous file at `path` untouched.
void writeFileAtomic(const std::filesystem::path& path, std::string_view data, Durability durability = Durability::Flush);
void writeFileAtomic(const std::filesystem::path& path, std::span<const unsigned char> data,
                     Durability durability = Durability::Flush);

/// A temporary file that becomes `target` on commit(), for producers that open and
/// write the file themselves. The producer writes temporary(), checks its own
/// errors (including the close), then calls commit(). Destroyed uncommitted, it
/// removes the temporary. The temporary is registered for removal on a hard exit
/// (TemporaryRegistration).
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  [[nodiscard]] const std::filesystem::path& temporary() const { return temp_; }
  [[nodiscard]] const std::filesystem::path& target() const { return target_; }
  /// Renames the temporary into place. Throws InputError (temporary removed) if it
  /// does not exist, is not a regular file or cannot be renamed.
  void commit();
  /// Removes the temporary now (idempotent).
  void discard() noexcept;

 private:
  std::filesystem::path target_, temp_;
  TemporaryRegistration registration_;
  bool done_ = false;
};

/// Name of the marker file a committed output directory contains.
inline constexpr const char* kOutputMarker = ".penumbra-output";

/// An output-directory transaction (guarantee 2).
///
///   OutputDirectory out(dir);                 // validates dir, creates the staging sibling
///   writeFileAtomic(out.staging() / "a", ..); // every file of the run goes into staging()
///   out.commit();                             // marker, atomic swap, previous run deleted
///
/// Construct it only after every input has been validated, so that bad input never
/// creates anything; but its own checks (dir replaceable, parent writable) also
/// throw InputError before anything is created.
class OutputDirectory {
 public:
  /// Throws InputError when `target` exists and is not a directory, is not
  /// replaceable (see above), or when its parent cannot be created or written.
  /// Parent directories it creates are removed again if the run never commits.
  explicit OutputDirectory(const std::filesystem::path& target);
  ~OutputDirectory();
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;

  /// Where the run writes its files until commit().
  [[nodiscard]] const std::filesystem::path& staging() const { return staging_; }
  /// The final directory (absolute, normalised; symbolic links resolved).
  [[nodiscard]] const std::filesystem::path& target() const { return target_; }
  [[nodiscard]] bool committed() const { return committed_; }
  /// `p` inside staging() as it will be named inside target() (for messages: a
  /// failed write names the file the user asked for, not the staging name).
  /// Paths outside staging() are returned unchanged.
  [[nodiscard]] std::filesystem::path shownPath(const std::filesystem::path& p) const;
  /// Writes the marker and swaps staging() in as target(); the previous run is
  /// deleted. Throws Interrupted if an interruption is pending (nothing replaced),
  /// InputError if the swap fails (the previous run kept).
  void commit();

 private:
  std::filesystem::path target_, staging_;
  std::vector<std::filesystem::path> createdParents_;  // deepest first
  bool committed_ = false;
};

/// True when `dir` is a directory committed by OutputDirectory (has kOutputMarker).
bool isCompleteOutputDirectory(const std::filesystem::path& dir);

/// True when `dir` is the working directory or one of its ancestors (symbolic links
/// resolved): never an output directory, whose files a run replaces.
bool containsWorkingDirectory(const std::filesystem::path& dir);

/// Removes the ".tmp-<pid>-*" entries of `dir` whose process is gone (guarantee 3).
/// Best effort, never throws; returns how many entries it removed.
std::size_t removeStaleTemporaries(const std::filesystem::path& dir);

}  // namespace penumbra
