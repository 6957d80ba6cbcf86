// Build identity: the project version and `git describe --always --dirty` when the
// binary was built (cmake/git_revision.cmake; "unknown" outside a git checkout).
// Recorded in stats.json and study results.
// Also whether this translation unit is built with AddressSanitizer (GCC defines
// __SANITIZE_ADDRESS__, clang answers __has_feature); a namespace-scope constexpr,
// so each translation unit has its own (internal linkage, no ODR clash when
// instrumented and plain code are linked together).
#pragma once

namespace penumbra {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

const char* penumbraVersion();
const char* gitRevision();

}  // namespace penumbra
