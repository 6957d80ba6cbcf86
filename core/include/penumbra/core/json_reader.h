// Strict reading of JSON input files (scene files, study files): every key is
// known, every value has the right type and range, and every problem is reported
// as one InputError line "<file>: <JSON pointer>: <problem>" (or
// "<file>:<line>:<column>: malformed JSON: ..." for syntax errors).
//
// A JsonNode wraps one JSON object with its JSON pointer. Reading a key marks it
// as seen; finish() rejects every key nobody read, so typos never pass silently.
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "penumbra/core/error.h"

namespace penumbra {

/// Parses `text` (comments allowed); syntax errors become file errors at line:column.
nlohmann::json parseJsonText(const std::string& text, const std::string& file);

/// Largest magnitude of a number in an input file (scene, study): see JsonNode::toNumber.
inline constexpr double kMaxJsonValue = 1e9;

inline const char* jsonTypeName(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null: return "null";
    case nlohmann::json::value_t::boolean: return "boolean";
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned: return "integer";
    case nlohmann::json::value_t::number_float: return "number";
    case nlohmann::json::value_t::string: return "string";
    case nlohmann::json::value_t::array: return "array";
    case nlohmann::json::value_t::object: return "object";
    default: return "value";
  }
}

/// A JSON object being read, with its JSON pointer for messages. Keys read are
/// remembered so that `finish()` can reject the ones nobody asked for.
class JsonNode {
 public:
  JsonNode(const nlohmann::json& j, std::string ptr, const std::string& file) : j_(j), ptr_(std::move(ptr)), file_(file) {
    if (!j_.is_object()) fail("expected an object, got ", jsonTypeName(j_));
  }

  template <typename... A>
  [[noreturn]] void fail(const A&... a) const {
    fileError(file_, ptr_.empty() ? "/" : ptr_, a...);
  }
  template <typename... A>
  [[noreturn]] void failAt(const std::string& key, const A&... a) const {
    fileError(file_, ptr_ + "/" + key, a...);
  }

  bool has(const std::string& key) const { return j_.contains(key); }
  const nlohmann::json& raw(const std::string& key) {
    seen_.insert(key);
    return j_.at(key);
  }
  std::string path(const std::string& key) const { return ptr_ + "/" + key; }
  const std::string& file() const { return file_; }

  JsonNode child(const std::string& key) {
    if (!has(key)) fail("missing required key '", key, "'");
    seen_.insert(key);
    return JsonNode(j_.at(key), path(key), file_);
  }

  double number(const std::string& key, std::optional<double> def = std::nullopt) {
    if (!has(key)) {
      if (def) return *def;
      fail("missing required key '", key, "'");
    }
    return toNumber(raw(key), key);
  }
  double positive(const std::string& key, std::optional<double> def = std::nullopt) {
    const double v = number(key, def);
    if (!(v > 0.0)) failAt(key, "must be > 0, got ", v);
    return v;
  }
  double nonNegative(const std::string& key, std::optional<double> def = std::nullopt) {
    const double v = number(key, def);
    if (!(v >= 0.0)) failAt(key, "must be >= 0, got ", v);
    return v;
  }
  long long integer(const std::string& key, long long lo, long long hi, std::optional<long long> def = std::nullopt) {
    if (!has(key)) {
      if (def) return *def;
      fail("missing required key '", key, "'");
    }
    const nlohmann::json& v = raw(key);
    if (!v.is_number_integer()) failAt(key, "expected an integer, got ", jsonTypeName(v));
    const long long x = v.get<long long>();
    if (x < lo || x > hi) failAt(key, "must be in [", lo, ", ", hi, "], got ", x);
    return x;
  }
  std::string string(const std::string& key, std::optional<std::string> def = std::nullopt) {
    if (!has(key)) {
      if (def) return *def;
      fail("missing required key '", key, "'");
    }
    const nlohmann::json& v = raw(key);
    if (!v.is_string()) failAt(key, "expected a string, got ", jsonTypeName(v));
    return v.get<std::string>();
  }
  std::string choice(const std::string& key, const std::vector<std::string>& options,
                     std::optional<std::string> def = std::nullopt) {
    const std::string v = string(key, def);
    if (std::find(options.begin(), options.end(), v) == options.end()) {
      std::string list;
      for (const auto& o : options) list += (list.empty() ? "" : ", ") + o;
      failAt(key, "unknown value '", v, "' (expected one of: ", list, ")");
    }
    return v;
  }
  bool boolean(const std::string& key, bool def) {
    if (!has(key)) return def;
    const nlohmann::json& v = raw(key);
    if (!v.is_boolean()) failAt(key, "expected true or false, got ", jsonTypeName(v));
    return v.get<bool>();
  }
  glm::vec3 vec3(const std::string& key, std::optional<glm::vec3> def = std::nullopt) {
    if (!has(key)) {
      if (def) return *def;
      fail("missing required key '", key, "'");
    }
    return toVec3(raw(key), path(key), file_);
  }
  /// A vec3, or one number meaning (x, x, x).
  glm::vec3 vec3OrScalar(const std::string& key, glm::vec3 def) {
    if (!has(key)) return def;
    const nlohmann::json& v = raw(key);
    if (v.is_number()) return glm::vec3(static_cast<float>(toNumber(v, key)));
    return toVec3(v, path(key), file_);
  }
  glm::vec2 vec2(const std::string& key, std::optional<glm::vec2> def = std::nullopt) {
    if (!has(key)) {
      if (def) return *def;
      fail("missing required key '", key, "'");
    }
    const nlohmann::json& v = raw(key);
    if (!v.is_array() || v.size() != 2) failAt(key, "expected an array of 2 numbers, got ", describe(v));
    return {static_cast<float>(toNumber(v[0], key + "/0")), static_cast<float>(toNumber(v[1], key + "/1"))};
  }

  /// Rejects keys that were never read.
  void finish(const std::vector<std::string>& alsoAllowed = {}) const {
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (seen_.count(it.key())) continue;
      if (std::find(alsoAllowed.begin(), alsoAllowed.end(), it.key()) != alsoAllowed.end()) continue;
      failAt(it.key(), "unknown key");
    }
  }

  static std::string describe(const nlohmann::json& v) {
    if (v.is_array()) return "an array of " + std::to_string(v.size());
    return jsonTypeName(v);
  }
  /// Numbers of input files become floats, so each is checked as one: finite, and
  /// within +-kMaxJsonValue, which also keeps products of scene values (world
  /// positions, light samples, ray directions) far from float overflow and inside
  /// what Embree accepts (|coordinate| < 1.8e18).
  double toNumber(const nlohmann::json& v, const std::string& key) const { return checkedNumber(v, ptr_ + "/" + key, file_); }
  static double checkedNumber(const nlohmann::json& v, const std::string& ptr, const std::string& file) {
    if (!v.is_number()) fileError(file, ptr, "expected a number, got ", jsonTypeName(v));
    const double x = v.get<double>();
    if (!std::isfinite(x)) fileError(file, ptr, "must be finite, got ", x);
    if (!(std::abs(x) <= kMaxJsonValue))
      fileError(file, ptr, "must be within +-", kMaxJsonValue, " (the largest magnitude of an input value), got ", x);
    return x;
  }
  static glm::vec3 toVec3(const nlohmann::json& v, const std::string& ptr, const std::string& file) {
    if (!v.is_array() || v.size() != 3)
      fileError(file, ptr, "expected an array of 3 numbers, got ", describe(v));
    glm::vec3 r;
    for (int i = 0; i < 3; ++i) r[i] = static_cast<float>(checkedNumber(v[i], ptr + "/" + std::to_string(i), file));
    return r;
  }

 private:
  const nlohmann::json& j_;
  std::string ptr_;
  const std::string& file_;
  std::set<std::string> seen_;
};


}  // namespace penumbra
