// Interruption: SIGINT and SIGTERM stop a run cleanly.
//
// How it works
//  * installInterruptHandlers() (the command line calls it once, first thing)
//    makes SIGINT and SIGTERM set a process-wide flag. The handler does nothing
//    else on the first signal: no allocation, no I/O beyond one write(2).
//  * Code looks at the flag at *safe points* and throws Interrupted there.
//    Every parallel loop of core/parallel.h is one (each task checks the flag
//    before it runs), FrameRenderer checks between stages, and the writers of
//    core/files.h check before each file. The exception unwinds the stack, and
//    the RAII owners of temporaries (AtomicFile, OutputDirectory) remove them on
//    the way out, so an interrupted run leaves no temporary file behind and never
//    replaces a previous run's output.
//  * The front end catches Interrupted and exits with interruptExitCode():
//    128 + signal, i.e. 130 for SIGINT and 143 for SIGTERM, as shells report them.
//  * A second signal while the first is pending means "quit now" (the run is
//    stuck between safe points, e.g. inside assimp or an Embree build): the
//    handler unlinks the registered temporary *files* (TemporaryRegistration; an
//    async-signal-safe unlink), restores the default action and re-raises, so the
//    process dies by the signal. Temporary *directories* cannot be removed from a
//    handler; the next run into the same place removes them
//    (removeStaleTemporaries in core/files.h).
//
// Objects that were in the middle of a computation when Interrupted was thrown
// (renderers, algorithms) are left in an unspecified but destructible state:
// discard them. Without installInterruptHandlers() the flag is never set and none
// of this costs more than one relaxed atomic load per safe point.
#pragma once

#include <exception>
#include <filesystem>
#include <string>

namespace penumbra {

/// Thrown at a safe point after SIGINT or SIGTERM arrived.
class Interrupted : public std::exception {
 public:
  explicit Interrupted(int signal);
  [[nodiscard]] int signal() const noexcept { return signal_; }
  /// "interrupted by SIGINT" / "interrupted by SIGTERM".
  [[nodiscard]] const char* what() const noexcept override { return message_.c_str(); }

 private:
  int signal_;
  std::string message_;
};

/// Installs the SIGINT and SIGTERM handlers described above. Idempotent.
void installInterruptHandlers();

/// The signal number of a pending interruption, or 0.
[[nodiscard]] int pendingInterrupt() noexcept;

/// A safe point: throws Interrupted if a signal is pending.
void checkInterrupt();

/// The process exit code for an interruption by `signal`: 128 + signal.
[[nodiscard]] constexpr int interruptExitCode(int signal) noexcept { return 128 + signal; }

/// Sets or clears the flag as if a signal had arrived (tests, and front ends that
/// want to stop a run for their own reasons).
void requestInterrupt(int signal) noexcept;
void clearInterrupt() noexcept;

/// While alive, `path` (a temporary file) is unlinked if the process is killed by a
/// second signal. Best effort: a fixed number of slots (64); registrations beyond
/// that, or paths longer than 4095 bytes, are silently not registered.
class TemporaryRegistration {
 public:
  explicit TemporaryRegistration(const std::filesystem::path& path) noexcept;
  ~TemporaryRegistration();
  TemporaryRegistration(const TemporaryRegistration&) = delete;
  TemporaryRegistration& operator=(const TemporaryRegistration&) = delete;

 private:
  int slot_ = -1;
};

}  // namespace penumbra
