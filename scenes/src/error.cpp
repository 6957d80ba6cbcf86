#include "penumbra/scenes/error.h"

#include <cstdio>
#include <cstdlib>

namespace penumbra::detail {

void invariantFailure(const char* file, int line, const char* expr, const std::string& values) {
  std::fprintf(stderr, "penumbra: internal invariant failed at %s:%d: %s%s%s\n", file, line, expr,
               values.empty() ? "" : " with ", values.c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace penumbra::detail
