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
#include <cstdint>
#include <memory>
#include <new>
#include <span>
#include <type_traits>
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

/// Memory that arrays of trivial types take in turns: a pass's scratch while it
/// sorts, then its results in the same pages (afsm's receiver grid build, then its
/// masks), so that the two are never held at once. It is kept across uses, so a warm
/// frame reuses the pages a cold one faulted in; from kLargeBufferBytes up it is a
/// huge-page mapping. Not copyable.
class ScratchStorage {
 public:
  ScratchStorage() = default;
  ScratchStorage(const ScratchStorage&) = delete;
  ScratchStorage& operator=(const ScratchStorage&) = delete;
  ~ScratchStorage() { release(); }

  /// At least `bytes` bytes, aligned to alignof(std::max_align_t): the storage held
  /// when it is large enough (its contents are then whatever the last use left),
  /// otherwise new storage, allocated after the old is freed (the two are never held
  /// at once; nothing is copied).
  std::span<std::byte> reserve(std::size_t bytes) {
    if (bytes > bytes_) {
      release();
      data_ = static_cast<std::byte*>(allocateLargeBuffer(bytes));
      bytes_ = bytes;
    }
    return {data_, bytes_};
  }
  /// Frees the storage; earlier spans and arrays become invalid.
  void release() noexcept {
    freeLargeBuffer(data_, bytes_);
    data_ = nullptr;
    bytes_ = 0;
  }
  [[nodiscard]] std::size_t capacity() const { return bytes_; }

 private:
  std::byte* data_ = nullptr;
  std::size_t bytes_ = 0;
};

/// Places an array of `n` T at the front of `space` (aligned for T), begins the
/// Ts' lifetimes, with indeterminate values, and moves `space` past them. When they
/// do not fit, returns an empty span and leaves `space` as it was. The bytes'
/// earlier objects end there: read nothing through an older view of them.
template <typename T>
std::span<T> carveArray(std::span<std::byte>& space, std::size_t n) {
  static_assert(std::is_trivially_default_constructible_v<T> && std::is_trivially_destructible_v<T>,
                "carveArray places trivial types only");
  const auto base = reinterpret_cast<std::uintptr_t>(space.data());
  const std::size_t pad = (alignof(T) - base % alignof(T)) % alignof(T);
  if (space.data() == nullptr || pad > space.size() || n > (space.size() - pad) / sizeof(T)) return {};
  T* first = reinterpret_cast<T*>(space.data() + pad);
  // Default-initialising a trivial type writes nothing; it only begins the
  // objects' lifetimes, so that the memory may then be used as Ts.
  std::uninitialized_default_construct_n(first, n);
  space = space.subspan(pad + n * sizeof(T));
  return {std::launder(first), n};
}

}  // namespace penumbra
