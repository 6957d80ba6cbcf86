// Parameter blocks shared by `vague`, `correct`, `detailed` and `heuristic`
// (shadows/src/projection_shadows.cpp is their engine).
#pragma once

#include <vector>

#include "penumbra/shadows/params.h"
#include "penumbra/shadows/projection_shadows.h"

namespace penumbra {

/// `shape`, `segments`: the vague tier's polygon.
std::vector<ParamSpec> vagueParams();
/// `positions`, `jitter`, `centre_sigma`, `clip` and the shared light-sample block
/// (`samples`, `pattern`, `rotate`, `seed`) for jitter=set.
std::vector<ParamSpec> detailedParams();
/// `budget_ms`, the five weights, `motion_scale`, `min_penumbra_px`.
std::vector<ParamSpec> heuristicParams();

/// Reads whichever of those blocks `ps` has into `s`. `algorithm` names the
/// algorithm in parameter errors (rotate=true is rejected: projection shadows use
/// one set of light positions for every pixel).
void readProjectionParams(const std::string& algorithm, const ParamSet& ps, ProjectionShadowSettings& s);

}  // namespace penumbra
