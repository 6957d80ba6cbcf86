#include "penumbra/shadows/params.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#include "penumbra/scenes/error.h"

namespace penumbra {

namespace {

bool parseDouble(const std::string& s, double& out) {
  const char* b = s.data();
  const char* e = b + s.size();
  auto [p, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && p == e && std::isfinite(out);
}

std::string canonical(double v) {
  std::ostringstream os;
  os.precision(9);
  os << v;
  return os.str();
}

}  // namespace

ParamSet ParamSet::parse(const std::string& algorithm, const std::vector<ParamSpec>& specs,
                         const std::vector<std::pair<std::string, std::string>>& raw) {
  ParamSet ps;
  auto find = [&](const std::string& key) -> const ParamSpec* {
    for (const auto& s : specs)
      if (s.key == key) return &s;
    return nullptr;
  };
  auto set = [&](const ParamSpec& spec, const std::string& value, const std::string& where) {
    const std::string ctx = where + algorithm + "." + spec.key + "=" + value;
    switch (spec.type) {
      case ParamType::Float:
      case ParamType::Int: {
        double v = 0.0;
        if (!parseDouble(value, v)) inputError(ctx, ": expected a ", spec.type == ParamType::Int ? "integer" : "number");
        if (spec.type == ParamType::Int && v != std::floor(v)) inputError(ctx, ": expected an integer");
        if (v < spec.minValue || v > spec.maxValue)
          inputError(ctx, ": out of range [", canonical(spec.minValue), ", ", canonical(spec.maxValue), "]");
        ps.numbers_[spec.key] = v;
        ps.values_[spec.key] = canonical(v);
        break;
      }
      case ParamType::Bool: {
        if (value == "true" || value == "1" || value == "on") ps.numbers_[spec.key] = 1.0;
        else if (value == "false" || value == "0" || value == "off") ps.numbers_[spec.key] = 0.0;
        else inputError(ctx, ": expected true or false");
        ps.values_[spec.key] = ps.numbers_[spec.key] != 0.0 ? "true" : "false";
        break;
      }
      case ParamType::Choice: {
        if (std::find(spec.choices.begin(), spec.choices.end(), value) == spec.choices.end()) {
          std::string list;
          for (const auto& c : spec.choices) list += (list.empty() ? "" : "|") + c;
          inputError(ctx, ": expected one of ", list);
        }
        ps.values_[spec.key] = value;
        break;
      }
    }
  };
  for (const auto& s : specs) set(s, s.defaultValue, "default ");
  for (const auto& [key, value] : raw) {
    const ParamSpec* spec = find(key);
    if (!spec) {
      std::string list;
      for (const auto& s : specs) list += (list.empty() ? "" : ", ") + s.key;
      inputError("--param ", algorithm, ".", key, ": unknown parameter of '", algorithm, "' (it has: ",
                 list.empty() ? "none" : list, ")");
    }
    set(*spec, value, "--param ");
  }
  return ps;
}

double ParamSet::getFloat(const std::string& key) const {
  auto it = numbers_.find(key);
  PENUMBRA_CHECK(it != numbers_.end(), "parameter ", key, " not declared as a number");
  return it->second;
}
int ParamSet::getInt(const std::string& key) const { return static_cast<int>(getFloat(key)); }
bool ParamSet::getBool(const std::string& key) const { return getFloat(key) != 0.0; }
const std::string& ParamSet::getChoice(const std::string& key) const {
  auto it = values_.find(key);
  PENUMBRA_CHECK(it != values_.end(), "parameter ", key, " not declared");
  return it->second;
}

}  // namespace penumbra
