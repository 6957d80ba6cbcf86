// Named algorithm parameters: declared once with type, default, unit and help
// (ParamSpec), then parsed from key=value strings with clear errors. Wherever the
// strings come from (the command line, a study file), errors are InputError
// parameter errors naming `algorithm.key=value`, and each front end words them.
// docs/algorithms.md's parameter tables are generated from the specs
// (`penumbra algos --markdown`).
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "penumbra/core/sampling.h"

namespace penumbra {

enum class ParamType { Float, Int, Bool, Choice };

struct ParamSpec {
  std::string key;
  ParamType type = ParamType::Float;
  std::string defaultValue;          // as it would be typed on the command line
  std::string unit;                  // "texels", "scene units", "" for dimensionless
  std::string help;
  std::vector<std::string> choices;  // Choice: the allowed values; Int: if not empty, the allowed values
  double minValue = -1e300, maxValue = 1e300;  // Float and Int, inclusive
};

/// Effective parameter values of one algorithm instance (defaults filled in).
class ParamSet {
 public:
  /// Validates `raw` (key=value pairs without the algorithm prefix) against
  /// `specs`. Throws an InputError parameter error for an unknown key, a malformed
  /// value or one out of range.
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

/// The light-sample parameters shared by every algorithm that samples the light
/// (reference, afsm, bitmask): `samples` (N), `pattern`, `rotate`, `seed`. One
/// block, so that their defaults cannot drift apart and their masks compare.
std::vector<ParamSpec> lightSampleParams();

/// A number as parameters are recorded (ParamSet::values, stats.json) and their ranges
/// printed: 9 significant digits where they read back as the same double, an integer
/// below 2^53 in full, else 17 digits. The text always reads back as the value.
std::string formatParamNumber(double v);
/// The settings those parameters describe; the run's seed is combined in later.
LightSampleSettings lightSampleSettings(const ParamSet& ps);

}  // namespace penumbra
