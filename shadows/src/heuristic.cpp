// `heuristic`: a tier per shadow (detailed, correct, vague or none) by the priority
// of §3.5 under a frame budget, with the deterministic cost model of
// penumbra/shadows/projection_cost_model.h (RTShadow §3.5). The engine is
// projection_shadows.cpp.
#include "penumbra/shadows/registry.h"
#include "projection_params.h"

namespace penumbra {

AlgorithmInfo heuristicAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "heuristic";
  info.summary = "projection shadows: detailed, correct or vague per shadow by priority, under a frame budget";
  info.reference = "Heuristical Real-time Shadows (RTShadow; ../shared/papers/heuristical-real-time-shadows.txt), §3.5";
  info.params = heuristicParams();
  for (const ParamSpec& p : detailedParams()) info.params.push_back(p);
  for (const ParamSpec& p : vagueParams()) info.params.push_back(p);
  info.lights = kAreaLights | kPointLights;  // projected from points on the light, not from a sun
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    ProjectionShadowSettings s;
    s.mode = ProjectionMode::Heuristic;
    readProjectionParams("heuristic", ps, s);
    return makeProjectionShadows(s);
  };
  return info;
}

}  // namespace penumbra
