#include "penumbra/render/frame_renderer.h"

#include <algorithm>

#include "penumbra/core/error.h"
#include "penumbra/core/interrupt.h"
#include "penumbra/core/memory.h"
#include "penumbra/core/parallel.h"
#include "penumbra/core/timer.h"
#include "penumbra/raster/footprint.h"
#include "penumbra/render/shading.h"

#include <algorithm>
#include <cmath>

namespace penumbra {

namespace {
constexpr int kMaxImage = 16384;
constexpr int kMaxRefinementRounds = 64;

/// A tile width and height (0 = the width), 4..256 pixels each.
void checkTile(const char* name, int width, int height) {
  if (width < 4 || width > 256) optionError(name, width, "must be in [4, 256]");
  if (height != 0 && (height < 4 || height > 256))
    optionError(name, detail::concat(width, "x", height), "the tile height must be in [4, 256]");
}

void checkSize(const char* name, const glm::ivec2& s) {
  if (s.x < 1 || s.y < 1 || s.x > kMaxImage || s.y > kMaxImage)
    optionError(name, detail::concat(s.x, "x", s.y), "width and height must be in [1, ", kMaxImage, "]");
}
}  // namespace

void validateRenderOptions(const RenderOptions& o) {
  checkTile("tile_size", o.tileSize, o.tileHeight);
  checkTile("light_tile_size", o.lightTileSize, o.lightTileHeight);
  if (o.threads < 0 || o.threads > kMaxThreads)
    optionError("threads", o.threads, "must be in [0, ", kMaxThreads, "] (0 = all hardware threads)");
  if (o.resolution) checkSize("resolution", *o.resolution);
  if (o.mapSize) checkSize("map_size", *o.mapSize);
  if (!(o.sizeScale > 0.0 && o.sizeScale <= 16.0)) optionError("scale", o.sizeScale, "must be in (0, 16]");
}

glm::ivec2 shardRows(int height, int index, int count) {
  PENUMBRA_CHECK(count >= 1 && index >= 0 && index < count, "shard ", index, "/", count);
  const auto at = [&](int i) { return static_cast<int>(static_cast<long long>(height) * i / count); };
  return {at(index), at(index + 1)};
}

void MemoryEstimate::add(const std::string& part, std::uint64_t bytes) {
  for (auto& [name, b] : parts)
    if (name == part) {
      b += bytes;
      return;
    }
  parts.emplace_back(part, bytes);
}

std::uint64_t MemoryEstimate::total() const {
  std::uint64_t t = 0;
  for (const auto& [name, b] : parts) t += b;
  return t;
}

std::string MemoryEstimate::describe() const {
  auto sorted = parts;
  std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  std::string s;
  for (const auto& [name, b] : sorted)
    if (b > 0) s += (s.empty() ? "" : ", ") + name + " " + formatBytes(b);
  return s;
}

std::uint64_t memoryLimit(const RenderOptions& o) { return o.maxMemory ? o.maxMemory : defaultMemoryLimit(); }

MemoryEstimate estimateRunMemory(const Scene& scene, const RenderOptions& options,
                                 const std::vector<const ShadowAlgorithm*>& algorithms) {
  // Sizes as the pipeline will allocate them (render(), the rasterizer, the
  // writers of app/outputs.h); every part is an upper bound up to small constants.
  MemoryEstimateContext ctx;
  ctx.viewWidth = options.resolution ? options.resolution->x : scene.camera.width;
  ctx.viewHeight = options.resolution ? options.resolution->y : scene.camera.height;
  for (const Object& o : scene.objects) {
    ctx.triangles += o.mesh->triangles.size();
    ctx.vertices += o.mesh->positions.size();
  }
  for (const Light& l : scene.lights)
    ctx.lightMaps.push_back(options.mapSize ? *options.mapSize : glm::ivec2(l.map.width, l.map.height));
  const std::uint64_t px = ctx.pixels(), lights = scene.lights.size();
  MemoryEstimate e;
  e.add("loaded", currentResidentBytes());
  e.add("view samples", sizeof(ViewSample) * px);
  std::uint64_t mapBytes = 0, maskWords = 0, algoBytes = 0;
  for (const ShadowAlgorithm* a : algorithms) {
    const AlgorithmMemory m = a->estimateMemory(ctx);
    mapBytes = std::max<std::uint64_t>(mapBytes, (m.triIds ? 8 : 4) * m.mapTexels);
    maskWords = std::max(maskWords, m.maskWords);
    algoBytes += m.bytes;
  }
  // Visibility (4 B) per light, linear RGB (12 B), the masks copied per light.
  e.add("frame buffers", px * (4 * lights + 12 + 8 * maskWords * lights));
  // Clip, outcode and snapped vertex (52 B), set-up triangle and bin entries (~100 B),
  // bin counters (at most 2^22 x 4 B) and tile buffers.
  e.add("rasterizer", 52 * ctx.vertices + 100 * ctx.triangles + (std::uint64_t(17) << 20));
  e.add("world geometry", 24 * ctx.vertices + 16 * ctx.triangles);
  e.add("light maps", mapBytes);
  e.add("algorithms", algoBytes);
  // image.png (3 B), visibility.exr (4 B per light), position.exr (16 B), normal.exr
  // (12 B) alive together, one encoded file (at most its raw size), the masks file.
  e.add("outputs", px * (31 + 4 * lights + 16 + 8 * maskWords * lights));
  return e;
}

void checkMemoryLimit(const MemoryEstimate& e, std::uint64_t limit) {
  if (e.total() <= limit) return;
  optionError("max_memory", formatBytes(limit), "the run needs about ", formatBytes(e.total()), " (", e.describe(),
              "); lower the resolution, the map sizes or the sample count, or raise the limit");
}

Scene sceneForRun(const Scene& scene, int frame, const RenderOptions& o) {
  Scene s = scene.atFrame(frame);
  if (o.resolution) {
    s.camera.width = o.resolution->x;
    s.camera.height = o.resolution->y;
  }
  if (o.mapSize)
    for (Light& l : s.lights) {
      l.map.width = o.mapSize->x;
      l.map.height = o.mapSize->y;
    }
  if (o.sizeScale != 1.0) {
    auto scaled = [&](int v, const char* what) {
      const long long r = std::max(1LL, std::llround(v * o.sizeScale));
      if (r > kMaxImage) optionError("scale", o.sizeScale, what, " ", v, " scaled to ", r, " exceeds ", kMaxImage);
      return static_cast<int>(r);
    };
    s.camera.width = scaled(s.camera.width, "camera width");
    s.camera.height = scaled(s.camera.height, "camera height");
    for (Light& l : s.lights) {
      l.map.width = scaled(l.map.width, "map width");
      l.map.height = scaled(l.map.height, "map height");
    }
  }
  return s;
}

struct FrameRenderer::Impl {
  RenderOptions options;
  ThreadPool pool;
  TileRasterizer raster;
  FrameOutput out;
  ViewSampleBuffer bandView;  // the view samples of the rows band only (RenderOptions::rows)
  std::vector<LightDepthMap> spareMaps;  // maps of longer earlier plans, kept for their buffers
  explicit Impl(const RenderOptions& o) : options(o), pool(o.threads) {}
};

FrameRenderer::FrameRenderer(const RenderOptions& options) {
  validateRenderOptions(options);
  impl_ = std::make_unique<Impl>(options);
}
FrameRenderer::~FrameRenderer() = default;

const RenderOptions& FrameRenderer::options() const { return impl_->options; }
const FrameOutput& FrameRenderer::last() const { return impl_->out; }
int FrameRenderer::threads() const { return impl_->pool.threads(); }
RasterConfig FrameRenderer::rasterConfig() const { return impl_->options.cameraRaster(); }
RasterConfig FrameRenderer::lightRasterConfig() const { return impl_->options.lightRaster(); }

const FrameOutput& FrameRenderer::render(const Scene& scene, int frame, ShadowAlgorithm& algorithm,
                                         const std::string& progressLabel) {
  checkInterrupt();  // a safe point; parallel loops inside are others (core/interrupt.h)
  Impl& im = *impl_;
  FrameOutput& o = im.out;
  o.frame = frame;
  o.scene = sceneForRun(scene, frame, im.options);
  o.timings = FrameTimings{};
  const RasterConfig cfg = rasterConfig(), lightCfg = lightRasterConfig();
  im.pool.execute([&] {
    const Stopwatch total;
    double footprintMs = 0.0;
    Stopwatch t;
    buildWorldGeometry(o.scene, o.world);
    checkWorldExtent(o.scene, o.world, frame);
    o.timings.worldBuild = t.ms();

    t.restart();
    o.camera = makeCameraView(o.scene.camera, o.world);
    renderViewSamples(im.raster, o.camera, o.world, cfg, o.view);
    o.viewStats = im.raster.stats();
    o.timings.viewRaster = t.ms();
    // A band of rows: the shadow pass sees the band's view samples only.
    const ViewSampleBuffer* shadowView = &o.view;
    if (im.options.rows) {
      const int y0 = std::clamp(im.options.rows->x, 0, o.view.height), y1 = std::clamp(im.options.rows->y, y0, o.view.height);
      im.bandView.resize(o.view.width, o.view.height);
      for (int y = 0; y < o.view.height; ++y)
        for (int x = 0; x < o.view.width; ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * o.view.width + x;
          im.bandView.samples[i] = y >= y0 && y < y1 ? o.view.samples[i] : ViewSample{};
        }
      shadowView = &im.bandView;
    }

    t.restart();
    algorithm.enableAovs(im.options.aovs);
    algorithm.beginFrame(FrameContext{o.scene, o.world, frame, im.options.seed});
    o.timings.mapBuild += t.ms();

    const std::size_t nl = o.scene.lights.size();
    o.lights.resize(nl);
    for (std::size_t li = 0; li < nl; ++li) {
      checkInterrupt();
      const Light& light = o.scene.lights[li];
      LightOutput& L = o.lights[li];
      L.lightPlanMs = L.lightRasterMs = L.mapBuildMs = L.shadowMs = 0.0;

      // The algorithm's plan, executed here: the pipeline owns the rasterizer. Then
      // refinement rounds (adaptive maps) until the algorithm asks for no more.
      LightPassContext ctx{light, li, o.camera, o.view, o.world, lightCfg};
      ctx.cameraRaster = cfg;
      t.restart();
      std::vector<LightPass> plan = algorithm.planLightPasses(ctx);
      L.lightPlanMs += t.ms();
      // Maps beyond the plan's count go to a spare pool with their buffers, and
      // longer plans take them back, so that alternating algorithms (compare) with
      // different pass counts does not free and re-fault their memory every frame.
      auto keepMaps = [&](std::size_t n) {
        while (L.maps.size() > n) {
          im.spareMaps.push_back(std::move(L.maps.back()));
          L.maps.pop_back();
        }
        while (L.maps.size() < n) {
          if (im.spareMaps.empty()) {
            L.maps.emplace_back();
            continue;
          }
          L.maps.push_back(std::move(im.spareMaps.back()));
          im.spareMaps.pop_back();
        }
      };
      std::size_t done = 0;
      L.passes.clear();
      for (int round = 0; !plan.empty(); ++round) {
        PENUMBRA_CHECK(round < kMaxRefinementRounds, "light ", li, ": more than ", kMaxRefinementRounds,
                       " refinement rounds");
        keepMaps(done + plan.size());
        L.passes.resize(done + plan.size());
        for (std::size_t k = 0; k < plan.size(); ++k) {
          t.restart();
          LightDepthMap& map = L.maps[done + k];
          if (plan[k].geometry)
            renderLightMap(im.raster, plan[k].view, plan[k].geometry->wsPositions, plan[k].geometry->triangles,
                           plan[k].raster, map, LightMapPayloads{plan[k].triIds});
          else
            renderLightMap(im.raster, plan[k].view, o.world, plan[k].raster, map, LightMapPayloads{plan[k].triIds});
          L.passes[done + k] = LightPassOutput{plan[k].label, plan[k].raster, im.raster.stats(), t.ms()};
          L.lightRasterMs += L.passes[done + k].ms;
        }
        done += plan.size();
        t.restart();
        ctx.rendered = L.maps;
        plan = algorithm.refineLightPasses(ctx);
        L.lightPlanMs += t.ms();
      }
      keepMaps(done);
      o.timings.lightPlan += L.lightPlanMs;
      o.timings.lightRaster += L.lightRasterMs;

      std::unique_ptr<Progress> progress;
      if (!progressLabel.empty())
        progress = std::make_unique<Progress>(progressLabel + " light " + std::to_string(li) + " frame " +
                                                  std::to_string(frame),
                                              static_cast<std::uint64_t>(o.view.height));
      const ShadowInputs in{o.view, o.camera, o.world, light, li, L.maps, im.options.seed, progress.get()};
      const ShadowInputs inBand{*shadowView, o.camera, o.world, light, li, L.maps, im.options.seed, progress.get()};
      t.restart();
      algorithm.buildMaps(in);
      L.mapBuildMs = t.ms();
      o.timings.mapBuild += L.mapBuildMs;

      t.restart();
      L.visibility.resize(o.view.samples.size());
      algorithm.computeVisibility(inBand, L.visibility);
      L.shadowMs = t.ms();
      o.timings.shadow += L.shadowMs;
      if (progress) progress->finish();
      L.counters = algorithm.counters();
      if (const SampleMasks* m = algorithm.sampleMasks()) L.masks = *m;
      else L.masks = SampleMasks{};
      const std::span<const Aov> aovs = algorithm.aovs();
      L.aovs.assign(aovs.begin(), aovs.end());
      L.texelFootprint.clear();
      if (im.options.texelFootprint) {
        // A measurement, not part of the frame: its time is left out of `total`.
        const Stopwatch measure;
        std::vector<std::int32_t> mapIndex(o.view.samples.size(), -1);
        if (!L.maps.empty()) algorithm.mapOfPixels(in, mapIndex);
        L.texelFootprint.resize(o.view.samples.size());
        parallelFor(0, o.view.samples.size(), 4096, [&](std::size_t p) {
          const int m = mapIndex[p];
          L.texelFootprint[p] =
              m < 0 ? 0.0f
                    : static_cast<float>(texelFootprintPixels(o.camera, L.maps[static_cast<std::size_t>(m)].view,
                                                              o.view.samples[p], p % o.view.width, p / o.view.width));
        });
        footprintMs += measure.ms();
      }
    }
    o.algorithmReport = algorithm.frameReport();
    t.restart();
    std::vector<std::span<const float>> vis;
    for (const LightOutput& L : o.lights) vis.emplace_back(L.visibility);
    shadeFrame(o.scene, o.view, vis, o.linearRgb);
    o.timings.shade = t.ms();
    o.timings.total = total.ms() - footprintMs;
  });
  return o;
}

}  // namespace penumbra
