// Penumbra's two error channels.
//
//  * InputError: the user gave us something we cannot use. It says *what* was bad
//    and *where* it came from, never how the user typed it: a library does not know
//    whether a tile size came from `--tile-size`, a study file or a cluster job.
//    Each front end turns the error into its own one-line wording (the CLI names its
//    flags, the study runner the study file's JSON pointer). Kinds:
//      File       "<file>: <where>: <problem>"   where = JSON pointer, line:column, ...
//      Option     "<name>=<value>: <problem>"    name in snake_case, e.g. tile_size
//      Parameter  "<algorithm>.<key>=<value>: <problem>"
//      General    "<problem>"                    (must name no CLI flag either)
//    The command-line tool exits with code 2 on any of them. Every input is
//    validated before output is written, so an InputError never leaves a partial
//    output behind.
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
  enum class Kind { File, Option, Parameter, General };

  /// A general problem; `message` is the whole line.
  explicit InputError(const std::string& message);
  /// A problem at a place in a file (`where` may be empty).
  static InputError inFile(std::string file, std::string where, std::string problem);
  /// A run option, named in snake_case (tile_size, threads, map_size, frame, ...).
  static InputError option(std::string name, std::string value, std::string problem);
  /// An algorithm parameter `algorithm.key=value` (value may be empty: unknown key).
  static InputError parameter(std::string algorithm, std::string key, std::string value, std::string problem);

  [[nodiscard]] Kind kind() const { return kind_; }
  [[nodiscard]] const std::string& file() const { return file_; }    // File
  [[nodiscard]] const std::string& where() const { return where_; }  // File: place in the file
  /// Option: its name; Parameter: "algorithm.key".
  [[nodiscard]] const std::string& name() const { return name_; }
  [[nodiscard]] const std::string& algorithm() const { return algorithm_; }  // Parameter
  [[nodiscard]] const std::string& key() const { return key_; }              // Parameter
  [[nodiscard]] const std::string& value() const { return value_; }          // Option, Parameter
  [[nodiscard]] const std::string& problem() const { return problem_; }

 private:
  InputError(Kind kind, const std::string& message);
  Kind kind_ = Kind::General;
  std::string file_, where_, name_, algorithm_, key_, value_, problem_;
};

namespace detail {
template <typename... Args>
std::string concat(const Args&... args) {
  std::ostringstream os;
  os.precision(9);
  (os << ... << args);
  return os.str();
}
[[noreturn]] void invariantFailure(const char* file, int line, const char* expr, const std::string& values);
}  // namespace detail

/// Throws a General InputError with the pieces streamed into one line.
template <typename... Args>
[[noreturn]] void inputError(const Args&... args) {
  throw InputError(detail::concat(args...));
}
/// Throws a File InputError; `where` is a JSON pointer, "line:column" or "".
template <typename... Args>
[[noreturn]] void fileError(const std::string& file, const std::string& where, const Args&... problem) {
  throw InputError::inFile(file, where, detail::concat(problem...));
}
/// Throws an Option InputError for option `name` (snake_case) with `value`.
template <typename V, typename... Args>
[[noreturn]] void optionError(const std::string& name, const V& value, const Args&... problem) {
  throw InputError::option(name, detail::concat(value), detail::concat(problem...));
}
/// Throws a Parameter InputError for `algorithm.key=value`.
template <typename V, typename... Args>
[[noreturn]] void paramError(const std::string& algorithm, const std::string& key, const V& value,
                             const Args&... problem) {
  throw InputError::parameter(algorithm, key, detail::concat(value), detail::concat(problem...));
}

}  // namespace penumbra

/// PENUMBRA_CHECK(cond, "name=", value, ...) aborts with the values when cond is false.
#define PENUMBRA_CHECK(cond, ...)                                                                    \
  do {                                                                                               \
    if (!(cond))                                                                                     \
      ::penumbra::detail::invariantFailure(__FILE__, __LINE__, #cond,                                \
                                           ::penumbra::detail::concat("" __VA_OPT__(, ) __VA_ARGS__)); \
  } while (0)
