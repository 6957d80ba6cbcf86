// A probe of the machine's state for the two-thread benchmarks: the one-way time
// for a cache line to move between two cores.
//
// Why: the benchmark VMs have two vCPUs whose placement on the host changes from
// minute to minute. Three states were seen on 2026-12-23 (bench/README.md): a line
// moves in about 35 ns (read as two hardware threads of one core: two-thread
// speed-ups drop), in 50-80 ns (two cores sharing a cache), or in 150-220 ns, and
// then every stage that hands data from one thread to the other slows down:
// llvmpipe's 2048^2 light pass of the bunny took 11.0-11.4 ms at 50-80 ns and
// 17.3-17.6 ms at 150-220 ns, minutes apart, with nothing else running. A ratio between two renderers is only
// meaningful when both were measured in the same state, so the benchmarks that
// compare them report this probe (counter `c2c_ns`) next to their times.
//
// The probe pins two threads to the first two CPUs the process may run on and
// passes a counter between them through one cache line. It is a measurement of
// the machine, not a kernel: it uses its own two threads on purpose, outside the
// library's parallel facility. Linux only; NaN when fewer than two CPUs are
// available.
#pragma once

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

namespace penumbra::bench {

namespace detail {
inline bool pinToCpu(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof(set), &set) == 0;
}
}  // namespace detail

/// Median over 3 runs of the one-way cache-line transfer time between two pinned
/// threads, in ns (20,000 round trips per run: about 10-30 ms in all). NaN when the
/// calling thread's CPU mask has fewer than two CPUs, a thread cannot be pinned, or
/// a run takes longer than 2 s (the two threads time-sliced on one CPU).
inline double lineTransferNs() {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  cpu_set_t before;  // the calling thread's mask, restored at the end
  if (pthread_getaffinity_np(pthread_self(), sizeof(before), &before) != 0) return kNaN;
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE && cpus.size() < 2; ++c)
    if (CPU_ISSET(c, &before)) cpus.push_back(c);
  if (cpus.size() < 2) return kNaN;
  constexpr int kTrips = 20000;
  const auto deadline = std::chrono::seconds(2);
  std::vector<double> runs;
  for (int run = 0; run < 3; ++run) {
    alignas(64) std::atomic<int> flag{0};
    std::atomic<int> partnerPinned{0};  // 0 pending, 1 pinned, -1 failed
    std::atomic<bool> abort{false};
    // The partner starts before the caller pins itself, so it inherits the caller's
    // original mask and then narrows its own.
    std::thread partner([&] {
      partnerPinned.store(detail::pinToCpu(cpus[1]) ? 1 : -1, std::memory_order_release);
      for (int i = 0; i < kTrips && !abort.load(std::memory_order_relaxed); ++i) {
        while (flag.load(std::memory_order_acquire) != 2 * i + 1)
          if (abort.load(std::memory_order_relaxed)) return;
        flag.store(2 * i + 2, std::memory_order_release);
      }
    });
    bool ok = detail::pinToCpu(cpus[0]);
    while (ok && partnerPinned.load(std::memory_order_acquire) == 0) {
    }
    ok = ok && partnerPinned.load(std::memory_order_acquire) == 1;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; ok && i < kTrips; ++i) {
      flag.store(2 * i + 1, std::memory_order_release);
      // Checking the clock every 1024 spins keeps the spin itself tight.
      for (unsigned spins = 1; flag.load(std::memory_order_acquire) != 2 * i + 2; ++spins)
        if (spins % 1024 == 0 && std::chrono::steady_clock::now() - t0 > deadline) {
          ok = false;
          break;
        }
    }
    const auto t1 = std::chrono::steady_clock::now();
    abort.store(true, std::memory_order_relaxed);
    partner.join();
    pthread_setaffinity_np(pthread_self(), sizeof(before), &before);
    if (!ok) return kNaN;
    runs.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / (2.0 * kTrips));
  }
  std::sort(runs.begin(), runs.end());
  return runs[1];
}

}  // namespace penumbra::bench
