#include "penumbra/core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace penumbra {

Progress::Progress(std::string label, std::uint64_t total)
    : label_(std::move(label)), total_(total), start_(Clock::now()), last_(start_) {
  tty_ = ::isatty(STDERR_FILENO) != 0;
  interval_ = tty_ ? 0.5 : 5.0;
}

void Progress::advance(std::uint64_t n) {
  const std::uint64_t done = done_.fetch_add(n, std::memory_order_relaxed) + n;
  const auto now = Clock::now();
  // Cheap unlocked check first; most calls return here.
  if (std::chrono::duration<double>(now - last_).count() < interval_ || done >= total_) return;
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || std::chrono::duration<double>(now - last_).count() < interval_) return;
  last_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double frac = total_ ? static_cast<double>(done) / total_ : 1.0;
  const double eta = frac > 0.0 ? elapsed * (1.0 - frac) / frac : 0.0;
  std::fprintf(stderr, "%s%s: %5.1f%%  elapsed %.1f s  ETA %.1f s%s", tty_ ? "\r" : "", label_.c_str(), 100.0 * frac,
               elapsed, eta, tty_ ? "   " : "\n");
  std::fflush(stderr);
  printed_ = true;
}

void Progress::finish() {
  std::lock_guard lock(mutex_);
  if (!printed_) return;
  const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
  std::fprintf(stderr, "%s%s: 100.0%%  done in %.1f s%s\n", tty_ ? "\r" : "", label_.c_str(), elapsed,
               tty_ ? "            " : "");
  std::fflush(stderr);
  printed_ = false;
}

}  // namespace penumbra
