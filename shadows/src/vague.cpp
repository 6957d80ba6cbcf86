// `vague`: every shadow as a quad or an ellipse with its hull's area and axes
// (RTShadow §3.3, §4.2). The engine is projection_shadows.cpp; the method and its
// limits are documented in penumbra/shadows/projection_shadows.h.
#include "penumbra/shadows/registry.h"
#include "projection_params.h"

namespace penumbra {

AlgorithmInfo vagueAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "vague";
  info.summary = "projection shadows, vague tier: a quad or ellipse with the hull's area and orientation, on receiver planes";
  info.reference = "Heuristical Real-time Shadows (RTShadow; ../shared/papers/heuristical-real-time-shadows.txt), §3.3 and §4.2";
  info.lights = kAreaLights | kPointLights;  // projected from points on the light, not from a sun
  info.params = vagueParams();
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    ProjectionShadowSettings s;
    s.mode = ProjectionMode::Vague;
    readProjectionParams("vague", ps, s);
    return makeProjectionShadows(s);
  };
  return info;
}

}  // namespace penumbra
