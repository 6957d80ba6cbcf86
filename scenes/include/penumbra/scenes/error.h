// Penumbra's two error channels.
//
//  * InputError: the user gave us something we cannot use (a scene file, a mesh,
//    an option). The message is one line, "<file>: <where>: <problem>", and the
//    command-line tool turns it into exit code 2. Nothing is written before the
//    input has been fully validated, so an InputError never leaves partial output.
//
//  * PENUMBRA_CHECK: an internal invariant is broken (a bug, not bad input). It
//    prints the condition and the offending values, then aborts.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace penumbra {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace detail {
template <typename... Args>
std::string concat(const Args&... args) {
  std::ostringstream os;
  os.precision(9);
  (os << ... << args);
  return os.str();
}
[[noreturn]] void invariantFailure(const char* file, int line, const char* expr,
                                   const std::string& values);
}  // namespace detail

/// Throws InputError with the pieces concatenated (streamed) into one line.
template <typename... Args>
[[noreturn]] void inputError(const Args&... args) {
  throw InputError(detail::concat(args...));
}

}  // namespace penumbra

/// PENUMBRA_CHECK(cond, "name=", value, ...) aborts with the values when cond is false.
#define PENUMBRA_CHECK(cond, ...)                                                        \
  do {                                                                                   \
    if (!(cond))                                                                         \
      ::penumbra::detail::invariantFailure(__FILE__, __LINE__, #cond,                    \
                                           ::penumbra::detail::concat("" __VA_OPT__(, ) __VA_ARGS__)); \
  } while (0)
