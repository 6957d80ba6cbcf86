// The columns of a study's results (results.csv / results.json), one row per cell
// x light, and what each means. docs/studies.md's table is this list.
#pragma once

#include <string>
#include <vector>

namespace penumbra {

struct ResultsColumn {
  std::string name;
  std::string unit;
  std::string meaning;
};

/// Every metric column (identification and provenance columns excluded), in order.
const std::vector<ResultsColumn>& resultsMetricColumns();
/// A metric a claim, table or plot may name: a column above, or counter.<name>
/// (an algorithm counter, e.g. counter.rays_traced).
bool isResultsMetric(const std::string& name);
/// A short list of valid names, for error messages.
std::string resultsMetricHelp();

}  // namespace penumbra
