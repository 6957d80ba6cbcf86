#include "penumbra/core/simd.h"

#include <cstdlib>
#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif
#include <string>

#include "penumbra/core/error.h"

namespace penumbra {

SimdPath bestSimdPath() {
#if defined(__x86_64__) || defined(__i386__)
  if (__builtin_cpu_supports("avx2")) return SimdPath::Avx2;
#endif
#if defined(__SSE2__)
  return SimdPath::Sse2;
#else
  return SimdPath::Scalar;
#endif
}

const char* simdPathName(SimdPath path) {
  switch (path) {
    case SimdPath::Scalar: return "scalar";
    case SimdPath::Sse2: return "sse2";
    case SimdPath::Avx2: return "avx2";
  }
  return "?";
}

bool canPrefetchForWrite() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool has = [] {
    unsigned a = 0, b = 0, c = 0, d = 0;
    return __get_cpuid(0x80000001u, &a, &b, &c, &d) != 0 && (c & (1u << 8)) != 0;
  }();
  return has;
#else
  return true;  // __builtin_prefetch(p, 1) is safe everywhere
#endif
}

SimdPath selectSimdPath() {
  const SimdPath best = bestSimdPath();
  const char* env = std::getenv("PENUMBRA_SIMD");
  if (env == nullptr || *env == '\0' || std::string(env) == "auto") return best;
  const std::string want = env;
  for (SimdPath p : {SimdPath::Scalar, SimdPath::Sse2, SimdPath::Avx2})
    if (want == simdPathName(p)) {
      if (static_cast<int>(p) > static_cast<int>(best))
        inputError("PENUMBRA_SIMD=", want, ": this CPU (or build) supports at most ", simdPathName(best));
      return p;
    }
  inputError("PENUMBRA_SIMD=", want, ": expected auto, scalar, sse2 or avx2");
}

}  // namespace penumbra
