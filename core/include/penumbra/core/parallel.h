// The one parallel facility. Every parallel loop in Penumbra goes through this
// header, and it is the only place that includes TBB (in parallel.cpp), so the
// policy lives in one file:
//
//  * A ThreadPool fixes the number of worker threads of a run. Loops started inside
//    ThreadPool::execute run on at most that many threads.
//  * parallelFor splits an index range into disjoint pieces. A loop body must write
//    only what its own indices own; results must not depend on how the range is
//    split, so they are the same for any thread count.
//  * PerThread<T> gives each worker its own scratch value (buffers, counters). Sums
//    over it are of integers, or are reduced in slot order by the caller where the
//    order matters; there is no atomic float accumulation anywhere.
//  * OrderedBins is the order-keeping binner (count, prefix sum, scatter) shared by
//    the rasterizer and afsm: bin b lists its entries in submission order whatever
//    the thread count.
//
// Kernels (per-pixel functions, tile rasterization, ...) never start threads
// themselves; the owner of a stage calls parallelFor once around them.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "penumbra/core/error.h"

namespace penumbra {

/// A fixed set of worker threads. Not copyable; create one per run (or per study
/// cell) and keep it for all the run's frames.
class ThreadPool {
 public:
  /// `threads` worker threads; 0 = one per hardware thread. Requests above the
  /// hardware's count are honoured (the OS time-slices them).
  explicit ThreadPool(int threads = 0);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  /// Runs fn() with every parallel loop it starts confined to this pool.
  void execute(const std::function<void()>& fn);
  /// The number of worker threads (the one actually used, not the one asked for).
  [[nodiscard]] int threads() const;

  /// Hardware threads available to this process.
  static int hardwareThreads();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Number of worker slots of the pool the caller runs in (the hardware count
/// outside any pool), and the caller's slot in [0, currentConcurrency()).
int currentConcurrency();
int currentThreadSlot();

/// Calls body(lo, hi) for disjoint ranges [lo, hi) covering [begin, end), of at
/// least `grain` indices each (but the last), in parallel. Each task is a safe
/// point of core/interrupt.h: after SIGINT/SIGTERM the loop stops and Interrupted
/// propagates to the caller.
void parallelForRange(std::size_t begin, std::size_t end, std::size_t grain,
                      const std::function<void(std::size_t lo, std::size_t hi)>& body);

/// Calls body(i) for every i in [begin, end), in parallel, `grain` indices per task.
template <typename Body>
void parallelFor(std::size_t begin, std::size_t end, std::size_t grain, Body&& body) {
  parallelForRange(begin, end, grain, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t i = lo; i < hi; ++i) body(i);
  });
}

/// The cache line assumed for padding against false sharing (x86-64, most Arm
/// cores); a wrong guess costs speed, never results.
inline constexpr std::size_t kCacheLineBytes = 64;

/// One T per worker slot. Call prepare() (on the owning thread, outside parallel
/// code) before each parallel stage; local() then returns the calling worker's
/// value, created from the factory on first use. Values persist across stages, so
/// scratch buffers are allocated once. Each slot has cache lines of its own: with
/// adjacent slots, two workers incrementing their own counters kept taking one line
/// from each other (false sharing), which made that increment the costliest
/// instruction of afsm's test loop.
template <typename T>
class PerThread {
 public:
  explicit PerThread(std::function<T()> make = [] { return T{}; }) : make_(std::move(make)) {}

  /// Makes room for every slot of the current pool.
  void prepare() {
    const auto n = static_cast<std::size_t>(currentConcurrency());
    if (slots_.size() < n) slots_.resize(n);
  }
  T& local() {
    const auto s = static_cast<std::size_t>(currentThreadSlot());
    PENUMBRA_CHECK(s < slots_.size(), "thread slot ", s, " of ", slots_.size(), ": PerThread::prepare() not called");
    if (!slots_[s].value) slots_[s].value.emplace(make_());
    return *slots_[s].value;
  }
  /// Visits every value created so far, in slot order.
  template <typename Fn>
  void forEach(Fn&& fn) {
    for (auto& v : slots_)
      if (v.value) fn(*v.value);
  }
  template <typename Fn>
  void forEach(Fn&& fn) const {
    for (const auto& v : slots_)
      if (v.value) fn(*v.value);
  }

 private:
  struct alignas(kCacheLineBytes) Slot {
    std::optional<T> value;
  };
  std::function<T()> make_;
  std::vector<Slot> slots_;
};

/// Distributes entries into `numBins` bins keeping submission order: every bin lists
/// its entries ordered by (chunk, position within the chunk). The caller splits its
/// items into chunks; `emit(chunk, sink)` calls `sink(bin, entry)` for the entries
/// of one chunk, in order, and must do the same each time it is called: it is
/// called twice per chunk, once to count and once to fill. Chunks run in parallel.
///
/// Counting is per (chunk group, bin), so the counters stay within `maxCountCells`
/// (plus one cache line; at least one row, counterRow(numBins)) however many bins
/// and chunks there are; chunks of a group are handled in order by one task. The
/// result is identical for any grouping and thread count.
template <typename Entry>
class OrderedBins {
 public:
  static constexpr std::size_t kMaxCountCells = std::size_t(1) << 22;
  static constexpr std::size_t kLineCounters = kCacheLineBytes / sizeof(std::uint32_t);
  static constexpr std::size_t kPrefixBlock = 1024;  // bins per step of the prefix sum

  /// Counters per chunk group's row: the bins rounded up to whole cache lines, and
  /// one spare line (see build).
  static constexpr std::size_t counterRow(std::size_t numBins) {
    return (numBins + kLineCounters - 1) / kLineCounters * kLineCounters + kLineCounters;
  }

  /// Chunk groups of a build: as many as the counter rows that fit in maxCountCells,
  /// at least one, at most one per chunk.
  static constexpr std::size_t countGroups(std::size_t numBins, std::size_t numChunks, std::size_t maxCountCells) {
    const std::size_t stride = counterRow(numBins);
    return std::clamp<std::size_t>(stride ? maxCountCells / stride : numChunks, 1, std::max<std::size_t>(numChunks, 1));
  }
  /// Counters a build uses (its rows and a cache line's slack for aligning them): the
  /// size counterStorage must have to hold them.
  static constexpr std::size_t counterCells(std::size_t numBins, std::size_t numChunks, std::size_t maxCountCells) {
    return counterRow(numBins) * countGroups(numBins, numChunks, maxCountCells) + kLineCounters - 1;
  }

  /// Builds the bins. The counters live in `counterStorage` when it has at least
  /// counterCells(...) elements (memory the caller reuses for something else
  /// afterwards; its contents are overwritten), otherwise in the bins' own buffer.
  template <typename Emit>
  void build(std::size_t numBins, std::size_t numChunks, Emit&& emit, std::size_t maxCountCells = kMaxCountCells,
             std::span<std::uint32_t> counterStorage = {}) {
    numBins_ = numBins;
    // Counters are group-major, each group's row starting on a cache line: with
    // (bin, group) interleaved, the groups running on two threads incremented
    // counters in the same lines and kept taking them from each other. Rows have
    // one spare line, so that for power-of-two bin counts (tiles of 8 on 2048^2:
    // 65536 bins) the same bins of successive rows do not fall in one cache set.
    const std::size_t stride = counterRow(numBins);
    const std::size_t groups = countGroups(numBins, numChunks, maxCountCells);
    const std::size_t perGroup = (numChunks + groups - 1) / groups;
    const std::size_t cells = counterCells(numBins, numChunks, maxCountCells);
    std::uint32_t* counts = nullptr;
    if (counterStorage.size() >= cells) {
      std::vector<std::uint32_t>().swap(counts_);
      counts = counterStorage.data();
      std::fill_n(counts, cells, 0u);
    } else {
      counts_.assign(cells, 0u);
      counts = counts_.data();
    }
    const std::size_t misalign = reinterpret_cast<std::uintptr_t>(counts) % kCacheLineBytes;
    std::uint32_t* const rows = counts + (misalign ? (kCacheLineBytes - misalign) / sizeof(std::uint32_t) : 0);
    auto forGroup = [&](std::size_t g, auto&& sink) {
      const std::size_t c0 = g * perGroup, c1 = std::min(numChunks, c0 + perGroup);
      for (std::size_t c = c0; c < c1; ++c) emit(c, sink);
    };
    parallelFor(0, groups, 1, [&](std::size_t g) {
      std::uint32_t* row = rows + g * stride;
      forGroup(g, [row](std::size_t bin, const Entry&) { ++row[bin]; });
    });
    // Bin b's entries start after every earlier bin's, and group g's after the
    // earlier groups' in bin b. Bins are taken kPrefixBlock at a time, so the rows'
    // pieces are read in order and are still in cache for the second pass (a walk
    // down the columns strides by the row length, often a power of two; two passes
    // over all the rows read them from memory twice).
    std::uint64_t running = 0;
    largest_ = 0;
    starts_.assign(numBins + 1, 0);
    std::uint64_t cursor[kPrefixBlock];
    for (std::size_t b0 = 0; b0 < numBins; b0 += kPrefixBlock) {
      const std::size_t nb = std::min(kPrefixBlock, numBins - b0);
      std::fill_n(cursor, nb, std::uint64_t(0));
      for (std::size_t g = 0; g < groups; ++g) {
        const std::uint32_t* row = rows + g * stride + b0;
        for (std::size_t i = 0; i < nb; ++i) cursor[i] += row[i];
      }
      for (std::size_t i = 0; i < nb; ++i) {
        const std::uint64_t n = cursor[i];
        cursor[i] = running;
        starts_[b0 + i] = static_cast<std::uint32_t>(running);  // exact: running < 2^32 is checked below
        largest_ = std::max(largest_, n);
        running += n;
      }
      for (std::size_t g = 0; g < groups; ++g) {  // counts become write cursors
        std::uint32_t* row = rows + g * stride + b0;
        for (std::size_t i = 0; i < nb; ++i) {
          const std::uint32_t n = row[i];
          row[i] = static_cast<std::uint32_t>(cursor[i]);
          cursor[i] += n;
        }
      }
    }
    PENUMBRA_CHECK(running < 0xffffffffull, "bin entries ", running);
    starts_[numBins] = static_cast<std::uint32_t>(running);
    entries_.resize(running);
    parallelFor(0, groups, 1, [&](std::size_t g) {
      std::uint32_t* row = rows + g * stride;
      forGroup(g, [&](std::size_t bin, const Entry& e) { entries_[row[bin]++] = e; });
    });
  }

  /// Frees the counting cells (up to maxCountCells counters), which build() keeps for
  /// the next build: for bins that are built once and then only read.
  void releaseCounters() { std::vector<std::uint32_t>().swap(counts_); }

  [[nodiscard]] std::span<const Entry> bin(std::size_t b) const {
    return {entries_.data() + starts_[b], static_cast<std::size_t>(starts_[b + 1] - starts_[b])};
  }
  /// Every entry, bin after bin: bin(b) is entries()[binStart(b), binStart(b + 1)).
  [[nodiscard]] std::span<const Entry> entries() const { return entries_; }
  [[nodiscard]] std::size_t binStart(std::size_t b) const { return starts_[b]; }
  [[nodiscard]] std::size_t numBins() const { return numBins_; }
  /// Entries over all bins.
  [[nodiscard]] std::size_t size() const { return entries_.size(); }
  [[nodiscard]] std::uint64_t largestBin() const { return largest_; }
  /// Bytes held by the bins (entries and offsets), for memory statistics.
  [[nodiscard]] std::size_t bytes() const {
    return entries_.size() * sizeof(Entry) + starts_.size() * sizeof(std::uint32_t) +
           counts_.size() * sizeof(std::uint32_t);
  }

 private:
  std::size_t numBins_ = 0;
  std::uint64_t largest_ = 0;
  std::vector<std::uint32_t> counts_;   // per (group, bin), rows of `stride`, then write cursors
  std::vector<std::uint32_t> starts_;  // entries are fewer than 2^32 (checked)
  std::vector<Entry> entries_;
};

}  // namespace penumbra
