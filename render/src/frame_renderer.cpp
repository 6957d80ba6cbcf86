#include "penumbra/render/frame_renderer.h"

#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"
#include "penumbra/core/timer.h"
#include "penumbra/render/shading.h"

namespace penumbra {

namespace {
constexpr int kMaxImage = 16384;

void checkSize(const char* name, const glm::ivec2& s) {
  if (s.x < 1 || s.y < 1 || s.x > kMaxImage || s.y > kMaxImage)
    optionError(name, detail::concat(s.x, "x", s.y), "width and height must be in [1, ", kMaxImage, "]");
}
}  // namespace

void validateRenderOptions(const RenderOptions& o) {
  if (o.tileSize < 4 || o.tileSize > 256) optionError("tile_size", o.tileSize, "must be in [4, 256]");
  if (o.threads < 0) optionError("threads", o.threads, "must be >= 0 (0 = all hardware threads)");
  if (o.resolution) checkSize("resolution", *o.resolution);
  if (o.mapSize) checkSize("map_size", *o.mapSize);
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
  return s;
}

struct FrameRenderer::Impl {
  RenderOptions options;
  ThreadPool pool;
  TileRasterizer raster;
  FrameOutput out;
  std::vector<LightDepthMap> spareMaps;  // maps of longer earlier plans, kept for their buffers
  explicit Impl(const RenderOptions& o) : options(o), pool(o.threads) {}
};

FrameRenderer::FrameRenderer(const RenderOptions& options) {
  validateRenderOptions(options);
  impl_ = std::make_unique<Impl>(options);
}
FrameRenderer::~FrameRenderer() = default;

const RenderOptions& FrameRenderer::options() const { return impl_->options; }
int FrameRenderer::threads() const { return impl_->pool.threads(); }
RasterConfig FrameRenderer::rasterConfig() const { return RasterConfig{impl_->options.tileSize, impl_->options.cull, false}; }

const FrameOutput& FrameRenderer::render(const Scene& scene, int frame, ShadowAlgorithm& algorithm,
                                         const std::string& progressLabel) {
  Impl& im = *impl_;
  FrameOutput& o = im.out;
  o.frame = frame;
  o.scene = sceneForRun(scene, frame, im.options);
  o.timings = FrameTimings{};
  const RasterConfig cfg = rasterConfig();
  im.pool.execute([&] {
    const Stopwatch total;
    Stopwatch t;
    buildWorldGeometry(o.scene, o.world);
    o.timings.worldBuild = t.ms();

    t.restart();
    o.camera = makeCameraView(o.scene.camera, o.world);
    renderViewSamples(im.raster, o.camera, o.world, cfg, o.view);
    o.viewStats = im.raster.stats();
    o.timings.viewRaster = t.ms();

    t.restart();
    algorithm.beginFrame(FrameContext{o.scene, o.world, frame, im.options.seed});
    o.timings.mapBuild += t.ms();

    const std::size_t nl = o.scene.lights.size();
    o.lights.resize(nl);
    for (std::size_t li = 0; li < nl; ++li) {
      const Light& light = o.scene.lights[li];
      LightOutput& L = o.lights[li];
      L.lightRasterMs = L.mapBuildMs = L.shadowMs = 0.0;

      // The algorithm's plan, executed here: the pipeline owns the rasterizer.
      const std::vector<LightPass> plan =
          algorithm.planLightPasses(LightPassContext{light, li, o.camera, o.view, o.world, cfg});
      // Maps beyond this plan's count go to a spare pool with their buffers, and
      // longer plans take them back, so that alternating algorithms (compare) with
      // different pass counts does not free and re-fault their memory every frame.
      while (L.maps.size() > plan.size()) {
        im.spareMaps.push_back(std::move(L.maps.back()));
        L.maps.pop_back();
      }
      while (L.maps.size() < plan.size()) {
        if (im.spareMaps.empty()) {
          L.maps.emplace_back();
          continue;
        }
        L.maps.push_back(std::move(im.spareMaps.back()));
        im.spareMaps.pop_back();
      }
      L.passes.resize(plan.size());
      for (std::size_t k = 0; k < plan.size(); ++k) {
        t.restart();
        if (plan[k].geometry)
          renderLightMap(im.raster, plan[k].view, plan[k].geometry->wsPositions, plan[k].geometry->triangles,
                         plan[k].raster, L.maps[k], LightMapPayloads{plan[k].triIds});
        else
          renderLightMap(im.raster, plan[k].view, o.world, plan[k].raster, L.maps[k], LightMapPayloads{plan[k].triIds});
        L.passes[k] = LightPassOutput{plan[k].label, plan[k].raster, im.raster.stats(), t.ms()};
        L.lightRasterMs += L.passes[k].ms;
      }
      o.timings.lightRaster += L.lightRasterMs;

      std::unique_ptr<Progress> progress;
      if (!progressLabel.empty())
        progress = std::make_unique<Progress>(progressLabel + " light " + std::to_string(li) + " frame " +
                                                  std::to_string(frame),
                                              static_cast<std::uint64_t>(o.view.height));
      const ShadowInputs in{o.view, o.camera, o.world, light, li, L.maps, im.options.seed, progress.get()};
      t.restart();
      algorithm.buildMaps(in);
      L.mapBuildMs = t.ms();
      o.timings.mapBuild += L.mapBuildMs;

      t.restart();
      L.visibility.resize(o.view.samples.size());
      algorithm.computeVisibility(in, L.visibility);
      L.shadowMs = t.ms();
      o.timings.shadow += L.shadowMs;
      if (progress) progress->finish();
      L.counters = algorithm.counters();
      if (const SampleMasks* m = algorithm.sampleMasks()) L.masks = *m;
      else L.masks = SampleMasks{};
    }
    o.algorithmReport = algorithm.frameReport();
    t.restart();
    std::vector<std::span<const float>> vis;
    for (const LightOutput& L : o.lights) vis.emplace_back(L.visibility);
    shadeFrame(o.scene, o.view, vis, o.linearRgb);
    o.timings.shade = t.ms();
    o.timings.total = total.ms();
  });
  return o;
}

}  // namespace penumbra
