#include "penumbra/shadows/params.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#include "penumbra/core/error.h"

namespace penumbra {

namespace {

bool parseDouble(const std::string& s, double& out) {
  const char* b = s.data();
  const char* e = b + s.size();
  auto [p, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && p == e && std::isfinite(out);
}

}  // namespace

// (Integers beyond 9 digits were recorded at 9: a seed of 4000000001 as 4e+09, which
// reads back as another seed. Values that 9 digits give back keep their old text, so
// study cells' keys of those do not change.)
std::string formatParamNumber(double v) {
  if (v == std::floor(v) && std::abs(v) < 0x1p53) {
    std::ostringstream os;
    os.precision(0);
    os << std::fixed << v;
    return os.str();
  }
  std::ostringstream os;
  os.precision(9);
  os << v;
  double back = 0.0;
  if (parseDouble(os.str(), back) && back == v) return os.str();
  std::ostringstream full;
  full.precision(17);
  full << v;
  return full.str();
}

ParamSet ParamSet::parse(const std::string& algorithm, const std::vector<ParamSpec>& specs,
                         const std::vector<std::pair<std::string, std::string>>& raw) {
  ParamSet ps;
  auto find = [&](const std::string& key) -> const ParamSpec* {
    for (const auto& s : specs)
      if (s.key == key) return &s;
    return nullptr;
  };
  auto set = [&](const ParamSpec& spec, const std::string& value) {
    auto fail = [&](const auto&... problem) { paramError(algorithm, spec.key, value, problem...); };
    switch (spec.type) {
      case ParamType::Float:
      case ParamType::Int: {
        double v = 0.0;
        if (!parseDouble(value, v)) fail("expected a", spec.type == ParamType::Int ? "n integer" : " number");
        if (spec.type == ParamType::Int && v != std::floor(v)) fail("expected an integer");
        if (v < spec.minValue || v > spec.maxValue)
          fail("out of range [", formatParamNumber(spec.minValue), ", ", formatParamNumber(spec.maxValue), "]");
        if (!spec.choices.empty() &&
            std::find(spec.choices.begin(), spec.choices.end(), formatParamNumber(v)) == spec.choices.end()) {
          std::string list;
          for (const auto& c : spec.choices) list += (list.empty() ? "" : ", ") + c;
          fail("must be one of ", list);
        }
        ps.numbers_[spec.key] = v;
        ps.values_[spec.key] = formatParamNumber(v);
        break;
      }
      case ParamType::Bool: {
        if (value == "true" || value == "1" || value == "on") ps.numbers_[spec.key] = 1.0;
        else if (value == "false" || value == "0" || value == "off") ps.numbers_[spec.key] = 0.0;
        else fail("expected true or false (or 1 / 0, on / off)");
        ps.values_[spec.key] = ps.numbers_[spec.key] != 0.0 ? "true" : "false";
        break;
      }
      case ParamType::Choice: {
        if (std::find(spec.choices.begin(), spec.choices.end(), value) == spec.choices.end()) {
          std::string list;
          for (const auto& c : spec.choices) list += (list.empty() ? "" : "|") + c;
          fail("expected one of ", list);
        }
        ps.values_[spec.key] = value;
        break;
      }
    }
  };
  for (const auto& s : specs) set(s, s.defaultValue);
  for (const auto& [key, value] : raw) {
    const ParamSpec* spec = find(key);
    if (!spec) {
      std::string list;
      for (const auto& s : specs) list += (list.empty() ? "" : ", ") + s.key;
      paramError(algorithm, key, value, "unknown parameter of '", algorithm, "' (it has: ",
                 list.empty() ? "none" : list, ")");
    }
    set(*spec, value);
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

std::vector<ParamSpec> lightSampleParams() {
  std::vector<std::string> counts;
  for (int n : supportedSampleCounts()) counts.push_back(std::to_string(n));
  return {
      {"samples", ParamType::Int, "256", "samples", "light samples N (N = 1: the light's centre, a hard shadow)", counts,
       1, 4096},
      {"pattern", ParamType::Choice, "jittered", "", "stratification of the samples (core/sampling.h); algorithms "
                                                     "compare masks only for equal patterns",
       {"jittered", "grid", "centres"}},
      {"rotate", ParamType::Bool, "false", "", "per-pixel Cranley-Patterson rotation of the sample set", {}},
      {"seed", ParamType::Int, "0", "", "sample-set seed, combined with the run's seed", {}, 0, 4294967295.0},
  };
}

LightSampleSettings lightSampleSettings(const ParamSet& ps) {
  LightSampleSettings s;
  s.count = ps.getInt("samples");
  const bool known = parseSamplePattern(ps.getChoice("pattern"), s.pattern);
  PENUMBRA_CHECK(known, "pattern ", ps.getChoice("pattern"));
  s.rotatePerPixel = ps.getBool("rotate");
  s.seed = static_cast<std::uint64_t>(ps.getFloat("seed"));
  return s;
}

}  // namespace penumbra
