#include "penumbra/core/error.h"

#include <cstdio>
#include <cstdlib>

namespace penumbra {

InputError::InputError(const std::string& message) : InputError(Kind::General, message) { problem_ = message; }

InputError::InputError(Kind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}

InputError InputError::inFile(std::string file, std::string where, std::string problem) {
  // "file:12:5: problem" for line:column places (as compilers print them),
  // "file: /lights/0/size: problem" for everything else.
  const bool lineColumn = !where.empty() && where[0] >= '0' && where[0] <= '9';
  InputError e(Kind::File, where.empty()  ? file + ": " + problem
                           : lineColumn ? file + ":" + where + ": " + problem
                                        : file + ": " + where + ": " + problem);
  e.file_ = std::move(file);
  e.where_ = std::move(where);
  e.problem_ = std::move(problem);
  return e;
}

InputError InputError::option(std::string name, std::string value, std::string problem) {
  InputError e(Kind::Option, name + "=" + value + ": " + problem);
  e.name_ = std::move(name);
  e.value_ = std::move(value);
  e.problem_ = std::move(problem);
  return e;
}

InputError InputError::parameter(std::string algorithm, std::string key, std::string value, std::string problem) {
  const std::string name = algorithm + "." + key;
  InputError e(Kind::Parameter, (value.empty() ? name : name + "=" + value) + ": " + problem);
  e.name_ = name;
  e.algorithm_ = std::move(algorithm);
  e.key_ = std::move(key);
  e.value_ = std::move(value);
  e.problem_ = std::move(problem);
  return e;
}

namespace detail {

void invariantFailure(const char* file, int line, const char* expr, const std::string& values) {
  std::fprintf(stderr, "penumbra: internal invariant failed at %s:%d: %s%s%s\n", file, line, expr,
               values.empty() ? "" : " with ", values.c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace detail
}  // namespace penumbra
