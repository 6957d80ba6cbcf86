// The algorithm registry: every shadow algorithm by name, with its parameters.
//
// Adding an algorithm (docs/adding-an-algorithm.md) is one source file in
// shadows/src/ that defines `AlgorithmInfo <name>AlgorithmInfo()`, plus one line in
// the list in shadows/src/registry.cpp; CMake picks the file up by itself.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "penumbra/shadows/algorithm.h"
#include "penumbra/shadows/params.h"

namespace penumbra {

struct AlgorithmInfo {
  std::string name;                  // the name users give (`--algo`, a study's "algorithm")
  std::vector<std::string> aliases;  // older names that still work, documented in `penumbra algos`
  std::string summary;               // one line
  std::string reference;             // the paper it implements
  unsigned lights = kAllLights;      // LightTypes it supports; the others are rejected with a one-line InputError
  std::vector<ParamSpec> params;
  std::function<std::unique_ptr<ShadowAlgorithm>(const ParamSet&)> create;
};

/// All algorithms, in a fixed order.
const std::vector<AlgorithmInfo>& algorithmRegistry();
/// The algorithm called `name` or one of its aliases; throws an InputError option
/// error (option "algorithm") listing the known names otherwise.
const AlgorithmInfo& findAlgorithm(const std::string& name);

/// An algorithm instance together with its effective parameters.
struct ConfiguredAlgorithm {
  const AlgorithmInfo* info = nullptr;
  ParamSet params;
  std::unique_ptr<ShadowAlgorithm> algorithm;
};
/// Creates `name` with `raw` parameters (key=value, without any prefix). Throws
/// InputError for an unknown algorithm or a bad parameter.
ConfiguredAlgorithm makeAlgorithm(const std::string& name, const std::vector<std::pair<std::string, std::string>>& raw);

/// The parameter tables of every algorithm as Markdown (docs/algorithms.md).
std::string algorithmParameterMarkdown();

}  // namespace penumbra
