// Content hashes: FNV-1a 64 for scene files, meshes, output buffers and study
// cell keys. Not cryptographic; stable across machines and runs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace penumbra {

inline constexpr std::uint64_t kFnvOffset = 0xcbf29ce484222325ull;

/// FNV-1a 64-bit hash of `bytes` bytes, continuing from `seed`.
std::uint64_t fnv1a64(const void* data, std::size_t bytes, std::uint64_t seed = kFnvOffset);
inline std::uint64_t fnv1a64(std::string_view s, std::uint64_t seed = kFnvOffset) {
  return fnv1a64(s.data(), s.size(), seed);
}
/// 16 lowercase hex digits.
std::string hex64(std::uint64_t v);

}  // namespace penumbra
