// Large buffers: huge-page mappings from 2 MiB up (core/large_buffer.h), ordinary
// memory below, and the same contents as std::vector either way.
#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "penumbra/core/large_buffer.h"
#include "penumbra/core/version.h"

namespace penumbra {
namespace {

/// The VmFlags line of the mapping in /proc/self/smaps that contains `p`.
std::string vmFlagsOf(const void* p) {
  std::ifstream smaps("/proc/self/smaps");
  const auto addr = reinterpret_cast<std::uintptr_t>(p);
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    unsigned long lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-') {
      inside = addr >= lo && addr < hi;
      continue;
    }
    if (inside && line.rfind("VmFlags:", 0) == 0) return line;
  }
  return "";
}

TEST(LargeBuffer, LargeAllocationsAreAlignedHugePageMappingsWithTheAdvice) {
  if (kAddressSanitizer) GTEST_SKIP() << "AddressSanitizer builds use operator new for every buffer (red zones)";
  if (!std::filesystem::exists("/sys/kernel/mm/transparent_hugepage"))
    GTEST_SKIP() << "this kernel has no transparent huge pages (the advice is refused, the buffer still works)";
  LargeVector<float> v(3u << 20);  // 12 MiB
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(v.data()) % (std::size_t{1} << 21), 0u);
  const std::string flags = vmFlagsOf(v.data());
  ASSERT_FALSE(flags.empty()) << "no mapping in /proc/self/smaps holds the buffer";
  EXPECT_NE(flags.find(" hg"), std::string::npos) << flags;  // "hg": MADV_HUGEPAGE
}

TEST(LargeBuffer, EveryEdgeSizeAllocatesWritesAndFrees) {
  // Below, at and just past the threshold, a size that is not a whole huge page, and
  // zero: every byte writable, and the pointer suitably aligned.
  for (const std::size_t bytes : {std::size_t{0}, std::size_t{1}, kLargeBufferBytes - 1, kLargeBufferBytes,
                                  kLargeBufferBytes + 1, 3 * kLargeBufferBytes + 4097}) {
    auto* p = static_cast<unsigned char*>(allocateLargeBuffer(bytes));
    ASSERT_NE(p, nullptr) << bytes;
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % alignof(std::max_align_t), 0u) << bytes;
    for (std::size_t i = 0; i < bytes; i += 4096) p[i] = static_cast<unsigned char>(i);
    if (bytes > 0) p[bytes - 1] = 7;
    freeLargeBuffer(p, bytes);
  }
}

TEST(LargeBuffer, ContentsAndGrowthAreThoseOfAStdVector) {
  // Across the 2 MiB threshold and back: values survive every reallocation.
  LargeVector<std::uint32_t> big;
  std::vector<std::uint32_t> ref;
  for (std::uint32_t i = 0; i < (1u << 20); ++i) {  // 4 MiB at the end
    big.push_back(i * 2654435761u);
    ref.push_back(i * 2654435761u);
  }
  EXPECT_TRUE(std::equal(big.begin(), big.end(), ref.begin(), ref.end()));
  big.resize(10);
  big.shrink_to_fit();
  EXPECT_TRUE(std::equal(big.begin(), big.end(), ref.begin()));
  const LargeVector<float> zeros(1u << 20);  // value-initialised, like std::vector
  EXPECT_EQ(std::accumulate(zeros.begin(), zeros.end(), 0.0f), 0.0f);
  LargeVector<float> copy = zeros;
  copy[5] = 1.0f;
  EXPECT_EQ(zeros[5], 0.0f);
}

TEST(ScratchStorage, KeepsItsMemoryWhileLargeEnoughAndGrowsToAnyLargerSize) {
  ScratchStorage s;
  EXPECT_EQ(s.capacity(), 0u);
  const std::span<std::byte> a = s.reserve(3 * kLargeBufferBytes + 5);  // a huge-page mapping
  ASSERT_EQ(a.size(), 3 * kLargeBufferBytes + 5);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(a.data()) % alignof(std::max_align_t), 0u);
  a[a.size() - 1] = std::byte{7};
  const std::span<std::byte> b = s.reserve(100);  // smaller: the same memory, all of it
  EXPECT_EQ(b.data(), a.data());
  EXPECT_EQ(b.size(), a.size());
  EXPECT_EQ(b[b.size() - 1], std::byte{7});
  const std::span<std::byte> c = s.reserve(4 * kLargeBufferBytes);
  EXPECT_EQ(c.size(), 4 * kLargeBufferBytes);
  c[c.size() - 1] = std::byte{1};  // writable to its end
  s.release();
  EXPECT_EQ(s.capacity(), 0u);
  EXPECT_EQ(s.reserve(16).size(), 16u);  // small: operator new
}

TEST(ScratchStorage, CarvedArraysAreAlignedConsecutiveAndRefusedWhenTheyDoNotFit) {
  alignas(16) std::byte raw[64];
  std::span<std::byte> space(raw + 1, 63);  // misaligned for anything wider than a byte
  const std::span<std::uint32_t> u = carveArray<std::uint32_t>(space, 5);
  ASSERT_EQ(u.size(), 5u);
  EXPECT_EQ(reinterpret_cast<std::byte*>(u.data()), raw + 4);  // 3 bytes of padding
  EXPECT_EQ(space.data(), raw + 24);
  EXPECT_EQ(space.size(), 40u);
  const std::span<std::uint64_t> w = carveArray<std::uint64_t>(space, 5);  // 40 bytes exactly
  ASSERT_EQ(w.size(), 5u);
  EXPECT_EQ(reinterpret_cast<std::byte*>(w.data()), raw + 24);
  EXPECT_TRUE(space.empty());
  std::span<std::byte> rest(raw, 15);
  EXPECT_TRUE(carveArray<std::uint64_t>(rest, 2).empty());  // 16 bytes into 15
  EXPECT_EQ(rest.size(), 15u);                              // untouched
  EXPECT_EQ(rest.data(), raw);
  std::span<std::byte> tiny(raw + 1, 2);  // the padding alone (3 bytes) is more than it holds
  EXPECT_TRUE(carveArray<std::uint32_t>(tiny, 0).empty());
  EXPECT_EQ(tiny.size(), 2u);
  EXPECT_EQ(tiny.data(), raw + 1);
  std::span<std::byte> none;
  EXPECT_TRUE(carveArray<float>(none, 1).empty());
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = ~std::uint64_t{0} - i;  // usable as uint64s
  for (std::size_t i = 0; i < u.size(); ++i) u[i] = static_cast<std::uint32_t>(i);
  EXPECT_EQ(w[4], ~std::uint64_t{0} - 4);
  EXPECT_EQ(u[4], 4u);
}

}  // namespace
}  // namespace penumbra
