// `detailed`: every shadow as K hard projections from K positions on the light,
// accumulated (RTShadow §3.1, §4.4). The engine is projection_shadows.cpp; the
// method and its limits are documented in penumbra/shadows/projection_shadows.h.
#include "penumbra/shadows/registry.h"
#include "projection_params.h"

namespace penumbra {

AlgorithmInfo detailedAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "detailed";
  info.summary = "projection shadows, detailed tier: K jittered hard projections accumulated, scissored or not";
  info.reference = "Heuristical Real-time Shadows (RTShadow; ../shared/papers/heuristical-real-time-shadows.txt), §3.1 and §4.4";
  info.params = detailedParams();
  info.lights = kAreaLights | kPointLights;  // projected from points on the light, not from a sun
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    ProjectionShadowSettings s;
    s.mode = ProjectionMode::Detailed;
    readProjectionParams("detailed", ps, s);
    return makeProjectionShadows(s);
  };
  return info;
}

}  // namespace penumbra
