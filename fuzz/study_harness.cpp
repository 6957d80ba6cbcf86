// The study-file loader's harness (harness.h): parseStudy on the bytes, then the
// grid and the cell keys (planStudy) when the study names only the small built-in
// scenes, so that an input runs in milliseconds. Bad input is an InputError.
#include <set>
#include <string>

#include "harness.h"
#include "penumbra/core/error.h"
#include "penumbra/study/plan.h"
#include "penumbra/study/spec.h"

namespace penumbra::fuzz {

int studyInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const StudySpec spec = parseStudy(text, "fuzz-study.json");
    // Mesh scenes take seconds to load; plan only the primitive built-ins.
    static const std::set<std::string> kSmall = {"analytic", "analytic_overlap", "cube", "two_objects",
                                                 "multi_light", "rtshadow_2", "sun_ground"};
    for (const StudyScene& s : spec.scenes)
      if (!kSmall.count(s.ref)) return 0;
    const StudyPlan plan = planStudy(spec);
    if (plan.cells.empty()) throw std::logic_error("a valid study planned no cell");
    for (const PlannedCell& c : plan.cells)
      if (c.cellKey.empty() || c.renderKey.empty()) throw std::logic_error("a planned cell has an empty key");
  } catch (const InputError&) {
  }
  return 0;
}

}  // namespace penumbra::fuzz
