// `correct`: every shadow as its hull polygon, drawn hard onto its receiver plane
// (RTShadow §3.2, §4.3). The engine is projection_shadows.cpp; the method and its
// limits are documented in penumbra/shadows/projection_shadows.h.
#include "penumbra/shadows/registry.h"
#include "projection_params.h"

namespace penumbra {

AlgorithmInfo correctAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "correct";
  info.summary = "projection shadows, correct tier: the convex hull of the projected occluder, hard, on receiver planes";
  info.reference = "Heuristical Real-time Shadows (RTShadow; ../shared/papers/heuristical-real-time-shadows.txt), §3.2 and §4.3; J. Blinn, Me and my (fake) "
                   "shadow, 1988";
  info.lights = kAreaLights | kPointLights;  // projected from points on the light, not from a sun
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    ProjectionShadowSettings s;
    s.mode = ProjectionMode::Correct;
    readProjectionParams("correct", ps, s);
    return makeProjectionShadows(s);
  };
  return info;
}

}  // namespace penumbra
