// `reference`: ground-truth visibility with Embree shadow rays.
//
// For every view sample and light, shoot one shadow ray to each of the N samples of
// the light's LightSampleSet (rt/light_samples.h) and return the visible fraction
// V = visible / N. Ray rules (horizon, origin offset, segment end) are those of
// rt/shadow_rays.h, which every sample-by-sample comparison must share. The Embree
// scene is built once and refitted for each later animation frame.
//
// This is a Monte Carlo estimate of the area-light visibility, with stratified
// samples: its error against the exact value shrinks as N grows (tested against the
// closed form on the `analytic` scenes).
#pragma once

#include "penumbra/rt/light_samples.h"
#include "penumbra/rt/shadow_rays.h"
#include "penumbra/shadows/algorithm.h"

namespace penumbra {

struct ReferenceParams {
  LightSampleSettings samples;          // count 256, jittered, seed from --seed, no rotation
  RayQuery query = RayQuery::Packet16;  // rtcOccluded16 measured fastest (bench/README.md)
  bool dumpMasks = false;               // keep per-sample occlusion bits (SampleMasks)
};

AlgorithmInfo referenceAlgorithmInfo();

}  // namespace penumbra
