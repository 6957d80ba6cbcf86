// Named counters an algorithm or a pass reports (rays traced, pair tests, bytes),
// in the order they were added; stats.json writes them as an object.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace penumbra {

using Counters = std::vector<std::pair<std::string, double>>;

}  // namespace penumbra
