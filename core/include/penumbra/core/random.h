// Counter-based random numbers: every value is a pure function of its inputs, as in
// pbrt-v4's samplers (Hash/MixBits in src/pbrt/util/hash.h). There is no generator
// state, so results never depend on thread scheduling or evaluation order.
#pragma once

#include <cstdint>

namespace penumbra {

/// 64-bit finalizer (the MurmurHash3 fmix64 / SplitMix constants pbrt-v4 uses).
constexpr std::uint64_t mixBits(std::uint64_t v) {
  v ^= v >> 31;
  v *= 0x7fb5d329728ea185ull;
  v ^= v >> 27;
  v *= 0x81dadef4bc2dd44dull;
  v ^= v >> 33;
  return v;
}

/// Hash of up to five integers, order-sensitive.
constexpr std::uint64_t hashCombine(std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0, std::uint64_t d = 0,
                                    std::uint64_t e = 0) {
  std::uint64_t h = mixBits(a + 0x9e3779b97f4a7c15ull);
  h = mixBits(h ^ (b + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2)));
  h = mixBits(h ^ (c + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2)));
  h = mixBits(h ^ (d + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2)));
  h = mixBits(h ^ (e + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2)));
  return h;
}

/// Uniform float in [0, 1) from the top 24 bits of a hash (exactly representable,
/// never 1.0).
constexpr float uniformFloat(std::uint64_t h) { return static_cast<float>(h >> 40) * 0x1p-24f; }

/// The random number for (seed, pixel, light, sample index, dimension).
constexpr float randomFloat(std::uint64_t seed, std::uint64_t pixel, std::uint64_t light, std::uint64_t sample,
                            std::uint64_t dim) {
  return uniformFloat(hashCombine(seed, pixel, light, sample, dim));
}

}  // namespace penumbra
