// The engine of `vague`, `correct`, `detailed` and `heuristic`: projection shadows as
// objects (penumbra/shadows/projection_shadows.h, after RTShadow).
//
// Stages of a frame, and where the pipeline times them:
//   beginFrame (map_build)   every shadow entity: the centre projection and its hull
//                            (the paper's RecalculateShadow, §5.2.3), its bounds,
//                            velocity, penumbra estimate and priority; the tiers
//                            (forced, or scheduled under the budget); the vague fits
//                            and the K jittered hulls of detailed shadows; the plan.
//   planLightPasses          per light and receiver, one "hard" pass with the correct
//                            and vague polygons and K "jitter" passes with the
//                            detailed ones, as PassGeometry drawn from the camera.
//   (pipeline, light_raster) the tile rasterizer draws each pass.
//   computeVisibility        per pixel on a receiver: 0 inside a hard polygon, else
//   (shadow)                 1 - (covered jitter passes) / K: the accumulation buffer.
//
// Why the polygons are drawn from the camera. The paper draws each shadow polygon
// on the y = 0 floor with OpenGL, i.e. rasterizes it in the camera's view (§4.3),
// and accumulates jittered redraws (§4.4). Here the pipeline owns the rasterizer
// (shadows/algorithm.h), so the algorithm plans those draws as passes whose view is
// the camera and whose geometry is the polygons, lying exactly in the receiver
// plane; a pixel of the receiver is in a shadow when the rasterizer covers it, i.e.
// when the camera ray through its centre meets the plane inside the polygon (to the
// rasterizer's 1/256-pixel snapping: top-left rule, watertight fans). Passes are
// scissored (RasterConfig::scissor) to the polygons' screen bounds, as the paper
// scissors the accumulation (§4.4.1, §5.2.2); with clip=false the jitter passes and
// the accumulation cover the whole image, as without the scissor test. Scissoring
// never changes the result, only the work (tested).
//
// Departures from the paper: the accumulation counts covered jitter passes exactly
// (integers, no 8-bit accumulation buffer); shadows of different occluders overlap
// as a union in every jitter frame (the paper renders both detailed shadows into one
// accumulation buffer, §5.1); correct and vague shadows are the same polygon in every
// frame, so under them V = 0.
#include <algorithm>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "penumbra/core/error.h"
#include "penumbra/core/parallel.h"
#include "penumbra/raster/view.h"
#include "penumbra/shadows/projection_shadows.h"

namespace penumbra {

namespace {

/// Screen bounds of a polygon on a plane, seen by the camera: the pixels whose
/// centres can be covered, widened by one pixel against the difference between
/// this double-precision projection and the rasterizer's snapped one; the whole
/// image when some vertex is behind the camera's near plane (the rasterizer clips
/// it), empty when all are.
PixelRect screenBounds(const RasterView& cam, std::span<const glm::dvec3> ws) {
  const PixelRect image{0, 0, cam.width, cam.height};
  double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  int behind = 0;
  for (const glm::dvec3& p : ws) {
    if (!(cam.viewDepth(p) > cam.nearPlane)) {
      ++behind;
      continue;
    }
    const glm::dvec3 s = cam.project(p);
    x0 = std::min(x0, s.x);
    x1 = std::max(x1, s.x);
    y0 = std::min(y0, s.y);
    y1 = std::max(y1, s.y);
  }
  if (behind == static_cast<int>(ws.size())) return {};
  if (behind > 0) return image;
  auto clampTo = [](double v, int lo, int hi) {
    return static_cast<int>(std::clamp(v, static_cast<double>(lo), static_cast<double>(hi)));
  };
  PixelRect r{clampTo(std::floor(x0) - 1.0, 0, cam.width), clampTo(std::floor(y0) - 1.0, 0, cam.height),
              clampTo(std::ceil(x1) + 1.0, 0, cam.width), clampTo(std::ceil(y1) + 1.0, 0, cam.height)};
  if (r.empty()) return {};
  return r;
}

PixelRect unite(const PixelRect& a, const PixelRect& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  return {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
}

PixelRect widen(const PixelRect& r, int by, int w, int h) {
  if (r.empty()) return r;
  return {std::max(0, r.x0 - by), std::max(0, r.y0 - by), std::min(w, r.x1 + by), std::min(h, r.y1 + by)};
}

nlohmann::json rectJson(const PixelRect& r) {
  if (r.empty()) return nullptr;
  return {r.x0, r.y0, r.x1, r.y1};
}

/// One shadow entity: (occluder, light, receiver).
struct Entity {
  std::size_t light = 0, receiver = 0, object = 0;
  int occluderVertices = 0;
  std::vector<glm::dvec2> hull;  // plane coordinates, counter-clockwise
  PolygonMoments moments;
  double lightHeight = 0.0, silhouetteHeight = 0.0;
  PixelRect bounds, detailedEstimate, detailedBounds;
  bool centroidOnScreen = false;
  glm::dvec2 screenCentroid{0.0}, velocity{0.0};
  bool hasPrevious = false;
  double penumbraWidth = 0.0, penumbraPx = 0.0;
  PriorityTerms terms;
  double priority = 0.0;
  ShadowTier tier = ShadowTier::None;
  std::vector<glm::dvec2> vague;                 // the vague shape
  std::vector<std::vector<glm::dvec2>> jitter;   // K hulls (empty where the projection failed)
  int jitterFailed = 0;
};

/// Where a light's passes for one receiver are, and what they cover.
struct ReceiverPasses {
  int hard = -1;         // index into the light's passes, -1 = none
  int jitterFirst = -1;  // first of K, -1 = none
  PixelRect accumulation;  // clip: the union of the jitter windows; else the image
};

struct LightPlan {
  std::vector<ReceiverPasses> receivers;
  std::vector<LightPass> passes;
  int positions = 0;
};

struct Skipped {
  int aboveLight = 0, belowReceiver = 0, degenerate = 0, lightOnPlane = 0;
};

class ProjectionShadows final : public ShadowAlgorithm {
 public:
  explicit ProjectionShadows(const ProjectionShadowSettings& s) : s_(s) {}

  void beginFrame(const FrameContext& f) override {
    // Shadows are projected from a point on the light (its centre, or jitter positions
    // on it); a sun would need the projection from a point at infinity (not done).
    requireLightTypes(f, modeName(), kAreaLights | kPointLights);
    frame_ = f.frame;
    receivers_ = receiverPlanes(f.scene);
    receiverOfTri_ = receiverTriangles(f.scene, f.world, receivers_);
    camera_ = makeCameraView(f.scene.camera, f.world);
    entities_.clear();
    skipped_ = Skipped{};
    objectNames_.clear();
    receiverNames_.clear();
    lightNames_.clear();
    for (const Object& o : f.scene.objects) objectNames_.push_back(o.name);
    for (const ReceiverPlane& r : receivers_) receiverNames_.push_back(f.scene.objects[r.object].name);
    for (const Light& l : f.scene.lights) lightNames_.push_back(l.name);

    // Every object's vertex range (buildWorldGeometry appends objects in order).
    const std::vector<VertexRange> ranges = vertexRanges(f.scene, f.world);
    std::vector<bool> isReceiver(f.scene.objects.size(), false);
    for (const ReceiverPlane& r : receivers_) isReceiver[r.object] = true;

    // The previous frame, for velocities: only when something is animated.
    std::optional<Scene> previous;
    WorldGeometry prevWorld;
    std::vector<ReceiverPlane> prevReceivers;
    if (f.frame > 0 && !f.scene.animation.tracks.empty()) {
      previous = f.scene.atFrame(f.frame - 1);
      buildWorldGeometry(*previous, prevWorld);
      prevReceivers = receiverPlanes(*previous);
    }
    const RasterView prevCamera = previous ? makeCameraView(previous->camera, prevWorld) : camera_;
    const std::vector<VertexRange> prevRanges = previous ? vertexRanges(*previous, prevWorld) : ranges;

    const double lookDistance =
        glm::length(glm::dvec3(f.scene.camera.wsLookAt) - glm::dvec3(f.scene.camera.wsPosition));
    const double diag = std::hypot(static_cast<double>(camera_.width), static_cast<double>(camera_.height));
    const glm::dvec2 gaze(f.scene.camera.gaze.x * camera_.width, f.scene.camera.gaze.y * camera_.height);

    // One task per (light, receiver, occluder), in that order; each builds its own
    // entity (or records why there is none), so the result does not depend on how
    // parallelFor splits the tasks.
    struct Task {
      std::size_t light, receiver, object;
      std::optional<Entity> entity;
      Skipped skipped;
    };
    std::vector<Task> tasks;
    for (std::size_t li = 0; li < f.scene.lights.size(); ++li)
      for (std::size_t ri = 0; ri < receivers_.size(); ++ri)
        for (std::size_t oi = 0; oi < f.scene.objects.size(); ++oi)
          if (!isReceiver[oi] && ranges[oi].count > 0) tasks.push_back(Task{li, ri, oi, std::nullopt, {}});
    scratch_.prepare();
    parallelFor(0, tasks.size(), 1, [&](std::size_t t) {
      Task& task = tasks[t];
      std::vector<glm::dvec2>& projected = scratch_.local();
      const std::size_t li = task.light, ri = task.receiver, oi = task.object;
      const Light& light = f.scene.lights[li];
      const glm::dvec3 lc(light.wsPosition);
      const PlaneFrame plane = makePlaneFrame(receivers_[ri].wsPoint, receivers_[ri].wsNormal, lc);
      const double hL = plane.height(lc);
      if (!(hL > 0.0)) {
        ++task.skipped.lightOnPlane;
        return;
      }
      const std::span<const glm::vec3> verts(f.world.wsPositions.data() + ranges[oi].first, ranges[oi].count);
      Entity e;
      e.light = li;
      e.receiver = ri;
      e.object = oi;
      e.occluderVertices = static_cast<int>(verts.size());
      e.lightHeight = hL;
      if (!buildHull(verts, plane, lc, projected, e.hull, &e.silhouetteHeight, &task.skipped)) return;
      e.moments = polygonMoments(e.hull);
      const std::vector<glm::dvec3> outline = worldOutline(plane, e.hull);
      e.bounds = screenBounds(camera_, outline);
      const glm::dvec3 wsCentroid = plane.toWorld(e.moments.centroid);
      e.centroidOnScreen = camera_.viewDepth(wsCentroid) > camera_.nearPlane;
      if (e.centroidOnScreen) e.screenCentroid = glm::dvec2(camera_.project(wsCentroid));
      // Velocity: the same shadow's centroid one frame earlier, on screen.
      if (previous && e.centroidOnScreen && ri < prevReceivers.size() && prevRanges[oi].count == verts.size()) {
        const glm::dvec3 plc(previous->lights[li].wsPosition);
        const PlaneFrame pplane = makePlaneFrame(prevReceivers[ri].wsPoint, prevReceivers[ri].wsNormal, plc);
        std::vector<glm::dvec2> phull;
        Skipped unusedSkips;
        const std::span<const glm::vec3> pverts(prevWorld.wsPositions.data() + prevRanges[oi].first,
                                                prevRanges[oi].count);
        if (pplane.height(plc) > 0.0 && buildHull(pverts, pplane, plc, projected, phull, nullptr, &unusedSkips)) {
          const glm::dvec3 pc = pplane.toWorld(polygonMoments(phull).centroid);
          if (prevCamera.viewDepth(pc) > prevCamera.nearPlane) {
            e.velocity = e.screenCentroid - glm::dvec2(prevCamera.project(pc));
            e.hasPrevious = true;
          }
        }
      }
      // Penumbra estimate (§3.5.4-5): w_L h_o / (h_L - h_o), in scene units and in
      // pixels at the centroid.
      const double wL = light.worldSize();
      e.penumbraWidth = wL * e.silhouetteHeight / (hL - e.silhouetteHeight);
      const double depth = camera_.viewDepth(wsCentroid);
      e.penumbraPx = depth > camera_.nearPlane ? e.penumbraWidth / camera_.pixelWorldSize(depth) : 0.0;
      e.detailedEstimate =
          widen(e.bounds, static_cast<int>(std::ceil(0.5 * e.penumbraPx)) + 1, camera_.width, camera_.height);
      // Priority terms (§3.5), each in [0, 1].
      const double d = glm::length(wsCentroid - camera_.wsEye);
      e.terms.distance = lookDistance / (lookDistance + d);
      e.terms.motion = 1.0 / (1.0 + (glm::length(e.velocity) / diag) / s_.motionScale);
      e.terms.periphery =
          e.centroidOnScreen ? 1.0 - std::min(1.0, glm::length(e.screenCentroid - gaze) / (0.5 * diag)) : 0.0;
      e.terms.lightExtent = wL / (wL + hL);
      e.terms.occluderRatio = std::clamp(e.silhouetteHeight / hL, 0.0, 1.0);
      e.priority = priorityScore(e.terms, s_.weights);
      task.entity = std::move(e);
    });
    for (Task& t : tasks) {
      skipped_.aboveLight += t.skipped.aboveLight;
      skipped_.belowReceiver += t.skipped.belowReceiver;
      skipped_.degenerate += t.skipped.degenerate;
      skipped_.lightOnPlane += t.skipped.lightOnPlane;
      if (t.entity) entities_.push_back(std::move(*t.entity));
    }

    // Tiers: forced, or scheduled under the budget by the cost model.
    const int K = positionCount();
    settingsForPlan_ = PlanSettings{camera_.width, camera_.height, static_cast<int>(f.scene.lights.size()), K, s_.clip,
                                    s_.vagueShape == VagueShape::Quad ? 4 : s_.ellipseSegments};
    items_.clear();
    for (const Entity& e : entities_)
      items_.push_back(ScheduleItem{e.priority, e.penumbraPx >= s_.minPenumbraPx, e.light, e.receiver,
                                    e.occluderVertices, static_cast<int>(e.hull.size()), e.bounds,
                                    e.detailedEstimate});
    std::vector<ShadowTier> tiers(entities_.size(), forcedTier());
    if (s_.mode == ProjectionMode::Heuristic) tiers = scheduleTiers(items_, settingsForPlan_, s_.costModel, s_.budgetMs);
    scheduled_ = planFeatures(items_, tiers, settingsForPlan_);

    // The tiers' polygons: vague fits, and the K jittered hulls of every detailed
    // shadow, one task per (shadow, position).
    std::vector<std::vector<glm::dvec3>> lightPositions(f.scene.lights.size());
    std::vector<std::pair<std::size_t, std::size_t>> jitterTasks;
    for (std::size_t i = 0; i < entities_.size(); ++i) {
      Entity& e = entities_[i];
      e.tier = tiers[i];
      if (e.tier == ShadowTier::Vague) e.vague = fitVagueShape(e.hull, s_.vagueShape, s_.ellipseSegments);
      if (e.tier != ShadowTier::Detailed) continue;
      std::vector<glm::dvec3>& positions = lightPositions[e.light];
      if (positions.empty()) positions = jitterWorldPositions(f.scene.lights[e.light], e.light, f.seed);
      e.jitter.assign(positions.size(), {});
      for (std::size_t k = 0; k < positions.size(); ++k) jitterTasks.emplace_back(i, k);
    }
    std::vector<PixelRect> jitterBounds(jitterTasks.size());
    parallelFor(0, jitterTasks.size(), 1, [&](std::size_t t) {
      Entity& e = entities_[jitterTasks[t].first];
      const std::size_t k = jitterTasks[t].second;
      const glm::dvec3& pos = lightPositions[e.light][k];
      const PlaneFrame plane = makePlaneFrame(receivers_[e.receiver].wsPoint, receivers_[e.receiver].wsNormal,
                                              glm::dvec3(f.scene.lights[e.light].wsPosition));
      const std::span<const glm::vec3> verts(f.world.wsPositions.data() + ranges[e.object].first,
                                             ranges[e.object].count);
      Skipped unusedSkips;
      if (!(plane.height(pos) > 0.0) ||
          !buildHull(verts, plane, pos, scratch_.local(), e.jitter[k], nullptr, &unusedSkips)) {
        e.jitter[k].clear();
        return;
      }
      jitterBounds[t] = screenBounds(camera_, worldOutline(plane, e.jitter[k]));
    });
    for (std::size_t t = 0; t < jitterTasks.size(); ++t) {
      Entity& e = entities_[jitterTasks[t].first];
      if (e.jitter[jitterTasks[t].second].empty()) ++e.jitterFailed;
      e.detailedBounds = unite(e.detailedBounds, jitterBounds[t]);
    }
    buildPlans(f.scene);
    actual_ = actualFeatures(f.scene);
  }

  [[nodiscard]] std::vector<LightPass> planLightPasses(const LightPassContext& ctx) const override {
    if (ctx.lightIndex >= plans_.size()) return {};
    std::vector<LightPass> passes = plans_[ctx.lightIndex].passes;
    for (LightPass& p : passes) {
      p.view = ctx.camera;
      const std::optional<PixelRect> scissor = p.raster.scissor;
      p.raster = ctx.cameraRaster;  // drawn in the camera's image: the camera pass's tile
      p.raster.conservative = false;
      p.raster.cull = CullMode::None;
      p.raster.scissor = scissor;
    }
    return passes;
  }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const std::size_t li = in.lightIndex;
    PENUMBRA_CHECK(li < plans_.size(), "light ", li, " of ", plans_.size());
    const LightPlan& plan = plans_[li];
    PENUMBRA_CHECK(in.maps.size() == plan.passes.size(), "maps ", in.maps.size(), " passes ", plan.passes.size());
    const glm::vec3 lc = in.light.wsPosition;
    const int W = in.view.width, K = plan.positions;
    auto covered = [&](int pass, int x, int y) {
      const LightDepthMap& m = in.maps[static_cast<std::size_t>(pass)];
      return m.window.contains(x, y) && m.triIdAt(x, y) != kNoPrim;
    };
    // The accumulation buffers of this light: one per receiver with detailed shadows,
    // over its accumulation window (the jitter passes' scissor, or the whole image),
    // which is also every jitter map's window.
    std::vector<std::size_t> accumulated;
    for (std::size_t r = 0; r < plan.receivers.size(); ++r)
      if (plan.receivers[r].jitterFirst >= 0) accumulated.push_back(r);
    std::vector<int> slot(plan.receivers.size(), -1);
    for (std::size_t a = 0; a < accumulated.size(); ++a) slot[accumulated[a]] = static_cast<int>(a);
    std::vector<std::uint64_t> rowReads(static_cast<std::size_t>(in.view.height), 0);
    forEachRow(
        in.view, vis,
        [&](int y, std::span<float> row) {
          // Accumulate this row of every buffer: each jitter map adds 1 where it is
          // covered, for every pixel of the window (as the accumulation buffer does,
          // receiver or not).
          std::vector<std::vector<std::uint16_t>> counts(accumulated.size());
          std::uint64_t reads = 0;
          for (std::size_t a = 0; a < accumulated.size(); ++a) {
            const ReceiverPasses& rp = plan.receivers[accumulated[a]];
            const PixelRect& w = rp.accumulation;
            if (y < w.y0 || y >= w.y1) continue;
            counts[a].assign(static_cast<std::size_t>(w.width()), 0);
            std::uint16_t* c = counts[a].data();
            for (int k = 0; k < K; ++k) {
              const LightDepthMap& m = in.maps[static_cast<std::size_t>(rp.jitterFirst + k)];
              PENUMBRA_CHECK(m.window == w, "jitter map window differs from the accumulation window");
              const std::uint32_t* ids = m.triId.data() + m.index(w.x0, y);
              for (int i = 0; i < w.width(); ++i) c[i] = static_cast<std::uint16_t>(c[i] + (ids[i] != kNoPrim));
            }
            reads += static_cast<std::uint64_t>(K) * static_cast<std::uint64_t>(w.width());
          }
          rowReads[static_cast<std::size_t>(y)] = reads;
          for (int x = 0; x < W; ++x) {
            const ViewSample& s = in.view.at(x, y);
            row[x] = 1.0f;
            if (!s.covered()) continue;
            const std::int32_t r = receiverOfTri_[s.triId];
            if (r == kNoReceiver) continue;
            if (!aboveHorizon(s.wsGeomNormal, s.wsPos, lc)) {
              row[x] = 0.0f;  // faces away from the light's centre
              continue;
            }
            const ReceiverPasses& rp = plan.receivers[static_cast<std::size_t>(r)];
            if (rp.hard >= 0 && covered(rp.hard, x, y)) {
              row[x] = 0.0f;
              continue;
            }
            const int a = slot[static_cast<std::size_t>(r)];
            if (a < 0 || counts[static_cast<std::size_t>(a)].empty() || !rp.accumulation.contains(x, y)) continue;
            const int c = counts[static_cast<std::size_t>(a)][static_cast<std::size_t>(x - rp.accumulation.x0)];
            row[x] = static_cast<float>(K - c) / static_cast<float>(K);
          }
        },
        in.progress);
    std::uint64_t acc = 0;
    for (std::uint64_t c : rowReads) acc += c;
    int tiers[4] = {0, 0, 0, 0};
    for (const Entity& e : entities_)
      if (e.light == li) ++tiers[static_cast<int>(e.tier)];
    counters_ = {{"shadows", tiers[0] + tiers[1] + tiers[2] + tiers[3]},
                 {"detailed", tiers[3]},
                 {"correct", tiers[2]},
                 {"vague", tiers[1]},
                 {"dropped", tiers[0]},
                 {"passes", static_cast<double>(plan.passes.size())},
                 {"positions", K},
                 {"accumulated_reads", static_cast<double>(acc)}};
  }

  [[nodiscard]] Counters counters() const override { return counters_; }

  [[nodiscard]] nlohmann::json frameReport() const override {
    nlohmann::json shadows = nlohmann::json::array();
    int tiers[4] = {0, 0, 0, 0};
    for (const Entity& e : entities_) {
      ++tiers[static_cast<int>(e.tier)];
      const PlaneFrame plane = planeOf(e);
      nlohmann::json outline = nlohmann::json::array();
      for (const glm::dvec3& p : worldOutline(plane, e.hull)) outline.push_back({p.x, p.y, p.z});
      const glm::dvec3 c = plane.toWorld(e.moments.centroid);
      nlohmann::json j = {
          {"light", e.light},
          {"light_name", lightNames_[e.light]},
          {"occluder", objectNames_[e.object]},
          {"receiver", receiverNames_[e.receiver]},
          {"tier", tierName(e.tier)},
          {"priority", e.priority},
          {"terms",
           {{"distance", e.terms.distance},
            {"motion", e.terms.motion},
            {"periphery", e.terms.periphery},
            {"light_extent", e.terms.lightExtent},
            {"occluder_ratio", e.terms.occluderRatio}}},
          {"outline", outline},
          {"occluder_vertices", e.occluderVertices},
          {"hull_vertices", e.hull.size()},
          {"area", e.moments.area},
          {"centroid", {c.x, c.y, c.z}},
          {"screen_bounds", rectJson(e.bounds)},
          {"screen_centroid", e.centroidOnScreen ? nlohmann::json{e.screenCentroid.x, e.screenCentroid.y}
                                                 : nlohmann::json(nullptr)},
          {"velocity_px", {e.velocity.x, e.velocity.y}},
          {"speed_px", glm::length(e.velocity)},
          {"has_previous_frame", e.hasPrevious},
          {"light_height", e.lightHeight},
          {"silhouette_height", e.silhouetteHeight},
          {"penumbra_width", e.penumbraWidth},
          {"penumbra_px", e.penumbraPx},
      };
      if (e.tier == ShadowTier::Detailed) {
        j["detailed_bounds"] = rectJson(e.detailedBounds);
        j["jitter_positions_failed"] = e.jitterFailed;
      }
      if (e.tier == ShadowTier::Vague) j["vague_vertices"] = e.vague.size();
      shadows.push_back(std::move(j));
    }
    auto features = [](const CostFeatures& f) {
      return nlohmann::json{{"lights", f.lights},
                            {"shadow_pixels", f.shadowPixels},
                            {"shadows", f.shadows},
                            {"projected_vertices", f.projectedVertices},
                            {"passes", f.passes},
                            {"pass_pixels", f.passPixels},
                            {"pass_triangles", f.passTriangles},
                            {"accumulated_pixels", f.accumulatedPixels}};
    };
    auto predicted = [&](const CostFeatures& f) {
      return nlohmann::json{{"build", s_.costModel.buildMs(f)},
                            {"raster", s_.costModel.rasterMs(f)},
                            {"shadow", s_.costModel.shadowMs(f)},
                            {"total", s_.costModel.totalMs(f)}};
    };
    const CostModel& m = s_.costModel;
    nlohmann::json report = {
        {"method", "projection shadows (RTShadow)"},
        {"mode", modeName()},
        {"frame", frame_},
        {"positions", positionCount()},
        {"clip", s_.clip},
        {"tiers", {{"detailed", tiers[3]}, {"correct", tiers[2]}, {"vague", tiers[1]}, {"none", tiers[0]}}},
        {"skipped",
         {{"above_light", skipped_.aboveLight},
          {"below_receiver", skipped_.belowReceiver},
          {"degenerate", skipped_.degenerate},
          {"light_on_plane", skipped_.lightOnPlane}}},
        {"features", features(actual_)},
        {"predicted_ms", predicted(actual_)},
        {"cost_model",
         {{"build0", m.build0},
          {"per_shadow", m.perShadow},
          {"per_vertex", m.perVertex},
          {"per_pass", m.perPass},
          {"per_pass_pixel", m.perPassPixel},
          {"per_triangle", m.perTriangle},
          {"per_light", m.perLight},
          {"per_pixel", m.perPixel},
          {"per_accumulated", m.perAccumulated}}},
        {"shadows", shadows},
    };
    if (s_.mode == ProjectionMode::Heuristic) {
      report["budget_ms"] = s_.budgetMs;
      report["scheduled_features"] = features(scheduled_);
      report["scheduled_ms"] = predicted(scheduled_);
    }
    return report;
  }

 private:
  struct VertexRange {
    std::size_t first = 0, count = 0;
  };

  /// Each object's vertices in `world`: buildWorldGeometry appends every object's
  /// mesh positions in object order. Objects without triangles get none.
  static std::vector<VertexRange> vertexRanges(const Scene& scene, const WorldGeometry& world) {
    std::vector<VertexRange> r(scene.objects.size());
    std::size_t first = 0;
    for (std::size_t o = 0; o < r.size(); ++o) {
      const TriangleMesh& m = *scene.objects[o].mesh;
      if (!m.triangles.empty()) r[o] = {first, m.positions.size()};
      first += m.positions.size();
    }
    PENUMBRA_CHECK(first == world.wsPositions.size(), "vertices ", first, " world ", world.wsPositions.size());
    return r;
  }

  /// Projects `verts` from `light` onto `plane` and takes the hull. false (with the
  /// reason counted) when the occluder reaches the light's height, lies entirely
  /// below the plane, or projects to a degenerate hull. `silhouette`, if not null,
  /// receives the mean height of the vertices on the hull.
  static bool buildHull(std::span<const glm::vec3> verts, const PlaneFrame& plane, const glm::dvec3& light,
                        std::vector<glm::dvec2>& projected, std::vector<glm::dvec2>& hull, double* silhouette,
                        Skipped* skipped) {
    hull.clear();
    bool anyAbove = false;
    for (const glm::vec3& v : verts) anyAbove = anyAbove || plane.height(glm::dvec3(v)) > 0.0;
    if (!anyAbove) {
      ++skipped->belowReceiver;
      return false;
    }
    if (!projectToPlane(verts, plane, light, projected)) {
      ++skipped->aboveLight;
      return false;
    }
    hull = convexHull(projected);
    if (hull.size() < 3 || !(polygonMoments(hull).area > 0.0)) {
      hull.clear();
      ++skipped->degenerate;
      return false;
    }
    if (!silhouette) return true;
    // The hull's points are input points: the silhouette height is the mean height
    // of the vertices that project onto hull vertices (each hull vertex counted once,
    // through its first preimage). One pass with a binary search in the sorted hull.
    auto less = [](const glm::dvec2& a, const glm::dvec2& b) { return a.x != b.x ? a.x < b.x : a.y < b.y; };
    std::vector<glm::dvec2> sorted = hull;
    std::sort(sorted.begin(), sorted.end(), less);
    std::vector<bool> found(sorted.size(), false);
    double sum = 0.0;
    for (std::size_t i = 0; i < projected.size(); ++i) {
      const auto it = std::lower_bound(sorted.begin(), sorted.end(), projected[i], less);
      if (it == sorted.end() || *it != projected[i]) continue;
      const std::size_t j = static_cast<std::size_t>(it - sorted.begin());
      if (found[j]) continue;
      found[j] = true;
      sum += plane.height(glm::dvec3(verts[i]));
    }
    *silhouette = std::max(0.0, sum / static_cast<double>(hull.size()));
    return true;
  }

  static std::vector<glm::dvec3> worldOutline(const PlaneFrame& plane, std::span<const glm::dvec2> poly) {
    std::vector<glm::dvec3> out;
    out.reserve(poly.size());
    for (const glm::dvec2& p : poly) out.push_back(plane.toWorld(p));
    return out;
  }

  [[nodiscard]] PlaneFrame planeOf(const Entity& e) const {
    return makePlaneFrame(receivers_[e.receiver].wsPoint, receivers_[e.receiver].wsNormal, lightCentres_[e.light]);
  }

  [[nodiscard]] int positionCount() const {
    return s_.jitter.kind == JitterKind::Set ? s_.jitter.samples.count : s_.jitter.positions;
  }

  [[nodiscard]] ShadowTier forcedTier() const {
    switch (s_.mode) {
      case ProjectionMode::Vague: return ShadowTier::Vague;
      case ProjectionMode::Correct: return ShadowTier::Correct;
      case ProjectionMode::Detailed: return ShadowTier::Detailed;
      case ProjectionMode::Heuristic: return ShadowTier::None;
    }
    return ShadowTier::None;
  }

  [[nodiscard]] const char* modeName() const {
    switch (s_.mode) {
      case ProjectionMode::Vague: return "vague";
      case ProjectionMode::Correct: return "correct";
      case ProjectionMode::Detailed: return "detailed";
      case ProjectionMode::Heuristic: return "heuristic";
    }
    return "?";
  }

  /// The K jitter positions of a light in world space (float, as the reference's
  /// samples are, so that jitter=set traces the same points).
  [[nodiscard]] std::vector<glm::dvec3> jitterWorldPositions(const Light& light, std::size_t li,
                                                             std::uint64_t runSeed) const {
    JitterSettings js = s_.jitter;
    js.seed ^= runSeed;
    js.samples.seed ^= runSeed;
    const Emitter em = light.emitter();
    std::vector<glm::dvec3> out;
    if (js.kind == JitterKind::Set) {
      const LightSampleSet set(js.samples, li);
      for (const glm::vec3& p : set.worldPositions(em)) out.emplace_back(p);
      return out;
    }
    for (const glm::dvec2& uv : jitterPositions(js, li))
      out.emplace_back(glm::vec3(LightSampleSet::mapToLight(em, uv)));
    return out;
  }

  void buildPlans(const Scene& scene) {
    const int K = positionCount();
    lightCentres_.clear();
    for (const Light& l : scene.lights) lightCentres_.emplace_back(l.wsPosition);
    plans_.assign(scene.lights.size(), LightPlan{});
    for (std::size_t li = 0; li < scene.lights.size(); ++li) {
      LightPlan& plan = plans_[li];
      plan.positions = K;
      plan.receivers.assign(receivers_.size(), ReceiverPasses{});
      for (std::size_t ri = 0; ri < receivers_.size(); ++ri) {
        const PlaneFrame plane = makePlaneFrame(receivers_[ri].wsPoint, receivers_[ri].wsNormal, lightCentres_[li]);
        // The hard pass: correct hulls and vague shapes, one triangle fan each.
        auto hard = std::make_shared<PassGeometry>();
        PixelRect hardWindow;
        std::vector<const Entity*> detailed;
        for (const Entity& e : entities_) {
          if (e.light != li || e.receiver != ri) continue;
          if (e.tier == ShadowTier::Detailed) detailed.push_back(&e);
          if ((e.tier != ShadowTier::Correct && e.tier != ShadowTier::Vague) || e.bounds.empty()) continue;
          addFan(*hard, plane, e.tier == ShadowTier::Correct ? e.hull : e.vague);
          hardWindow = unite(hardWindow, e.bounds);
        }
        ReceiverPasses& rp = plan.receivers[ri];
        if (!hardWindow.empty()) {
          rp.hard = static_cast<int>(plan.passes.size());
          plan.passes.push_back(makePass("hard " + receiverNames_[ri], std::move(hard), hardWindow));
        }
        if (detailed.empty()) continue;
        PixelRect window;
        for (const Entity* e : detailed) window = unite(window, e->detailedBounds);
        if (s_.clip && window.empty()) continue;  // every jittered hull is off screen
        rp.jitterFirst = static_cast<int>(plan.passes.size());
        rp.accumulation = s_.clip ? window : PixelRect{0, 0, camera_.width, camera_.height};
        for (int k = 0; k < K; ++k) {
          auto g = std::make_shared<PassGeometry>();
          for (const Entity* e : detailed)
            if (!e->jitter[static_cast<std::size_t>(k)].empty()) addFan(*g, plane, e->jitter[static_cast<std::size_t>(k)]);
          LightPass p = makePass("jitter " + std::to_string(k) + " " + receiverNames_[ri], std::move(g), window);
          if (!s_.clip) p.raster.scissor.reset();
          plan.passes.push_back(std::move(p));
        }
      }
    }
  }

  static void addFan(PassGeometry& g, const PlaneFrame& plane, std::span<const glm::dvec2> poly) {
    const auto base = static_cast<std::uint32_t>(g.wsPositions.size());
    for (const glm::dvec2& p : poly) g.wsPositions.emplace_back(plane.toWorld(p));
    for (std::uint32_t k = 1; k + 1 < poly.size(); ++k) g.triangles.emplace_back(base, base + k, base + k + 1);
  }

  static LightPass makePass(std::string label, std::shared_ptr<PassGeometry> g, const PixelRect& window) {
    LightPass p;
    p.label = std::move(label);
    p.triIds = true;
    p.raster.scissor = window;
    p.geometry = std::move(g);
    return p;
  }

  /// The cost model's counts of the plan as built (actual windows and triangles).
  [[nodiscard]] CostFeatures actualFeatures(const Scene& scene) const {
    CostFeatures f;
    const double image = static_cast<double>(camera_.width) * camera_.height;
    f.lights = static_cast<double>(scene.lights.size());
    f.shadowPixels = f.lights * image;
    f.shadows = static_cast<double>(entities_.size());
    for (const Entity& e : entities_)
      f.projectedVertices += e.occluderVertices * (e.tier == ShadowTier::Detailed ? 1.0 + positionCount() : 1.0);
    for (const LightPlan& plan : plans_) {
      for (const LightPass& p : plan.passes) {
        f.passes += 1;
        f.passPixels += p.raster.scissor ? static_cast<double>(p.raster.scissor->pixels()) : image;
        f.passTriangles += static_cast<double>(p.geometry->triangles.size());
      }
      for (const ReceiverPasses& rp : plan.receivers)
        if (rp.jitterFirst >= 0) f.accumulatedPixels += plan.positions * static_cast<double>(rp.accumulation.pixels());
    }
    return f;
  }

  ProjectionShadowSettings s_;
  int frame_ = 0;
  std::vector<ReceiverPlane> receivers_;
  std::vector<std::int32_t> receiverOfTri_;
  RasterView camera_;
  std::vector<Entity> entities_;
  std::vector<ScheduleItem> items_;
  PlanSettings settingsForPlan_;
  CostFeatures scheduled_, actual_;
  std::vector<LightPlan> plans_;
  std::vector<glm::dvec3> lightCentres_;
  Skipped skipped_;
  std::vector<std::string> objectNames_, receiverNames_, lightNames_;
  Counters counters_;
  PerThread<std::vector<glm::dvec2>> scratch_;  // projected points, per worker
};

}  // namespace

std::unique_ptr<ShadowAlgorithm> makeProjectionShadows(const ProjectionShadowSettings& settings) {
  return std::make_unique<ProjectionShadows>(settings);
}

}  // namespace penumbra
