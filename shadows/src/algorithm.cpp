#include "penumbra/shadows/algorithm.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "penumbra/scenes/error.h"
#include "penumbra/shadows/afsm.h"
#include "penumbra/shadows/analytic.h"
#include "penumbra/shadows/bitmask.h"
#include "penumbra/shadows/hard.h"
#include "penumbra/shadows/moments.h"
#include "penumbra/shadows/pcf.h"
#include "penumbra/shadows/pcss.h"
#include "penumbra/shadows/reference.h"

namespace penumbra {

const std::vector<AlgorithmInfo>& algorithmRegistry() {
  // Explicit list (not static self-registration, which static libraries drop).
  static const std::vector<AlgorithmInfo> registry = {
      hardShadowAlgorithmInfo(), pcfAlgorithmInfo(), pcssAlgorithmInfo(), vsmAlgorithmInfo(), esmAlgorithmInfo(),
      csmAlgorithmInfo(),        bitmaskAlgorithmInfo(),   afsmAlgorithmInfo(),      referenceAlgorithmInfo(), analyticAlgorithmInfo()};
  return registry;
}

const AlgorithmInfo& findAlgorithm(const std::string& name) {
  for (const auto& a : algorithmRegistry())
    if (a.name == name) return a;
  std::string names;
  for (const auto& a : algorithmRegistry()) names += (names.empty() ? "" : ", ") + a.name;
  inputError("--algo ", name, ": unknown algorithm (known: ", names, ")");
}

ConfiguredAlgorithm makeAlgorithm(const std::string& name,
                                  const std::vector<std::pair<std::string, std::string>>& raw) {
  ConfiguredAlgorithm c;
  c.info = &findAlgorithm(name);
  c.params = ParamSet::parse(name, c.info->params, raw);
  c.algorithm = c.info->create(c.params);
  return c;
}

void forEachRow(const ViewSampleBuffer& view, std::span<float> visibility,
                const std::function<void(int y, std::span<float> row)>& fn, Progress* progress) {
  PENUMBRA_CHECK(visibility.size() == static_cast<std::size_t>(view.width) * view.height, "visibility size ",
                 visibility.size(), " for ", view.width, "x", view.height);
  tbb::parallel_for(tbb::blocked_range<int>(0, view.height, 1), [&](const tbb::blocked_range<int>& r) {
    for (int y = r.begin(); y != r.end(); ++y) {
      fn(y, visibility.subspan(static_cast<std::size_t>(y) * view.width, view.width));
      if (progress) progress->advance(1);
    }
  });
}

}  // namespace penumbra
