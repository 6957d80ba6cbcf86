#include "penumbra/study/run.h"

#include <sys/resource.h>

#include <algorithm>
#include <array>
#include <chrono>

#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"
#include "penumbra/core/sampling.h"
#include "penumbra/core/timer.h"
#include "penumbra/render/shading.h"
#include "penumbra/rt/embree_scene.h"
#include "penumbra/rt/shadow_rays.h"

namespace penumbra {

namespace {

double processCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

}  // namespace

TimingStats timingStats(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  const double median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  return {median, v.front()};
}

RunResult runRender(FrameRenderer& renderer, const Scene& scene, int frame, ShadowAlgorithm& algorithm, int repeat,
                    const std::string& progressLabel) {
  PENUMBRA_CHECK(repeat >= 1, "repeat=", repeat);
  RunResult r;
  r.repeat = repeat;
  std::vector<double> world, view, shade, total, frameRaster, frameMaps, frameShadow, frameStages;
  std::vector<std::vector<double>> shadow, mapBuild, lightPlan, lightRaster;
  // Per-stage raster times of every repetition: [pass][stage] (pass 0 = view, then
  // each light's passes in order), for their medians.
  std::vector<std::array<std::vector<double>, 5>> stageMs;
  auto addStages = [&](std::size_t k, const RasterStats& s, double passMs) {
    if (stageMs.size() <= k) stageMs.resize(k + 1);
    const double v[5] = {s.msTransformSetup, s.msBinning, s.msRaster, s.msResolve, passMs};
    for (int i = 0; i < 5; ++i) stageMs[k][i].push_back(v[i]);
  };
  const double cpu0 = processCpuSeconds();
  const Stopwatch wall;
  for (int rep = 0; rep < repeat; ++rep) {
    const FrameOutput& f = renderer.render(scene, frame, algorithm, rep == 0 ? progressLabel : "");
    world.push_back(f.timings.worldBuild);
    view.push_back(f.timings.viewRaster);
    shade.push_back(f.timings.shade);
    total.push_back(f.timings.total);
    frameRaster.push_back(f.timings.lightRaster);
    frameMaps.push_back(f.timings.mapBuild);
    frameShadow.push_back(f.timings.shadow);
    frameStages.push_back(f.timings.lightPlan + f.timings.lightRaster + f.timings.mapBuild + f.timings.shadow);
    const std::size_t nl = f.lights.size();
    {
      std::size_t k = 0;
      addStages(k++, f.viewStats, f.timings.viewRaster);
      for (const LightOutput& lo : f.lights)
        for (const LightPassOutput& p : lo.passes) addStages(k++, p.stats, p.ms);
    }
    shadow.resize(nl);
    mapBuild.resize(nl);
    lightPlan.resize(nl);
    lightRaster.resize(nl);
    for (std::size_t l = 0; l < nl; ++l) {
      shadow[l].push_back(f.lights[l].shadowMs);
      mapBuild[l].push_back(f.lights[l].mapBuildMs);
      lightPlan[l].push_back(f.lights[l].lightPlanMs);
      lightRaster[l].push_back(f.lights[l].lightRasterMs);
    }
    if (rep > 0) continue;
    r.width = f.view.width;
    r.height = f.view.height;
    r.covered.resize(f.view.samples.size());
    for (std::size_t i = 0; i < r.covered.size(); ++i) r.covered[i] = f.view.samples[i].covered() ? 1 : 0;
    if (const std::vector<ReceiverPlane> planes = receiverPlanes(f.scene); !planes.empty()) {
      const std::vector<std::int32_t> tri = receiverTriangles(f.scene, f.world, planes);
      r.receiver.resize(f.view.samples.size());
      for (std::size_t i = 0; i < r.receiver.size(); ++i) {
        const ViewSample& v = f.view.samples[i];
        r.receiver[i] = v.covered() && tri[v.triId] != kNoReceiver ? 1 : 0;
      }
    }
    r.viewStats = f.viewStats;
    r.triangles = f.world.triangles.size();
    r.lights.resize(nl);
    for (std::size_t l = 0; l < nl; ++l) {
      LightRun& L = r.lights[l];
      L.name = f.scene.lights[l].name;
      L.visibility.assign(f.lights[l].visibility.begin(), f.lights[l].visibility.end());
      L.masks = f.lights[l].masks;
      L.aovs = f.lights[l].aovs;
      L.counters = f.lights[l].counters;
      L.passes = f.lights[l].passes;
      L.texelFootprint = f.lights[l].texelFootprint;
      unshadowedLuminance(f.scene, f.view, l, L.unshadowed);
    }
  }
  const double wallSeconds = wall.seconds();
  r.cpuUse = wallSeconds > 0.0 ? (processCpuSeconds() - cpu0) / wallSeconds : 0.0;
  r.threads = renderer.threads();
  r.worldBuildMs = timingStats(world);
  r.viewRasterMs = timingStats(view);
  r.shadeMs = timingStats(shade);
  r.totalMs = timingStats(total);
  r.lightRasterMs = timingStats(frameRaster);
  r.mapBuildMs = timingStats(frameMaps);
  r.shadowMs = timingStats(frameShadow);
  r.shadowStagesMs = timingStats(frameStages);
  // Stage times: medians over the repetitions (the counters are the same in every one).
  {
    std::size_t k = 0;
    auto median = [&](RasterStats& s, double* passMs) {
      if (k >= stageMs.size() || stageMs[k][0].size() != static_cast<std::size_t>(repeat)) return;
      s.msTransformSetup = timingStats(stageMs[k][0]).median;
      s.msBinning = timingStats(stageMs[k][1]).median;
      s.msRaster = timingStats(stageMs[k][2]).median;
      s.msResolve = timingStats(stageMs[k][3]).median;
      if (passMs) *passMs = timingStats(stageMs[k][4]).median;
      ++k;
    };
    median(r.viewStats, nullptr);
    for (LightRun& L : r.lights)
      for (LightPassOutput& p : L.passes) median(p.stats, &p.ms);
  }
  for (std::size_t l = 0; l < r.lights.size(); ++l) {
    r.lights[l].shadowMs = timingStats(shadow[l]);
    r.lights[l].mapBuildMs = timingStats(mapBuild[l]);
    r.lights[l].lightPlanMs = timingStats(lightPlan[l]);
    r.lights[l].lightRasterMs = timingStats(lightRaster[l]);
  }
  return r;
}

void truthFrom(const RunResult& r, TruthData& t) {
  t.width = r.width;
  t.height = r.height;
  t.covered.assign(r.covered.begin(), r.covered.end());
  t.receiver.assign(r.receiver.begin(), r.receiver.end());
  const std::size_t nl = r.lights.size();
  t.visibility.resize(nl);
  t.masks.resize(nl);
  t.weights.resize(nl);
  for (std::size_t l = 0; l < nl; ++l) {
    const LightRun& L = r.lights[l];
    t.visibility[l].assign(L.visibility.begin(), L.visibility.end());
    t.weights[l].assign(L.unshadowed.begin(), L.unshadowed.end());
    SampleMasks& m = t.masks[l];
    m.width = L.masks.width;
    m.height = L.masks.height;
    m.samples = L.masks.samples;
    m.wordsPerPixel = L.masks.wordsPerPixel;
    m.sampleSet = L.masks.sampleSet;
    m.bits.assign(L.masks.bits.begin(), L.masks.bits.end());
  }
  t.overlap.clear();
}

std::vector<double> temporalPerLight(const std::vector<std::vector<float>>& v,
                                     const std::vector<std::vector<float>>& vPrev, const TruthData& t,
                                     const TruthData& tp) {
  std::vector<double> perLight;
  if (t.width != tp.width || t.height != tp.height || v.size() != vPrev.size() || v.size() > t.visibility.size() ||
      v.size() > tp.visibility.size())
    return perLight;
  for (std::size_t l = 0; l < v.size(); ++l)
    perLight.push_back(
        temporalInstability(v[l], vPrev[l], t.visibility[l], tp.visibility[l], t.covered, tp.covered, t.width, t.height));
  return perLight;
}

std::vector<std::vector<std::uint8_t>> overlapRegions(const FrameOutput& f, int samples, std::uint64_t seed) {
  const std::size_t nObj = f.scene.objects.size(), n = f.view.samples.size();
  std::vector<std::vector<std::uint8_t>> shadowers(f.scene.lights.size(), std::vector<std::uint8_t>(n, 0));
  if (nObj < 2) return shadowers;  // no two occluders: no overlap
  // One Embree scene per object: its triangles alone.
  std::vector<std::unique_ptr<EmbreeScene>> perObject(nObj);
  for (std::size_t o = 0; o < nObj; ++o) {
    WorldGeometry w;
    w.wsPositions = f.world.wsPositions;
    w.wsNormals = f.world.wsNormals;
    for (std::size_t t = 0; t < f.world.triangles.size(); ++t)
      if (f.world.triObject[t] == o) {
        w.triangles.push_back(f.world.triangles[t]);
        w.triObject.push_back(static_cast<std::uint32_t>(o));
      }
    if (w.triangles.empty()) continue;
    perObject[o] = std::make_unique<EmbreeScene>();
    perObject[o]->build(w);
  }
  for (std::size_t l = 0; l < f.scene.lights.size(); ++l) {
    const LightSampleSet set({samples, SamplePattern::Jittered, seed, false}, l);
    const std::vector<glm::vec3> ws = set.worldPositions(f.scene.lights[l].emitter());
    // A sun's samples are directions: the horizon rule takes p = 0 and the rays have
    // no end, as the reference's (rt/shadow_rays.h).
    const bool dirs = f.scene.lights[l].directional();
    std::vector<std::uint8_t>& out = shadowers[l];
    parallelFor(0, n, 256, [&](std::size_t p) {
      const ViewSample& s = f.view.samples[p];
      if (!s.covered()) return;
      const glm::vec3 origin = offsetRayOrigin(s.wsPos, s.wsGeomNormal);
      int count = 0;
      for (std::size_t o = 0; o < nObj && count < 2; ++o) {
        if (!perObject[o] || o == s.objectId) continue;
        bool hit = false;
        for (const glm::vec3& q : ws) {
          // The receiver's own shadow, not object o's.
          if (!aboveHorizon(s.wsGeomNormal, dirs ? glm::vec3(0.0f) : s.wsPos, q)) continue;
          if (shadowRayOccluded(*perObject[o], origin, q, dirs)) {
            hit = true;
            break;
          }
        }
        count += hit;
      }
      out[p] = count >= 2 ? 1 : 0;
    });
  }
  return shadowers;
}

namespace {

LightMetrics lightMetrics(std::span<const float> v, const TruthData& t, std::size_t l, const MetricSettings& ms) {
  LightMetrics m;
  m.m = computeMetrics(v, t.visibility[l], t.covered, t.width, t.height);
  m.artifacts = countArtifacts(v, t.visibility[l], t.covered, t.width, t.height, ms.artifactThreshold,
                               static_cast<std::uint64_t>(ms.artifactMinPixels));
  m.aliasing = computeAliasing(v, t.visibility[l], t.covered, {}, t.width, t.height);
  if (!t.receiver.empty()) m.receiver = computeMetrics(v, t.visibility[l], t.receiver, t.width, t.height);
  if (l < t.overlap.size() && !t.overlap[l].empty())
    m.overlap = regionErrorStats(v, t.visibility[l], t.overlap[l], t.width, t.height);
  return m;
}

ErrorStats combinedStats(const std::vector<std::span<const float>>& vis, const TruthData& t) {
  std::vector<std::span<const float>> refs, weights;
  for (std::size_t l = 0; l < t.visibility.size(); ++l) {
    refs.emplace_back(t.visibility[l]);
    weights.emplace_back(t.weights[l]);
  }
  const std::vector<float> a = combinedVisibility(vis, weights), b = combinedVisibility(refs, weights);
  return regionErrorStats(a, b, t.covered, t.width, t.height);
}

}  // namespace

CellMetrics evaluate(const RunResult& run, const TruthData& truth, const MetricSettings& ms) {
  PENUMBRA_CHECK(run.width == truth.width && run.height == truth.height && run.lights.size() == truth.visibility.size(),
                 "run ", run.width, "x", run.height, " lights ", run.lights.size(), " truth ", truth.width, "x",
                 truth.height, " lights ", truth.visibility.size());
  CellMetrics c;
  std::vector<std::span<const float>> vis;
  for (std::size_t l = 0; l < run.lights.size(); ++l) {
    const LightRun& L = run.lights[l];
    LightMetrics m = lightMetrics(L.visibility, truth, l, ms);
    if (!L.masks.empty() && l < truth.masks.size() && !truth.masks[l].empty() &&
        L.masks.sampleSet == truth.masks[l].sampleSet)
      m.sampleAgreement = sampleAgreement(L.masks.bits, truth.masks[l].bits, truth.covered, L.masks.samples,
                                          L.masks.wordsPerPixel);
    c.lights.push_back(std::move(m));
    vis.emplace_back(L.visibility);
  }
  c.combined = combinedStats(vis, truth);
  return c;
}

CellMetrics evaluate(const std::vector<std::vector<float>>& visibility, const TruthData& truth,
                     const MetricSettings& ms) {
  PENUMBRA_CHECK(visibility.size() == truth.visibility.size(), "lights ", visibility.size(), " truth ",
                 truth.visibility.size());
  CellMetrics c;
  std::vector<std::span<const float>> vis;
  for (std::size_t l = 0; l < visibility.size(); ++l) {
    c.lights.push_back(lightMetrics(visibility[l], truth, l, ms));
    vis.emplace_back(visibility[l]);
  }
  c.combined = combinedStats(vis, truth);
  return c;
}

}  // namespace penumbra
