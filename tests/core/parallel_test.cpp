// The parallel facility: every index once, per-thread values, and the order-keeping
// binner against a plain serial implementation.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <span>
#include <vector>

#include "penumbra/core/parallel.h"
#include "penumbra/core/random.h"

namespace penumbra {
namespace {

TEST(Parallel, ParallelForVisitsEveryIndexExactlyOnceForAnyPoolAndGrain) {
  for (int threads : {1, 2, 3})
    for (std::size_t grain : {1u, 7u, 1000u}) {
      ThreadPool pool(threads);
      EXPECT_EQ(pool.threads(), threads);
      std::vector<int> hits(5000, 0);
      pool.execute([&] { parallelFor(0, hits.size(), grain, [&](std::size_t i) { ++hits[i]; }); });
      for (std::size_t i = 0; i < hits.size(); ++i) ASSERT_EQ(hits[i], 1) << "index " << i;
    }
  std::atomic<int> calls{0};
  parallelFor(5, 5, 1, [&](std::size_t) { ++calls; });  // empty range
  EXPECT_EQ(calls.load(), 0);
}

TEST(Parallel, PerThreadGivesEachWorkerItsOwnValueAndSumsAreExact) {
  ThreadPool pool(3);
  PerThread<std::uint64_t> sums;
  pool.execute([&] {
    sums.prepare();
    parallelFor(0, 100000, 64, [&](std::size_t i) { sums.local() += i; });
  });
  std::uint64_t total = 0;
  sums.forEach([&](std::uint64_t v) { total += v; });
  EXPECT_EQ(total, 100000ull * 99999ull / 2);
}

TEST(Parallel, PerThreadWithoutPrepareIsAnInvariantFailure) {
  PerThread<int> v;
  EXPECT_DEATH(v.local(), "PerThread::prepare");
}

/// A serial reference: bin b lists (chunk, position) entries in submission order.
std::vector<std::vector<std::uint32_t>> serialBins(const std::vector<std::vector<std::pair<std::size_t, std::uint32_t>>>& chunks,
                                                   std::size_t numBins) {
  std::vector<std::vector<std::uint32_t>> bins(numBins);
  for (const auto& c : chunks)
    for (const auto& [bin, entry] : c) bins[bin].push_back(entry);
  return bins;
}

TEST(Parallel, OrderedBinsKeepSubmissionOrderForAnyGroupingAndThreadCount) {
  // 37 chunks of pseudo-random (bin, entry) pairs; entry = global submission index.
  // Bin counts below, at and between whole cache lines of counters (16 per line),
  // and across the prefix sum's blocks of 1024 bins.
  for (const std::size_t numBins : {std::size_t(7), std::size_t(16), std::size_t(50), std::size_t(2500)}) {
    std::vector<std::vector<std::pair<std::size_t, std::uint32_t>>> chunks(37);
    std::uint32_t next = 0;
    for (std::size_t c = 0; c < chunks.size(); ++c) {
      const int n = static_cast<int>(randomFloat(1, c, 0, 0, 0) * 40.0f);
      for (int k = 0; k < n; ++k)
        chunks[c].emplace_back(static_cast<std::size_t>(randomFloat(1, c, 0, k, 1) * numBins), next++);
    }
    const auto expected = serialBins(chunks, numBins);
    std::uint64_t largest = 0;
    for (const auto& b : expected) largest = std::max<std::uint64_t>(largest, b.size());
    // Caps that give 37 groups (one chunk each), 5, 2 and 1 (serial counting), in
    // rows of counters (the bins rounded up to whole cache lines, plus one).
    const std::size_t row = OrderedBins<std::uint32_t>::counterRow(numBins);
    for (std::size_t cap : {row * 100, row * 5, row * 2, std::size_t(1)})
      for (int threads : {1, 2, 3}) {
        ThreadPool pool(threads);
        auto emit = [&](std::size_t c, auto&& sink) {
          for (const auto& [bin, entry] : chunks[c]) sink(bin, entry);
        };
        OrderedBins<std::uint32_t> bins;
        pool.execute([&] { bins.build(numBins, chunks.size(), emit, cap); });
        ASSERT_EQ(bins.size(), next);
        EXPECT_EQ(bins.largestBin(), largest);
        for (std::size_t b = 0; b < numBins; ++b) {
          const auto got = bins.bin(b);
          ASSERT_EQ(std::vector<std::uint32_t>(got.begin(), got.end()), expected[b])
              << "bin " << b << " of " << numBins << ", cap " << cap;
        }
        // The same bins with the counters in the caller's memory: exactly the size the
        // contract gives (a row per chunk group: as many as fit in the cap, at least
        // one, at most one per chunk; and a cache line's slack, 15 counters, for
        // aligning the rows), dirty, at each of the 16 offsets a cache line allows. The
        // bins then hold no counters of their own and write nothing outside the span;
        // with one element less they count in their own buffer and leave it untouched.
        const std::size_t groups = std::clamp<std::size_t>(cap / row, 1, chunks.size());
        const std::size_t cells = groups * row + 15;
        ASSERT_EQ((OrderedBins<std::uint32_t>::counterCells(numBins, chunks.size(), cap)), cells);
        constexpr std::uint32_t kGuard = 0xdeadbeefu;
        constexpr std::size_t kPad = 32;
        for (const std::size_t size : {cells, cells - 1})
          for (std::size_t offset = 0; offset < 16; ++offset) {
            std::vector<std::uint32_t> storage(cells + 2 * kPad, kGuard);
            const std::span<std::uint32_t> given(storage.data() + kPad + offset, size);
            OrderedBins<std::uint32_t> outside;
            pool.execute([&] { outside.build(numBins, chunks.size(), emit, cap, given); });
            const std::size_t own = outside.size() * sizeof(std::uint32_t) + (numBins + 1) * sizeof(std::uint32_t);
            const bool inside = size == cells;
            EXPECT_EQ(outside.bytes(), own + (inside ? 0 : cells * sizeof(std::uint32_t)))
                << (inside ? "counters in the caller's storage" : "counters in the bins' own buffer");
            for (std::size_t i = 0; i < storage.size(); ++i) {
              const bool inSpan = inside && i >= kPad + offset && i < kPad + offset + size;
              if (!inSpan) {
                ASSERT_EQ(storage[i], kGuard) << "element " << i << ", offset " << offset << ", size " << size;
              }
            }
            for (std::size_t b = 0; b < numBins; ++b) {
              const auto got = outside.bin(b);
              ASSERT_EQ(std::vector<std::uint32_t>(got.begin(), got.end()), expected[b])
                  << "bin " << b << " of " << numBins << ", cap " << cap << ", storage " << size << " of " << cells;
            }
          }
      }
  }
}

}  // namespace
}  // namespace penumbra
