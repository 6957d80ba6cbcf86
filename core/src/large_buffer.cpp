#include "penumbra/core/large_buffer.h"

#include <sys/mman.h>

#include <cstdint>

#include "penumbra/core/version.h"

namespace penumbra {

namespace {
constexpr std::size_t kHugePage = std::size_t{1} << 21;
constexpr std::size_t roundUp(std::size_t v, std::size_t to) { return (v + to - 1) / to * to; }

// Under AddressSanitizer every buffer comes from operator new, which ASan surrounds
// with red zones: catching an overrun matters more there than page faults.
constexpr bool kMapLarge = !kAddressSanitizer;

}  // namespace

void* allocateLargeBuffer(std::size_t bytes) {
  if (!kMapLarge || bytes < kLargeBufferBytes) return ::operator new(bytes);
  // Map one huge page more than needed, then unmap the misaligned head and the
  // tail, leaving a 2 MiB-aligned range the kernel can back with huge pages.
  const std::size_t size = roundUp(bytes, kHugePage);
  if (size < bytes || size + kHugePage < size) throw std::bad_alloc();
  void* raw = ::mmap(nullptr, size + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) throw std::bad_alloc();
  const auto base = reinterpret_cast<std::uintptr_t>(raw);
  const std::uintptr_t aligned = roundUp(base, kHugePage);
  if (aligned > base) ::munmap(raw, aligned - base);
  if (const std::size_t tail = base + size + kHugePage - (aligned + size); tail > 0)
    ::munmap(reinterpret_cast<void*>(aligned + size), tail);
  // Advice only: without huge pages (THP "never", none free) this is ordinary memory.
  (void)::madvise(reinterpret_cast<void*>(aligned), size, MADV_HUGEPAGE);
  return reinterpret_cast<void*>(aligned);
}

void freeLargeBuffer(void* p, std::size_t bytes) noexcept {
  if (p == nullptr) return;
  if (!kMapLarge || bytes < kLargeBufferBytes) {
    ::operator delete(p);
    return;
  }
  ::munmap(p, roundUp(bytes, kHugePage));
}

}  // namespace penumbra
