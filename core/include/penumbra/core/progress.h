// Progress of a long pass on stderr: percent done and an estimated time left.
// advance() may be called from any thread; printing is rate-limited (every 0.5 s
// on a terminal, every 5 s otherwise) and done by whichever thread crosses the
// interval, under a mutex.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace penumbra {

class Progress {
 public:
  Progress(std::string label, std::uint64_t total);
  void advance(std::uint64_t n = 1);
  /// Prints the final line (with the elapsed time) if anything was printed before.
  void finish();

 private:
  using Clock = std::chrono::steady_clock;
  std::string label_;
  std::uint64_t total_;
  std::atomic<std::uint64_t> done_{0};
  std::mutex mutex_;
  Clock::time_point start_, last_;
  bool tty_ = false, printed_ = false;
  double interval_ = 5.0;
};

}  // namespace penumbra
