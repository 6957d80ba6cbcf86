// Named algorithm parameters: declared once with type, default, unit and help,
// then parsed from "--param key=value" strings with clear errors.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace penumbra {

enum class ParamType { Float, Int, Bool, Choice };

struct ParamSpec {
  std::string key;
  ParamType type = ParamType::Float;
  std::string defaultValue;          // as it would be typed on the command line
  std::string unit;                  // "texels", "scene units", "" for dimensionless
  std::string help;
  std::vector<std::string> choices;  // Choice only
  double minValue = -1e300, maxValue = 1e300;  // Float and Int, inclusive
};

/// Effective parameter values of one algorithm instance (defaults filled in).
class ParamSet {
 public:
  /// Validates `raw` (key=value pairs without the algorithm prefix) against
  /// `specs`. `context` prefixes error messages (e.g. "--param hard.bias").
  /// Throws InputError for an unknown key, a malformed value or one out of range.
  static ParamSet parse(const std::string& algorithm, const std::vector<ParamSpec>& specs,
                        const std::vector<std::pair<std::string, std::string>>& raw);

  [[nodiscard]] double getFloat(const std::string& key) const;
  [[nodiscard]] int getInt(const std::string& key) const;
  [[nodiscard]] bool getBool(const std::string& key) const;
  [[nodiscard]] const std::string& getChoice(const std::string& key) const;
  /// key -> canonical value string, for stats.json.
  [[nodiscard]] const std::map<std::string, std::string>& values() const { return values_; }

 private:
  std::map<std::string, std::string> values_;
  std::map<std::string, double> numbers_;
};

}  // namespace penumbra
