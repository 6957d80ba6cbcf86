// The list of algorithms. To add one: write shadows/src/<name>.cpp defining
// `AlgorithmInfo <name>AlgorithmInfo()` and add X(<name>) below, in the order
// `penumbra algos` should list it (docs/adding-an-algorithm.md).
//
// An explicit list rather than static self-registration, which static libraries
// silently drop when nothing references the object file.
#include "penumbra/shadows/registry.h"

#include <sstream>

#include "penumbra/core/error.h"

#define PENUMBRA_ALGORITHMS(X) \
  X(hard)                      \
  X(pcf)                       \
  X(pcss)                      \
  X(midpoint)                  \
  X(lispsm)                    \
  X(psm)                       \
  X(cascades)                  \
  X(adaptive)                  \
  X(vsm)                       \
  X(esm)                       \
  X(convolution)               \
  X(mipcsm)                    \
  X(bitmask)                   \
  X(afsm)                      \
  X(vague)                     \
  X(correct)                   \
  X(detailed)                  \
  X(heuristic)                 \
  X(reference)                 \
  X(analytic)

namespace penumbra {

#define PENUMBRA_DECLARE(name) AlgorithmInfo name##AlgorithmInfo();
PENUMBRA_ALGORITHMS(PENUMBRA_DECLARE)
#undef PENUMBRA_DECLARE

const std::vector<AlgorithmInfo>& algorithmRegistry() {
#define PENUMBRA_ENTRY(name) name##AlgorithmInfo(),
  static const std::vector<AlgorithmInfo> registry = {PENUMBRA_ALGORITHMS(PENUMBRA_ENTRY)};
#undef PENUMBRA_ENTRY
  return registry;
}

const AlgorithmInfo& findAlgorithm(const std::string& name) {
  for (const auto& a : algorithmRegistry()) {
    if (a.name == name) return a;
    for (const auto& alias : a.aliases)
      if (alias == name) return a;
  }
  std::string names;
  for (const auto& a : algorithmRegistry()) names += (names.empty() ? "" : ", ") + a.name;
  optionError("algorithm", name, "unknown algorithm (known: ", names, ")");
}

ConfiguredAlgorithm makeAlgorithm(const std::string& name, const std::vector<std::pair<std::string, std::string>>& raw) {
  ConfiguredAlgorithm c;
  c.info = &findAlgorithm(name);
  c.params = ParamSet::parse(c.info->name, c.info->params, raw);
  c.algorithm = c.info->create(c.params);
  return c;
}

std::string algorithmParameterMarkdown() {
  std::ostringstream md;
  auto typeOf = [](const ParamSpec& p) {
    switch (p.type) {
      case ParamType::Float: return std::string("float");
      case ParamType::Int: return std::string("int");
      case ParamType::Bool: return std::string("bool");
      case ParamType::Choice: {
        std::string t;
        for (const auto& c : p.choices) t += (t.empty() ? "" : " \\| ") + c;
        return t;
      }
    }
    return std::string();
  };
  auto range = [](const ParamSpec& p) {
    if (p.type != ParamType::Float && p.type != ParamType::Int) return std::string();
    if (!p.choices.empty()) {
      std::string t;
      for (const auto& c : p.choices) t += (t.empty() ? "" : ", ") + c;
      return t;
    }
    std::ostringstream r;
    r << "[" << formatParamNumber(p.minValue) << ", " << formatParamNumber(p.maxValue) << "]";
    return r.str();
  };
  for (const auto& a : algorithmRegistry()) {
    md << "### `" << a.name << "`\n\n" << a.summary << ".";
    if (!a.aliases.empty()) {
      md << " Also accepted as";
      for (std::size_t i = 0; i < a.aliases.size(); ++i) md << (i ? ", " : " ") << "`" << a.aliases[i] << "`";
      md << ".";
    }
    md << "\n\n*" << a.reference << "*\n\nLights: " << lightTypesText(a.lights) << ".\n\n";
    if (a.params.empty()) {
      md << "No parameters.\n\n";
      continue;
    }
    md << "| parameter | type | default | unit | range | meaning |\n|---|---|---|---|---|---|\n";
    for (const auto& p : a.params)
      md << "| `" << p.key << "` | " << typeOf(p) << " | `" << p.defaultValue << "` | " << p.unit << " | " << range(p)
         << " | " << p.help << " |\n";
    md << "\n";
  }
  return md.str();
}

}  // namespace penumbra
