// Build identity: the project version and `git describe --always --dirty` at
// configure time ("unknown" outside a git checkout). Recorded in stats.json and
// part of every study cell's key, so a rebuilt program never reuses stale cells.
// Also whether this translation unit is built with AddressSanitizer (GCC defines
// __SANITIZE_ADDRESS__, clang answers __has_feature).
#pragma once

namespace penumbra {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kAddressSanitizer = true;
#else
inline constexpr bool kAddressSanitizer = false;
#endif
#else
inline constexpr bool kAddressSanitizer = false;
#endif

const char* penumbraVersion();
const char* gitRevision();

}  // namespace penumbra
