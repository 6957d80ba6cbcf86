// Large buffers on transparent huge pages, for the frame pipeline's per-pixel and
// per-texel arrays (view samples, light maps, visibility).
//
// Why: a buffer's first touch of each 4 KiB page is a page fault, about 10 us on the
// VMs Penumbra runs on. A cold 1280 x 720 frame's view samples, 2048^2 map, visibility
// and image (76 MiB) were ~19.5k faults, most of the 262 ms such a frame took against
// 38 ms warm (bench/README.md). With 2 MiB pages the same memory takes 1/512 of the faults.
// Transparent huge pages are often `madvise`-only (/sys/kernel/mm/transparent_hugepage/
// enabled), so a buffer must ask for them: allocations of at least kLargeBufferBytes are
// mapped 2 MiB-aligned with mmap and advised MADV_HUGEPAGE before they are touched;
// smaller ones use operator new. When the kernel has no huge pages the advice is
// ignored and the buffer behaves like any other.
//
// Contents are unaffected: std::vector<T, LargeBufferAllocator<T>> value-initialises
// exactly as std::vector<T> does.
#pragma once

#include <cstddef>
#include <new>
#include <vector>

namespace penumbra {

/// Allocations from this size up are huge-page mappings.
inline constexpr std::size_t kLargeBufferBytes = std::size_t{1} << 21;

/// `bytes` of memory aligned to at least alignof(std::max_align_t). Throws std::bad_alloc.
void* allocateLargeBuffer(std::size_t bytes);
/// Frees what allocateLargeBuffer(bytes) returned, with the same `bytes`.
void freeLargeBuffer(void* p, std::size_t bytes) noexcept;

template <typename T>
struct LargeBufferAllocator {
  static_assert(alignof(T) <= alignof(std::max_align_t), "over-aligned types need an aligned operator new");
  using value_type = T;
  LargeBufferAllocator() = default;
  template <typename U>
  LargeBufferAllocator(const LargeBufferAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(allocateLargeBuffer(n * sizeof(T)));
  }
  void deallocate(T* p, std::size_t n) noexcept { freeLargeBuffer(p, n * sizeof(T)); }
  template <typename U>
  bool operator==(const LargeBufferAllocator<U>&) const noexcept {
    return true;
  }
};

/// A std::vector whose storage is a huge-page mapping once it is large.
template <typename T>
using LargeVector = std::vector<T, LargeBufferAllocator<T>>;

}  // namespace penumbra
