#include "penumbra/shadows/frame_renderer.h"

#include <chrono>

#include <tbb/info.h>
#include <tbb/task_arena.h>

#include "penumbra/scenes/error.h"
#include "penumbra/shadows/shading.h"

namespace penumbra {

namespace {
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }
}  // namespace

struct FrameRenderer::Impl {
  RenderOptions options;
  tbb::task_arena arena;
  TileRasterizer raster;
  FrameOutput out;
  explicit Impl(const RenderOptions& o)
      : options(o), arena(o.threads > 0 ? o.threads : tbb::info::default_concurrency()) {}
};

FrameRenderer::FrameRenderer(const RenderOptions& options) : impl_(std::make_unique<Impl>(options)) {
  if (options.tileSize < 4 || options.tileSize > 256)
    inputError("--tile-size ", options.tileSize, ": must be in [4, 256]");
  if (options.threads < 0) inputError("--threads ", options.threads, ": must be >= 0");
}
FrameRenderer::~FrameRenderer() = default;

int FrameRenderer::threads() const { return impl_->arena.max_concurrency(); }

const FrameOutput& FrameRenderer::render(const Scene& scene, int frame, ShadowAlgorithm& algorithm,
                                         const std::string& progressLabel) {
  Impl& im = *impl_;
  FrameOutput& o = im.out;
  o.frame = frame;
  o.scene = scene.atFrame(frame);
  o.timings = FrameTimings{};
  const RasterConfig cfg{im.options.tileSize, im.options.cull, false};
  im.arena.execute([&] {
    const auto tTotal = Clock::now();
    auto t = Clock::now();
    buildWorldGeometry(o.scene, o.world);
    o.timings.worldBuild = msSince(t);

    t = Clock::now();
    o.camera = makeCameraView(o.scene.camera, o.world);
    renderViewSamples(im.raster, o.camera, o.world, cfg, o.view);
    o.viewStats = im.raster.stats();
    o.timings.viewRaster = msSince(t);

    t = Clock::now();
    algorithm.beginFrame(FrameContext{o.scene, o.world, frame});
    o.timings.mapBuild += msSince(t);

    const std::size_t nl = o.scene.lights.size();
    o.maps.resize(nl);
    o.lightStats.resize(nl);
    o.visibility.resize(nl);
    o.counters.resize(nl);
    o.masks.resize(nl);
    o.shadowMsPerLight.assign(nl, 0.0);
    o.mapBuildMsPerLight.assign(nl, 0.0);
    for (std::size_t li = 0; li < nl; ++li) {
      const Light& light = o.scene.lights[li];
      t = Clock::now();
      renderLightMap(im.raster, makeLightView(light, o.world), o.world, cfg, o.maps[li]);
      o.lightStats[li] = im.raster.stats();
      o.timings.lightRaster += msSince(t);

      std::unique_ptr<Progress> progress;
      if (!progressLabel.empty())
        progress = std::make_unique<Progress>(progressLabel + " light " + std::to_string(li) + " frame " +
                                                  std::to_string(frame),
                                              static_cast<std::uint64_t>(o.view.height));
      const ShadowInputs in{o.view, o.camera, o.world, light, li, o.maps[li], im.options.seed, progress.get()};
      t = Clock::now();
      algorithm.buildMaps(in);
      o.mapBuildMsPerLight[li] = msSince(t);
      o.timings.mapBuild += o.mapBuildMsPerLight[li];

      t = Clock::now();
      o.visibility[li].resize(o.view.samples.size());
      algorithm.computeVisibility(in, o.visibility[li]);
      o.shadowMsPerLight[li] = msSince(t);
      o.timings.shadow += o.shadowMsPerLight[li];
      if (progress) progress->finish();
      o.counters[li] = algorithm.counters();
      if (const SampleMasks* m = algorithm.sampleMasks()) o.masks[li] = *m;
      else o.masks[li] = SampleMasks{};
    }
    t = Clock::now();
    shadeFrame(o.scene, o.view, o.visibility, o.linearRgb);
    o.timings.shade = msSince(t);
    o.timings.total = msSince(tTotal);
  });
  return o;
}

}  // namespace penumbra
