// `afsm`: sample-based visibility with alias-free shadow maps (Sintorn, Eisemann &
// Assarsson, "Sample Based Visibility for Soft Shadows using Alias-free Shadow
// Maps", EGSR 2008; for N = 1, the alias-free shadow map of Aila & Laine 2004).
//
// It computes the same thing as the `reference` (which light samples of the shared
// LightSampleSet each view sample sees), by rasterization from the light instead of
// ray tracing:
//  1. Build. Every view sample is placed in a grid over the light's image plane
//     (projective coordinates (x/z, y/z) in the light's frame; G x G cells, G =
//     sqrt(receivers) / 2): a count per cell, an exclusive prefix sum, then a compact
//     array, as in the slides. The grid spans the grid_quantile and 1 - grid_quantile
//     quantiles of the receivers' positions, not the shadow map's frustum; receivers
//     beyond fall into the border cells, whose tiles extend to infinity. Departure:
//     the columns and rows are not of equal width: each boundary is a quarter by the
//     receivers' counts and three quarters by width (afsm_internal.h, GridAxis),
//     because image positions have long tails (on the dragon a uniform grid put 29%
//     of the receivers in one tile).
//  2. Influence regions. A triangle can only block light for receivers behind it, and
//     a receiver at depth z sees a triangle point at depth z_t shifted in the image by
//     at most (light half-extent) x (1/z_t - 1/z). Each triangle's image bounding box,
//     widened by that amount for the largest receiver depth of each 8 x 8-cell tile,
//     is binned into tiles (in the phases' order, afsm_internal.h: TrianglePhases, and
//     submission order within each); a tile whose deepest receiver is not
//     behind the triangle's nearest point is skipped. Departure, for "deep" triangles
//     (depth range > 5% of the nearest depth: floors, walls, anything crossing the
//     light's plane, whose widened box is loose or unbounded), two exact culls per tile
//     and again per receiver: all receivers strictly on the light's side of the
//     triangle's plane, or the triangle strictly outside one side plane of the pyramid
//     from the receivers to the light's rectangle (over a tile: at all 8 corners of its
//     receivers' frustum piece, as the expressions are linear in the receiver). The
//     region stays conservative: it contains every receiver the triangle can shadow.
//     (`region_scale` < 1 shrinks it, only to show that the tests catch a miss.)
//  3. Test. For each receiver in the region's cells, the triangle is clipped to the
//     slab between the light's plane and the receiver (0 < z < z_receiver, the only
//     part a receiver-to-light segment can meet) and projected from the receiver's ray
//     origin onto the light's plane; a light sample is blocked iff it falls inside that
//     convex polygon (closed edges). This is the edge-plane test of the slides: each
//     projected edge is where an edge plane through the origin meets the light's
//     plane, and the slab clip stands in for the triangle's own plane. Two kernels:
//       exact: the polygon's 3 to 5 line tests evaluated for every candidate sample, 4
//              samples per SSE2 instruction; only samples in strata that overlap the
//              projection's bounding box are tested;
//       lut:   each line (angle, offset) indexes a precomputed table of the samples on
//              its positive side (Sintorn et al.); the masks are ANDed per triangle and
//              ORed into the receiver's mask. Departure: the angle is the "diamond
//              angle" and the offset is normalised by the L1 length of the line's
//              normal, so a lookup needs no atan2 or square root.
//  4. Resolve: V = fraction of unblocked samples.
//
// Shared with the reference so that the two agree sample by sample: the same light
// samples and horizon rule (core/sampling.h: samples behind the receiver's geometric
// tangent plane are occluded) and the ray origin offset of rt/shadow_rays.h. Receivers behind the
// light's plane are handled by the same procedure in the mirrored half-space.
// Directional lights (suns) run the same steps in a projective image of light space
// in which the sun's directions become points of a plane (LightFrame in
// afsm_internal.h), so the result is exact for them too: for N = 1 it is the hard
// shadow of the sun's central direction, which the aliasing metrics compare against.
// Receivers stop testing once their mask is full (umbra). A triangle of a closed,
// consistently wound object whose plane has the entire light behind it is skipped: a
// segment from outside the object to the light enters it through a triangle facing
// that light point, so such a triangle can never be the first hit (exact for closed
// objects and receivers outside them; open meshes are never skipped).
#include <algorithm>
#include <limits>
#include <bit>

#include "afsm_internal.h"
#include "penumbra/core/timer.h"
#include "penumbra/rt/shadow_rays.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

namespace {

using namespace afsm;

class Afsm final : public MaplessShadowAlgorithm {
 public:
  [[nodiscard]] AlgorithmMemory estimateMemory(const MemoryEstimateContext& ctx) const override {
    // Masks (one pass's, at most one per pixel; a pixel-order copy with dump_masks);
    // while receivers are sorted into cells, each receiver, its pixel, its image
    // position and its cell's counters and start (16 + 4 + 8 + 16 bytes); a worker's
    // ray origins (25 bytes a receiver of the fullest tile, bounded by one per pixel);
    // per triangle of one chunk its light-space setup and a few bin entries; per
    // triangle its two phase bits; the lut.
    const std::uint64_t words = (static_cast<std::uint64_t>(p_.samples.count) + 63) / 64;
    const std::uint64_t chunk = std::min<std::uint64_t>(ctx.triangles, p_.triangleChunk);
    const std::uint64_t lut = p_.test == TestKind::Lut ? 8 * words * static_cast<std::uint64_t>(lutStoredAngles(p_.lutAngles)) *
                                                             static_cast<std::uint64_t>(p_.lutOffsets)
                                                       : 0;
    return {0, false, p_.dumpMasks ? words : 0,
            8 * words * ctx.pixels() * (p_.dumpMasks ? 2 : 1) + (sizeof(Receiver) + 28 + 25) * ctx.pixels() +
                (sizeof(TriLS) + 48) * chunk + 2 * 8 * ((ctx.triangles + 63) / 64) + lut + (std::uint64_t(1) << 24)};
  }
  struct Params {
    LightSampleSettings samples;
    TestKind test = TestKind::Exact;
    int lutAngles = 256, lutOffsets = 256;
    bool backfaceSkip = true;
    double regionScale = 1.0;
    double gridQuantile = 0.005;
    std::size_t triangleChunk = 24576;  // at most, per chunk of steps 2-3 (3.2 MiB of set-up)
    bool dumpMasks = false;
  };
  explicit Afsm(const Params& p) : p_(p) {}

  void beginFrame(const FrameContext& f) override {
    // Closed (watertight, consistently wound) objects, for the back-face skip.
    closed_.assign(f.scene.objects.size(), false);
    if (!p_.backfaceSkip) return;
    for (std::size_t o = 0; o < f.scene.objects.size(); ++o) closed_[o] = f.scene.objects[o].mesh->closed;
  }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const Stopwatch watch;
    LightSampleSettings ss = p_.samples;
    ss.seed ^= in.seed;
    const LightSampleSet set(ss, in.lightIndex);
    const Emitter emitter = in.light.emitter();
    const Basis lb = in.light.basis();
    LightFrame frame{glm::dvec3(in.light.wsPosition), lb.right, lb.up, lb.forward, 1.0};
    Emitter tableEmitter = emitter;
    if (emitter.directional()) {
      // The projective frame of a sun (afsm_internal.h): centred on the scene, the
      // singular plane one diameter beyond its far side, samples at D q.
      frame.projective = true;
      frame.c = 0.5 * (glm::dvec3(in.world.boundsMin) + glm::dvec3(in.world.boundsMax));
      frame.D = std::max(in.world.diameter(), 1e-6);
      frame.z0 = 0.5 * (std::abs(lb.forward.x) * (in.world.boundsMax.x - in.world.boundsMin.x) +
                        std::abs(lb.forward.y) * (in.world.boundsMax.y - in.world.boundsMin.y) +
                        std::abs(lb.forward.z) * (in.world.boundsMax.z - in.world.boundsMin.z)) +
                 frame.D;
      tableEmitter.size.x *= frame.D;
    }
    prepareSamples(set, tableEmitter);
    const int W = in.view.width, H = in.view.height;
    // The masks live in the receiver grid's order during a pass (runPass), so that
    // the test loop reads and writes them in the order it visits receivers: in pixel
    // order, every visit was a cache miss, and waiting for those loads was the largest
    // single cost of the tests. Pixel-order masks are kept only when asked for.
    if (p_.dumpMasks) {
      masks_.resize(W, H, S_.n);
      masks_.sampleSet = set.signature();
    } else {
      masks_ = SampleMasks{};
    }
    world_.assign(set.worldPositions(emitter), emitter.directional());
    dirs_ = emitter.directional();

    // Receivers: the half-space of each ray origin. Rows are gathered in order, so
    // the lists are the same for any thread count. The pixels behind the light are
    // only counted here, and gathered after the front pass by the same test, so that
    // their list is not held through it.
    counts_ = {};
    std::size_t numBack = 0;
    auto gather = [&](bool inFront, std::size_t* otherCount) {
      std::vector<std::vector<std::uint32_t>> rows(H);
      std::vector<std::size_t> others(H, 0);
      parallelFor(0, static_cast<std::size_t>(H), 1, [&](std::size_t y) {
        for (int x = 0; x < W; ++x) {
          const std::size_t p = y * W + x;
          const ViewSample& s = in.view.samples[p];
          if (!s.covered()) continue;
          const glm::dvec3 o(offsetRayOrigin(s.wsPos, s.wsGeomNormal));
          if ((frame.toLight(o).z > 0.0) == inFront) {
            rows[y].push_back(static_cast<std::uint32_t>(p));
          } else if (otherCount) {
            ++others[y];
          }
        }
      });
      std::vector<std::uint32_t> list;
      for (int y = 0; y < H; ++y) list.insert(list.end(), rows[y].begin(), rows[y].end());
      if (otherCount)
        for (const std::size_t c : others) *otherCount += c;
      return list;
    };
    std::vector<std::uint32_t> front = gather(true, &numBack);
    timeBuild_ = watch.ms();
    timeRegion_ = timeTest_ = timeResolve_ = 0.0;
    if (aovsOn_) {
      aovs_ = {{"pair_tests", "", "triangles tested against the receiver (after the culls and full-mask skips)", {}}};
      aovs_[0].values.assign(static_cast<std::size_t>(W) * H, 0.0f);
    } else {
      aovs_.clear();
    }
    const std::size_t numFront = front.size();
    // The masks' storage serves both passes, and is kept for the next light and frame
    // while it is at most 1/16 larger than this light's larger pass needs (an
    // animation's receivers vary by a few percent); otherwise it is made again, for
    // that pass. memory_mb counts the storage held, so it stays within 1/16 of the
    // masks' own bytes. Lights of very different sizes then take turns making it: on
    // huge pages that costs about 1% of a frame's time (bench/README.md, *afsm sorts in
    // its masks' storage*).
    const std::size_t needBytes = std::max(numFront, numBack) * static_cast<std::size_t>((S_.n + 63) / 64) * 8;
    if (maskStorage_.capacity() > needBytes + needBytes / 16) maskStorage_.release();
    maskStorage_.reserve(needBytes);
    runPass(in, frame, std::move(front), 1.0, vis);
    if (numBack > 0) {
      const Stopwatch backWatch;
      std::vector<std::uint32_t> back = gather(false, nullptr);
      PENUMBRA_CHECK(back.size() == numBack, "afsm gathered ", back.size(), " receivers behind the light, counted ",
                     numBack);
      timeBuild_ += backWatch.ms();
      runPass(in, frame, std::move(back), -1.0, vis);
    }

    // Pixels without a surface are lit (the covered ones were resolved by their pass).
    const Stopwatch resolveWatch;
    forEachRow(
        in.view, vis,
        [&](int y, std::span<float> row) {
          for (int x = 0; x < W; ++x) {
            const std::size_t p = static_cast<std::size_t>(y) * W + x;
            if (in.view.samples[p].covered()) continue;
            row[x] = 1.0f;
            if (aovsOn_) aovs_[0].values[p] = std::numeric_limits<float>::quiet_NaN();  // no surface, as every AOV
          }
        },
        in.progress);
    const double timeResolve = timeResolve_ + resolveWatch.ms();
    counters_ = {{"samples", S_.n},
                 {"receivers_front", static_cast<double>(numFront)},
                 {"receivers_behind_light", static_cast<double>(numBack)},
                 {"triangles_skipped_backface", static_cast<double>(counts_.backface)},
                 {"bin_entries", static_cast<double>(counts_.binEntries)},
                 {"pair_tests", static_cast<double>(counts_.pairs.tests)},
                 {"pairs_skipped_full_mask", static_cast<double>(counts_.pairs.fullSkips)},
                 {"pairs_skipped_plane", static_cast<double>(counts_.pairs.planeSkips)},
                 {"pairs_skipped_pyramid", static_cast<double>(counts_.pairs.pyramidSkips)},
                 {"memory_mb", counts_.memoryBytes / 1048576.0},
                 {"ms_list_build", timeBuild_ + counts_.listMs},
                 {"ms_region_raster", timeRegion_},
                 {"ms_sample_tests", timeTest_},
                 {"ms_resolve", timeResolve}};
  }

  [[nodiscard]] Counters counters() const override { return counters_; }
  [[nodiscard]] const SampleMasks* sampleMasks() const override { return p_.dumpMasks ? &masks_ : nullptr; }
  void enableAovs(bool on) override { aovsOn_ = on; }
  [[nodiscard]] std::span<const Aov> aovs() const override { return aovs_; }

 private:
  void prepareSamples(const LightSampleSet& set, const Emitter& light) {
    SampleTable& S = S_;
    const bool sameSet = S.n == set.count() && signature_ == set.signature() && lightSize_ == light.size &&
                         lightShape_ == light.shape && S.lutAngles == (p_.test == TestKind::Lut ? p_.lutAngles : 0);
    if (sameSet) return;
    signature_ = set.signature();
    lightSize_ = light.size;
    lightShape_ = light.shape;
    prepareSampleTable(set, light, p_.test == TestKind::Lut ? p_.lutAngles : 0,
                       p_.test == TestKind::Lut ? p_.lutOffsets : 0, S);
  }

  struct Counts {
    std::uint64_t backface = 0, binEntries = 0;
    PairCounts pairs;
    double memoryBytes = 0, listMs = 0;
  };

  /// Steps 1-3 for the receivers of one half-space (sign = +1: in front of the light).
  /// memory_mb counts what afsm holds at its two peaks, in bytes of the buffers
  /// themselves (not allocator overhead): the masks' storage throughout (which holds
  /// step 1's sort scratch, or the previous pass's masks, before this pass's; and the
  /// pixel-order copy with dump_masks); in step 1 this pass's pixel list and the grid
  /// while it sorts (ReceiverGrid::peakBytes: the cells, and any scratch the masks'
  /// storage could not hold); in steps 2-3 the grid, the triangles' phase bits, one chunk's triangles and bins, and the
  /// workers' buffers of ray origins; the lut table throughout. (The other pass's
  /// pixels are gathered when it starts: no list is held across passes.)
  void runPass(const ShadowInputs& in, LightFrame frame, std::vector<std::uint32_t> pixels, double sign,
               std::span<float> vis) {
    if (pixels.empty()) return;
    frame.sign = sign;
    const int words = (S_.n + 63) / 64;
    const double pixelMaskBytes = static_cast<double>(masks_.bits.size() * 8);
    const double lutBytes = static_cast<double>(S_.lut.size() * sizeof(std::uint64_t));
    // ---- 1. Receivers and the grid over their image-plane bounding box. The masks'
    // storage is made first, and the sort's scratch lives in it: it is free until the
    // masks are written, and at N >= 256 a pass's masks (32 bytes a receiver) take more
    // room than the scratch (about 20: afsm_internal.h, buildReceiverGrid). One receiver per pixel, so the masks'
    // size is known already. (The storage may still hold the previous pass's or
    // frame's masks, and is reused.)
    Stopwatch watch;
    const std::size_t maskWords = pixels.size() * static_cast<std::size_t>(words);
    ReceiverGrid grid;
    buildReceiverGrid(in.view, frame, pixels, p_.gridQuantile, maskStorage_.reserve(maskWords * sizeof(std::uint64_t)),
                      grid);
    const double maskBytes = pixelMaskBytes + static_cast<double>(maskStorage_.capacity());
    counts_.memoryBytes =
        std::max(counts_.memoryBytes, grid.peakBytes + maskBytes + lutBytes +
                                          static_cast<double>(pixels.size() * sizeof(std::uint32_t)));
    std::vector<std::uint32_t>().swap(pixels);  // the receivers carry their pixels
    // Each receiver's mask starts with its horizon bits (the rule of core/sampling.h,
    // as the reference's). Most receivers face the whole light, so the per-sample
    // rule is skipped when the box of the light's samples lies above the receiver's
    // tangent plane by more than the rule's float rounding could reach (a relative
    // 1e-5 of its terms, against about 3e-7 for the rule's five roundings): then every
    // sample passes the rule.
    const std::span<const Receiver> receivers = grid.cells.entries();
    PENUMBRA_CHECK(receivers.size() * words == maskWords, "afsm grid holds ", receivers.size(), " receivers for ",
                   maskWords / words, " pixels");
    std::span<std::byte> maskSpace = maskStorage_.reserve(maskWords * sizeof(std::uint64_t));
    const std::span<std::uint64_t> passMasks = carveArray<std::uint64_t>(maskSpace, maskWords);
    glm::dvec3 sLo(1e300), sHi(-1e300);
    for (int i = 0; i < S_.n; ++i) {
      const glm::dvec3 q(world_.x[i], world_.y[i], world_.z[i]);
      sLo = glm::min(sLo, q);
      sHi = glm::max(sHi, q);
    }
    const glm::dvec3 sMid = 0.5 * (sLo + sHi), sHalf = 0.5 * (sHi - sLo), sMag = glm::max(glm::abs(sLo), glm::abs(sHi));
    parallelFor(0, receivers.size(), 1024, [&](std::size_t e) {
      const ViewSample& s = in.view.samples[receivers[e].pixel];
      const std::span<std::uint64_t> m(passMasks.data() + e * words, static_cast<std::size_t>(words));
      std::fill(m.begin(), m.end(), 0ull);
      // Directions are points at infinity: the horizon rule's p is 0 (core/sampling.h).
      const glm::vec3 p = dirs_ ? glm::vec3(0.0f) : s.wsPos;
      const glm::dvec3 n(s.wsGeomNormal), dp(p);
      const glm::dvec3 an = glm::abs(n);
      const double lowest = glm::dot(n, sMid - dp) - glm::dot(an, sHalf);
      if (lowest > 1e-5 * glm::dot(an, sMag + glm::abs(dp))) return;  // every sample above the horizon
      horizonMask(s.wsGeomNormal, p, world_.x.data(), world_.y.data(), world_.z.data(), S_.n, m);
    });
    counts_.listMs += watch.ms();

    // ---- 2-3. Triangles in light space, their influence regions binned into tiles,
    // then the tests, one task per tile (each receiver belongs to one tile). In two
    // phases (TrianglePhases: first the triangles facing the light, then the rest),
    // each in the fewest equal chunks of at most triangle_chunk of its triangles (each
    // holds at least one), so that only one chunk's set-up and bins are held (each is
    // freed before the next is made). Each tile's triangles are tested in the phases'
    // order (the chunks are in order, and so are the bins), so every receiver meets
    // the same triangles in the same order as without chunks: the same masks, the
    // same full-mask skips and counts.
    const double wx = S_.maxX * p_.regionScale, wy = S_.maxY * p_.regionScale;
    const std::size_t numTris = in.world.triangles.size();
    // The workers' ray origins (testTiles; with a byte each for whether it is made
    // and whether the receiver's mask is full): one buffer per thread, so this term,
    // unlike the rest, depends on the thread count.
    const double originBytes = static_cast<double>(grid.largestTile * (sizeof(glm::dvec3) + 2)) * currentConcurrency();
    watch.restart();
    TrianglePhases phases;
    classifyTriangles(in.world, frame, S_, closed_, p_.backfaceSkip, grid.globalZmax, phases);
    counts_.backface += phases.backface;
    timeRegion_ += watch.ms();
    for (int phase = 0; phase < TrianglePhases::kPhases; ++phase) {
      // The fewest chunks of at most triangle_chunk, of equal size (the first
      // count % chunks of them one larger): a chunk costs its own pass over the
      // tiles, and its set-up is held whole.
      const std::size_t count = phases.count(phase);
      const std::size_t chunks = (count + p_.triangleChunk - 1) / p_.triangleChunk;
      for (std::size_t c = 0, first = 0; c < chunks; ++c) {
        watch.restart();
        const std::size_t size = count / chunks + (c < count % chunks ? 1 : 0);
        const std::size_t last = phases.chunkEnd(phase, first, size, numTris);
        std::vector<TriLS> tris;
        setupTriangles(in.world, frame, S_, grid.globalZmax, phases, phase, first, last, tris);
        first = last;
        OrderedBins<std::uint32_t> bins;
        binInfluenceRegions(tris, grid, S_, wx, wy, bins);
        counts_.binEntries += bins.size();
        // Step 2-3's peak: receivers in cell order, tiles, the phases, one chunk's
        // triangles and bins (with their counting cells, released below), the tests'
        // ray origins, the masks and the lut.
        counts_.memoryBytes =
            std::max(counts_.memoryBytes,
                     static_cast<double>(grid.cells.bytes() + grid.axisBytes() + grid.tiles.size() * sizeof(TileBounds) +
                                         phases.bytes() + tris.capacity() * sizeof(TriLS) + bins.bytes()) +
                         originBytes + maskBytes + lutBytes);
        bins.releaseCounters();
        timeRegion_ += watch.ms();
        watch.restart();
        testTiles(tris, grid, bins, in.view, frame, S_, p_.test, wx, wy, passMasks, words, counts_.pairs,
                  aovsOn_ ? &aovs_[0].values : nullptr);
        timeTest_ += watch.ms();
      }
    }

    // ---- 4. Resolve: V = fraction of unblocked samples, into the pixels.
    watch.restart();
    parallelFor(0, receivers.size(), 4096, [&](std::size_t e) {
      const std::uint64_t* m = passMasks.data() + e * words;
      int blocked = 0;
      for (int k = 0; k < words; ++k) blocked += std::popcount(m[k]);
      vis[receivers[e].pixel] = static_cast<float>(S_.n - blocked) / static_cast<float>(S_.n);
      if (!masks_.empty()) std::copy(m, m + words, masks_.pixel(receivers[e].pixel).begin());
    });
    timeResolve_ += watch.ms();
  }

  Params p_;
  SampleTable S_;
  std::uint64_t signature_ = 0;
  glm::dvec2 lightSize_{-1.0};
  EmitterShape lightShape_ = EmitterShape::Point;
  SampleMasks masks_;                   // pixel order, only with dump_masks
  // One pass's masks, in its grid's receiver order, and before them the pass's sort
  // scratch (runPass); kept across passes and frames.
  ScratchStorage maskStorage_;
  SamplePositions world_;                 // the light samples in world space
  bool dirs_ = false;                     // world_ holds directions (a sun)
  std::vector<bool> closed_;
  Counts counts_;
  double timeBuild_ = 0, timeRegion_ = 0, timeTest_ = 0, timeResolve_ = 0;
  Counters counters_;
  bool aovsOn_ = false;
  std::vector<Aov> aovs_;
};

}  // namespace

AlgorithmInfo afsmAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "afsm";
  info.summary = "sample-based visibility with alias-free shadow maps: the reference's answer by rasterization";
  info.reference = "E. Sintorn, E. Eisemann, U. Assarsson, Sample Based Visibility for Soft Shadows using Alias-free "
                   "Shadow Maps, EGSR 2008; T. Aila, S. Laine, Alias-Free Shadow Maps, EGSR 2004";
  // The shared light-sample block; the pattern must match the reference's to compare masks.
  info.params = lightSampleParams();
  for (ParamSpec& s : info.params)
    if (s.key == "rotate") s.help = "must stay false: afsm tests every triangle against one sample set for all pixels";
  info.params.insert(info.params.end(), {
      {"test", ParamType::Choice, "exact", "", "exact: line tests per sample; lut: (angle, offset) lookup tables",
       {"exact", "lut"}},
      // 256 x 256: a 1 MiB table at N = 256, half of it stored (512 x 512 was 8 MiB
      // whole, four times the L2, and 5-15% slower; agreement 0.99949-0.99994 against
      // 0.99975-0.99997: bench/README.md, afsm's receiver scan).
      {"lut_angles", ParamType::Int, "256", "bins", "lut: angle resolution of the table (even: a shared edge's two "
                                                    "sides then take complementary rows)", {}, 8, 4096},
      {"lut_offsets", ParamType::Int, "256", "bins", "lut: offset resolution of the table", {}, 8, 4096},
      {"backface_skip", ParamType::Bool, "true", "", "skip triangles of closed objects that face away from the whole light", {}},
      {"region_scale", ParamType::Float, "1", "", "scale of the influence-region widening; < 1 is NOT conservative "
                                                  "(debugging only)", {}, 0.0, 10.0},
      {"grid_quantile", ParamType::Float, "0.005", "", "fraction of receivers on each side left outside the grid's "
                                                       "bounds (they share the border cells)", {}, 0.0, 0.45},
      {"triangle_chunk", ParamType::Int, "24576", "triangles", "most triangles set up, binned and tested at a "
       "time (each phase in the fewest equal chunks): smaller holds less memory (136 bytes a triangle), larger "
       "costs less time; the masks are the same", {}, 1, 1 << 30},
      {"dump_masks", ParamType::Bool, "false", "", "keep the per-sample occlusion bits (occlusion_masks.bin)", {}},
  });
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    Afsm::Params p;
    p.samples = lightSampleSettings(ps);
    if (p.samples.rotatePerPixel)
      paramError("afsm", "rotate", "true", "per-pixel rotation is not supported: afsm tests every triangle against "
                 "one sample set shared by every pixel");
    p.gridQuantile = ps.getFloat("grid_quantile");
    p.test = ps.getChoice("test") == "lut" ? TestKind::Lut : TestKind::Exact;
    p.lutAngles = ps.getInt("lut_angles");
    // A triangle's edge and its neighbour's, the same line with opposite directions,
    // fall in bins t and t + lut_angles / 2, whose centre lines are each other's
    // negation, only for an even count: their rows are then complementary, and no
    // sample slips between two triangles that share an edge. Odd counts let light
    // through the umbra along shared edges (up to V = 0.3 on mobile_bunny at 9).
    if (p.lutAngles % 2 != 0)
      paramError("afsm", "lut_angles", std::to_string(p.lutAngles),
                 "must be even: with an odd count the rows of a shared edge's two sides are not complementary, and "
                 "light leaks between the triangles");
    p.lutOffsets = ps.getInt("lut_offsets");
    p.backfaceSkip = ps.getBool("backface_skip");
    p.regionScale = ps.getFloat("region_scale");
    p.dumpMasks = ps.getBool("dump_masks");
    p.triangleChunk = static_cast<std::size_t>(ps.getInt("triangle_chunk"));
    return std::make_unique<Afsm>(p);
  };
  return info;
}

}  // namespace penumbra
