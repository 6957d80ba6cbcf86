// Wall-clock timing for reports (stats.json, benchmarks, progress). Timings are
// only ever reported: no decision in Penumbra reads a clock, so outputs never depend
// on how fast a machine is.
#pragma once

#include <chrono>

namespace penumbra {

class Stopwatch {
 public:
  Stopwatch() : start_(Clock::now()) {}
  void restart() { start_ = Clock::now(); }
  /// Milliseconds since construction or the last restart().
  [[nodiscard]] double ms() const { return std::chrono::duration<double, std::milli>(Clock::now() - start_).count(); }
  [[nodiscard]] double seconds() const { return ms() * 1e-3; }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

}  // namespace penumbra
