#include "penumbra/shadows/afsm.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include "penumbra/rt/light_samples.h"
#include "penumbra/rt/shadow_rays.h"
#include "penumbra/scenes/error.h"
#include "sample_tests.h"

namespace penumbra {

namespace {

using namespace detail;
using Clock = std::chrono::steady_clock;
/// floor((v - origin) / step) clamped to [0, n - 1], clamped before the conversion:
/// regions of triangles that cross the light's plane reach |x/z| ~ 1e8 and more,
/// which overflows int (and the conversion is then undefined: on x86 it yields
/// INT_MIN, which clamped the far end of a region to 0 and dropped its tiles).
int clampedIndex(double v, double origin, double step, int n) {
  const double q = std::floor((v - origin) / step);
  if (!(q >= 0.0)) return 0;  // also NaN
  return q >= static_cast<double>(n - 1) ? n - 1 : static_cast<int>(q);
}

double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

constexpr int kTileCells = 8;  // tiles are kTileCells x kTileCells grid cells

enum class TestKind { Exact, Lut };

/// The light's frame: light-space coordinates (x along right, y along up, z along the
/// normal), z multiplied by `sign` in the mirrored pass for receivers behind the light.
struct LightFrame {
  glm::dvec3 c, R, U, F;
  double sign = 1.0;
  [[nodiscard]] glm::dvec3 toLight(const glm::dvec3& w) const {
    const glm::dvec3 d = w - c;
    return {glm::dot(d, R), glm::dot(d, U), sign * glm::dot(d, F)};
  }
};

/// A triangle in light space (of the current half-space pass).
struct TriLS {
  glm::dvec3 v[3];
  float zmin;
  float a0, a1, b0, b1;  // image-plane bounding box of its part in front of the light plane
  std::uint32_t id;
  // Unit normal n, offset d (n . p = d on the plane), a tolerance for side tests, and
  // the side the whole light rectangle is on: +1 / -1 beyond +tol / -tol, 0 if cut.
  glm::dvec3 n{0.0};
  double d = 0.0, scale = 0.0, tol = 0.0;  // scale: largest |coordinate|; tol = 1e-7 scale
  int lightSide = 0;
  bool deep = false;  // depth range > 5% of its nearest depth (see step 2)
};

/// The receivers of one tile: the bounds of o.x / o.z, o.y / o.z and o.z. They lie in
/// the frustum piece spanned by these bounds, whose 8 corners are returned.
struct TileBounds {
  double a0 = 1e300, a1 = -1e300, b0 = 1e300, b1 = -1e300, z0 = 1e300, z1 = -1e300;
  /// a, b: o.x / o.z and o.y / o.z rounded to float (a relative 6e-8), so the bounds
  /// are widened by 1e-6 relative, which keeps the frustum piece around every o.
  void add(float a, float b, double z) {
    const double sa = 1e-6 * std::abs(a) + 1e-30, sb = 1e-6 * std::abs(b) + 1e-30;
    a0 = std::min(a0, a - sa);
    a1 = std::max(a1, a + sa);
    b0 = std::min(b0, b - sb);
    b1 = std::max(b1, b + sb);
    z0 = std::min(z0, z);
    z1 = std::max(z1, z);
  }
  [[nodiscard]] bool used() const { return z0 <= z1; }
  /// The deepest receiver, rounded to float as the triangles' nearest depths are.
  [[nodiscard]] float zmax() const { return used() ? static_cast<float>(z1) : 0.0f; }
  void corners(glm::dvec3 (&c)[8]) const {
    int k = 0;
    for (double z : {z0, z1})
      for (double a : {a0, a1})
        for (double b : {b0, b1}) c[k++] = {a * z, b * z, z};
  }
};

struct Receiver {
  std::uint32_t pixel;
  glm::dvec3 o;       // ray origin (offset, as the reference), light space
  double oScale;      // max |o_i| (tolerance of the pyramid test)
  float a, b;         // image-plane position of o
  float invZ;         // 1 / o.z
};

class Afsm final : public ShadowAlgorithm {
 public:
  struct Params {
    LightSampleSettings samples;
    TestKind test = TestKind::Exact;
    int lutAngles = 512, lutOffsets = 512;
    bool backfaceSkip = true;
    double regionScale = 1.0;
    double gridQuantile = 0.005;
    bool dumpMasks = false;
  };
  explicit Afsm(const Params& p) : p_(p) {}

  void beginFrame(const FrameContext& f) override {
    // Closed (watertight, consistently wound) objects, for the back-face skip.
    closed_.assign(f.scene.objects.size(), false);
    if (!p_.backfaceSkip) return;
    for (std::size_t o = 0; o < f.scene.objects.size(); ++o) {
      const TriangleMesh* m = f.scene.objects[o].mesh.get();
      auto it = closedCache_.find(m);
      if (it == closedCache_.end()) it = closedCache_.emplace(m, isClosed(*m)).first;
      closed_[o] = it->second;
    }
  }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const auto t0 = Clock::now();
    LightSampleSettings ss = p_.samples;
    ss.seed ^= in.seed;
    const LightSampleSet set(ss, in.lightIndex);
    if (ss.rotatePerPixel) inputError("--param afsm.rotate: per-pixel rotation is not supported (one shared sample set)");
    prepareSamples(set, in.light);
    SamplePositions world;
    world.assign(set.worldPositions(in.light));
    const int W = in.view.width, H = in.view.height;
    masks_.resize(W, H, S_.n);
    masks_.sampleSet = set.signature();
    const Basis lb = in.light.basis();
    LightFrame frame{glm::dvec3(in.light.wsPosition), lb.right, lb.up, lb.forward, 1.0};

    // Receivers: horizon bits (with the expression traceReceiver uses, so the two
    // agree bit for bit) and the half-space of each ray origin. Rows are gathered in
    // order, so the lists are the same for any thread count.
    std::vector<std::uint32_t> front, back;
    counts_ = {};
    {
      std::vector<std::vector<std::uint32_t>> rowFront(H), rowBack(H);
      tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y != rows.end(); ++y)
          for (int x = 0; x < W; ++x) {
            const std::size_t p = static_cast<std::size_t>(y) * W + x;
            const ViewSample& s = in.view.samples[p];
            std::span<std::uint64_t> m = masks_.pixel(p);
            std::fill(m.begin(), m.end(), 0ull);
            if (!s.covered()) continue;
            horizonBits(world, s, m);
            const glm::dvec3 o(offsetRayOrigin(s.wsPos, s.wsGeomNormal));
            (frame.toLight(o).z > 0.0 ? rowFront[y] : rowBack[y]).push_back(static_cast<std::uint32_t>(p));
          }
      });
      for (int y = 0; y < H; ++y) {
        front.insert(front.end(), rowFront[y].begin(), rowFront[y].end());
        back.insert(back.end(), rowBack[y].begin(), rowBack[y].end());
      }
    }
    timeBuild_ = msSince(t0);
    timeRegion_ = timeTest_ = 0.0;
    runPass(in, frame, front, 1.0);
    runPass(in, frame, back, -1.0);

    const auto tr = Clock::now();
    forEachRow(
        in.view, vis,
        [&](int y, std::span<float> row) {
          for (int x = 0; x < W; ++x) {
            const std::size_t p = static_cast<std::size_t>(y) * W + x;
            if (!in.view.samples[p].covered()) {
              row[x] = 1.0f;
              continue;
            }
            int blocked = 0;
            for (std::uint64_t w : masks_.pixel(p)) blocked += std::popcount(w);
            row[x] = static_cast<float>(S_.n - blocked) / static_cast<float>(S_.n);
          }
        },
        in.progress);
    const double timeResolve = msSince(tr);
    counters_ = {{"samples", S_.n},
                 {"receivers_front", static_cast<double>(front.size())},
                 {"receivers_behind_light", static_cast<double>(back.size())},
                 {"triangles_skipped_backface", static_cast<double>(counts_.backface)},
                 {"bin_entries", static_cast<double>(counts_.binEntries)},
                 {"pair_tests", static_cast<double>(counts_.pairTests)},
                 {"pairs_skipped_full_mask", static_cast<double>(counts_.fullSkips)},
                 {"pairs_skipped_plane", static_cast<double>(counts_.planeSkips)},
                 {"pairs_skipped_pyramid", static_cast<double>(counts_.pyramidSkips)},
                 {"memory_mb", counts_.memoryBytes / 1048576.0},
                 {"ms_list_build", timeBuild_ + counts_.listMs},
                 {"ms_region_raster", timeRegion_},
                 {"ms_sample_tests", timeTest_},
                 {"ms_resolve", timeResolve}};
  }

  [[nodiscard]] std::vector<std::pair<std::string, double>> counters() const override { return counters_; }
  [[nodiscard]] const SampleMasks* sampleMasks() const override { return p_.dumpMasks ? &masks_ : nullptr; }

 private:
  /// Occlusion by the receiver's own tangent plane (rt/shadow_rays.h's horizon rule).
  void horizonBits(const SamplePositions& sp, const ViewSample& s, std::span<std::uint64_t> m) const {
    const glm::vec3 n = s.wsGeomNormal, p = s.wsPos;
    int i = 0;
#if defined(__SSE2__)
    const __m128 px = _mm_set1_ps(p.x), py = _mm_set1_ps(p.y), pz = _mm_set1_ps(p.z);
    const __m128 nx = _mm_set1_ps(n.x), ny = _mm_set1_ps(n.y), nz = _mm_set1_ps(n.z), zero = _mm_setzero_ps();
    for (; i + 4 <= S_.n; i += 4) {
      const __m128 h = _mm_add_ps(_mm_add_ps(_mm_mul_ps(nx, _mm_sub_ps(_mm_loadu_ps(&sp.x[i]), px)),
                                             _mm_mul_ps(ny, _mm_sub_ps(_mm_loadu_ps(&sp.y[i]), py))),
                                  _mm_mul_ps(nz, _mm_sub_ps(_mm_loadu_ps(&sp.z[i]), pz)));
      const std::uint64_t below = static_cast<std::uint64_t>(_mm_movemask_ps(_mm_cmpgt_ps(h, zero))) ^ 0xfull;
      m[static_cast<std::size_t>(i) >> 6] |= below << (i & 63);
    }
#endif
    for (; i < S_.n; ++i) {
      const glm::vec3 a = sp.aos[i] - p;
      if (!((n.x * a.x + n.y * a.y) + n.z * a.z > 0.0f)) m[static_cast<std::size_t>(i) >> 6] |= 1ull << (i & 63);
    }
  }

  static bool isClosed(const TriangleMesh& m) {
    // Closed and consistently wound: on welded positions, every directed edge occurs
    // exactly once and so does its reverse. Sorted edge lists instead of a map.
    struct P {
      float x, y, z;
      auto operator<=>(const P&) const = default;
    };
    std::vector<std::pair<P, P>> e;
    e.reserve(m.triangles.size() * 3);
    for (const auto& t : m.triangles)
      for (int k = 0; k < 3; ++k) {
        const glm::vec3 a = m.positions[t[k]], b = m.positions[t[(k + 1) % 3]];
        e.push_back({{a.x, a.y, a.z}, {b.x, b.y, b.z}});
      }
    std::sort(e.begin(), e.end());
    for (std::size_t i = 1; i < e.size(); ++i)
      if (e[i] == e[i - 1]) return false;  // a directed edge used twice
    for (const auto& [a, b] : e)
      if (!std::binary_search(e.begin(), e.end(), std::pair<P, P>{b, a})) return false;
    return true;
  }

  void prepareSamples(const LightSampleSet& set, const Light& light) {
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
    std::uint64_t backface = 0, binEntries = 0, pairTests = 0, fullSkips = 0, planeSkips = 0, pyramidSkips = 0;
    double memoryBytes = 0, listMs = 0;
  };

  /// Steps 1-3 for the receivers of one half-space (sign = +1: in front of the light).
  void runPass(const ShadowInputs& in, LightFrame frame, const std::vector<std::uint32_t>& pixels, double sign) {
    if (pixels.empty()) return;
    frame.sign = sign;
    const auto tList = Clock::now();
    // ---- 1. Receivers and the grid over their image-plane bounding box.
    std::vector<Receiver> recv(pixels.size());
    tbb::parallel_for(std::size_t(0), pixels.size(), [&](std::size_t i) {
      const ViewSample& s = in.view.samples[pixels[i]];
      Receiver& r = recv[i];
      r.pixel = pixels[i];
      r.o = frame.toLight(glm::dvec3(offsetRayOrigin(s.wsPos, s.wsGeomNormal)));
      r.oScale = std::max({std::abs(r.o.x), std::abs(r.o.y), std::abs(r.o.z)});
      const double z = std::max(r.o.z, 1e-30);
      r.a = static_cast<float>(r.o.x / z);
      r.b = static_cast<float>(r.o.y / z);
      r.invZ = static_cast<float>(1.0 / z);
    });
    // Grid bounds: the q and 1 - q quantiles (q = grid_quantile, 0.5%) of the receivers' image positions
    // (receivers next to the light's plane have |x/z| without bound and would
    // otherwise squeeze everyone else into a few cells). Receivers outside fall into
    // the border cells, and influence regions are clamped the same way, so nothing
    // is missed.
    float a0, a1, b0, b1;
    {
      std::vector<float> as(recv.size()), bs(recv.size());
      for (std::size_t i = 0; i < recv.size(); ++i) {
        as[i] = recv[i].a;
        bs[i] = recv[i].b;
      }
      auto quantile = [](std::vector<float>& v, double q) {
        const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1)));
        std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
        return v[k];
      };
      a0 = quantile(as, p_.gridQuantile);
      a1 = quantile(as, 1.0 - p_.gridQuantile);
      b0 = quantile(bs, p_.gridQuantile);
      b1 = quantile(bs, 1.0 - p_.gridQuantile);
      const float pa = 0.05f * (a1 - a0) + 1e-6f, pb = 0.05f * (b1 - b0) + 1e-6f;
      a0 -= pa;
      a1 += pa;
      b0 -= pb;
      b1 += pb;
    }
    const int G = std::clamp(static_cast<int>(std::sqrt(static_cast<double>(recv.size()))), 16, 2048);
    const double extent = std::max({static_cast<double>(a1 - a0), static_cast<double>(b1 - b0), 1e-12});
    const double cell = extent * (1.0 + 1e-6) / G;
    auto cellOf = [&](double a, double b, int& cx, int& cy) {
      cx = clampedIndex(a, a0, cell, G);
      cy = clampedIndex(b, b0, cell, G);
    };
    // Count, exclusive prefix sum, compact array (receivers in pixel order per cell).
    std::vector<std::uint32_t> start(static_cast<std::size_t>(G) * G + 1, 0);
    std::vector<std::uint32_t> cellIndex(recv.size());
    for (std::size_t i = 0; i < recv.size(); ++i) {
      int cx, cy;
      cellOf(recv[i].a, recv[i].b, cx, cy);
      cellIndex[i] = static_cast<std::uint32_t>(cy * G + cx);
      ++start[cellIndex[i] + 1];
    }
    for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
    // The receivers themselves are stored in cell order (not indices), so that the
    // test loop reads each cell's receivers sequentially.
    std::vector<Receiver> byCell(recv.size());
    {
      std::vector<std::uint32_t> cursor(start.begin(), start.end() - 1);
      for (std::size_t i = 0; i < recv.size(); ++i) byCell[cursor[cellIndex[i]]++] = recv[i];
    }
    // Tiles and the deepest receiver of each.
    const int tilesX = (G + kTileCells - 1) / kTileCells, tilesY = tilesX;
    std::vector<TileBounds> tileBounds(static_cast<std::size_t>(tilesX) * tilesY);
    for (std::size_t i = 0; i < recv.size(); ++i) {
      const int cx = static_cast<int>(cellIndex[i] % G), cy = static_cast<int>(cellIndex[i] / G);
      const std::size_t t = static_cast<std::size_t>(cy / kTileCells) * tilesX + cx / kTileCells;
      tileBounds[t].add(recv[i].a, recv[i].b, recv[i].o.z);
    }
    float globalZmax = 0.0f;
    for (const TileBounds& b : tileBounds) globalZmax = std::max(globalZmax, b.zmax());
    // Peak memory, phase 1 (receivers twice, while they are sorted into cells).
    const double tileBytes = static_cast<double>(tileBounds.size() * sizeof(TileBounds));
    const double listBytes = static_cast<double>(start.size() * 4 + masks_.bits.size() * 8) + tileBytes;
    counts_.memoryBytes = std::max(counts_.memoryBytes, static_cast<double>(recv.size() * (2 * sizeof(Receiver) + 4)) + listBytes);
    recv = {};  // byCell holds them from here on
    counts_.listMs += msSince(tList);

    // ---- 2. Influence regions, binned into tiles in triangle order.
    const auto tRegion = Clock::now();
    const WorldGeometry& world = in.world;
    const std::size_t nt = world.triangles.size();
    const double wx = S_.maxX * p_.regionScale, wy = S_.maxY * p_.regionScale;
    // Light corners (light space) for the back-face test.
    std::vector<TriLS> tris;
    tris.reserve(nt / 4);
    std::vector<std::uint32_t> binCount(tileBounds.size() + 1, 0);
    std::uint64_t backface = 0;
    {
      struct Local {
        std::vector<TriLS> tris;
        std::uint64_t backface = 0;
      };
      const std::size_t chunk = 4096, nChunks = (nt + chunk - 1) / chunk;
      std::vector<Local> locals(nChunks);
      tbb::parallel_for(std::size_t(0), nChunks, [&](std::size_t c) {
        Local& L = locals[c];
        for (std::size_t t = c * chunk; t < std::min(nt, (c + 1) * chunk); ++t) {
          const glm::uvec3 idx = world.triangles[t];
          TriLS T;
          for (int k = 0; k < 3; ++k) T.v[k] = frame.toLight(glm::dvec3(world.wsPositions[idx[k]]));
          const double zmin = std::min({T.v[0].z, T.v[1].z, T.v[2].z});
          if (zmin >= globalZmax) continue;                                      // behind every receiver
          if (std::max({T.v[0].z, T.v[1].z, T.v[2].z}) <= 0.0) continue;         // behind the light plane
          if (p_.backfaceSkip && closed_[world.triObject[t]]) {
            // Entire light behind the triangle's (outward) plane: never the first hit.
            const glm::dvec3 n = glm::cross(T.v[1] - T.v[0], T.v[2] - T.v[0]);
            bool allBehind = true;
            for (int sx = -1; sx <= 1 && allBehind; sx += 2)
              for (int sy = -1; sy <= 1 && allBehind; sy += 2)
                // (times frame.sign: the mirrored frame reverses every cross product)
                allBehind = frame.sign * glm::dot(n, glm::dvec3(sx * S_.maxX, sy * S_.maxY, 0.0) - T.v[0]) < 0.0;
            if (allBehind) {
              ++L.backface;
              continue;
            }
          }
          // Image bounding box of the part in front of the light plane (clip z at a
          // small epsilon: the part behind cannot block front receivers).
          const double eps = 1e-9 * std::max(1.0, static_cast<double>(globalZmax));
          double ia0 = 1e300, ia1 = -1e300, ib0 = 1e300, ib1 = -1e300;
          auto addPoint = [&](const glm::dvec3& q) {
            const double z = std::max(q.z, eps);
            ia0 = std::min(ia0, q.x / z);
            ia1 = std::max(ia1, q.x / z);
            ib0 = std::min(ib0, q.y / z);
            ib1 = std::max(ib1, q.y / z);
          };
          for (int k = 0; k < 3; ++k) {
            const glm::dvec3 &p = T.v[k], &q = T.v[(k + 1) % 3];
            if (p.z > eps) addPoint(p);
            if ((p.z > eps) != (q.z > eps)) addPoint(p + (q - p) * ((eps - p.z) / (q.z - p.z)));
          }
          T.zmin = static_cast<float>(std::max(zmin, eps));
          // The box test widens by the nearest depth for the whole triangle: tight for
          // small triangles, loose for deep ones (floors, walls, anything crossing the
          // light's plane), which get the per-receiver plane and pyramid tests too.
          T.deep = std::max({T.v[0].z, T.v[1].z, T.v[2].z}) - zmin > 0.05 * std::max(zmin, 0.0);
          T.a0 = static_cast<float>(ia0);
          T.a1 = static_cast<float>(ia1);
          T.b0 = static_cast<float>(ib0);
          T.b1 = static_cast<float>(ib1);
          T.id = static_cast<std::uint32_t>(t);
          setPlane(T);
          L.tris.push_back(T);
        }
      });
      for (auto& L : locals) {
        tris.insert(tris.end(), L.tris.begin(), L.tris.end());
        backface += L.backface;
      }
    }
    counts_.backface += backface;
    // Per tile: widen by the tile's own deepest receiver.
    auto tileRange = [&](const TriLS& T, float zmax, double& ta0, double& ta1, double& tb0, double& tb1) {
      const double k = 1.0 / T.zmin - 1.0 / zmax;  // > 0 when the tile has receivers behind
      ta0 = T.a0 - wx * k;
      ta1 = T.a1 + wx * k;
      tb0 = T.b0 - wy * k;
      tb1 = T.b1 + wy * k;
    };
    auto forTiles = [&](const TriLS& T, auto&& fn) {
      double ga0, ga1, gb0, gb1;
      tileRange(T, globalZmax, ga0, ga1, gb0, gb1);
      // Receivers outside the grid's bounds sit in the border cells, so regions are
      // clamped to the grid the same way (a region entirely beyond an edge still
      // reaches the border tiles), and border tiles extend to infinity.
      const double tileSpan = cell * kTileCells;
      const int tx0 = clampedIndex(ga0, a0, tileSpan, tilesX), tx1 = clampedIndex(ga1, a0, tileSpan, tilesX);
      const int ty0 = clampedIndex(gb0, b0, tileSpan, tilesY), ty1 = clampedIndex(gb1, b0, tileSpan, tilesY);
      for (int ty = ty0; ty <= ty1; ++ty)
        for (int tx = tx0; tx <= tx1; ++tx) {
          const std::size_t t = static_cast<std::size_t>(ty) * tilesX + tx;
          if (!tileBounds[t].used() || tileBounds[t].zmax() <= T.zmin) continue;
          double ta0, ta1, tb0, tb1;
          tileRange(T, tileBounds[t].zmax(), ta0, ta1, tb0, tb1);
          const double inf = std::numeric_limits<double>::infinity();
          const double cx0 = tx == 0 ? -inf : a0 + tx * tileSpan, cx1 = tx == tilesX - 1 ? inf : a0 + (tx + 1) * tileSpan;
          const double cy0 = ty == 0 ? -inf : b0 + ty * tileSpan, cy1 = ty == tilesY - 1 ? inf : b0 + (ty + 1) * tileSpan;
          if (ta1 < cx0 || ta0 > cx1 || tb1 < cy0 || tb0 > cy1) continue;
          if (T.deep && (tileOnLightSide(T, tileBounds[t]) || outsideLightPyramidOfTile(T, tileBounds[t]))) continue;
          fn(t);
        }
    };
    // (tile, triangle) pairs per chunk of triangles in parallel, then counted and
    // scattered in chunk order: every bin lists its triangles in submission order.
    const std::size_t binChunk = 1024, nBinChunks = (tris.size() + binChunk - 1) / binChunk;
    std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> chunkPairs(nBinChunks);
    tbb::parallel_for(std::size_t(0), nBinChunks, [&](std::size_t c) {
      for (std::size_t i = c * binChunk; i < std::min(tris.size(), (c + 1) * binChunk); ++i)
        forTiles(tris[i], [&](std::size_t t) {
          chunkPairs[c].emplace_back(static_cast<std::uint32_t>(t), static_cast<std::uint32_t>(i));
        });
    });
    for (const auto& pairs : chunkPairs)
      for (const auto& [t, i] : pairs) ++binCount[t + 1];
    for (std::size_t t = 1; t < binCount.size(); ++t) binCount[t] += binCount[t - 1];
    std::vector<std::uint32_t> bins(binCount.back());
    {
      std::vector<std::uint32_t> cursor(binCount.begin(), binCount.end() - 1);
      for (const auto& pairs : chunkPairs)
        for (const auto& [t, i] : pairs) bins[cursor[t]++] = i;
    }
    counts_.binEntries += bins.size();
    // Phase 2: receivers in cell order, triangles, (tile, triangle) pairs and bins.
    counts_.memoryBytes = std::max(
        counts_.memoryBytes, static_cast<double>(byCell.size() * sizeof(Receiver) + tris.size() * sizeof(TriLS) +
                                                 bins.size() * (4 + 8)) + listBytes);
    chunkPairs = {};
    timeRegion_ += msSince(tRegion);

    // ---- 3. Tests, one task per tile (each receiver belongs to one tile).
    const auto tTest = Clock::now();
    const float wxf = static_cast<float>(wx), wyf = static_cast<float>(wy);
    struct Tally {
      std::uint64_t tests = 0, skips = 0, planeSkips = 0, pyramidSkips = 0;
    };
    tbb::enumerable_thread_specific<Tally> tally;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, tileBounds.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
      auto& [tests, skips, planeSkips, pyramidSkips] = tally.local();
      std::vector<std::uint64_t> scratch(static_cast<std::size_t>(S_.words) * 4);
      for (std::size_t t = r.begin(); t != r.end(); ++t) {
        if (!tileBounds[t].used()) continue;
        const int tx = static_cast<int>(t % tilesX), ty = static_cast<int>(t / tilesX);
        const int cx0 = tx * kTileCells, cy0 = ty * kTileCells;
        const int cx1 = std::min(G, cx0 + kTileCells), cy1 = std::min(G, cy0 + kTileCells);
        for (std::uint32_t b = binCount[t]; b < binCount[t + 1]; ++b) {
          const TriLS& T = tris[bins[b]];
          double ta0, ta1, tb0, tb1;
          tileRange(T, tileBounds[t].zmax(), ta0, ta1, tb0, tb1);
          // Clamped to the grid first (see forTiles), then to the tile.
          const int x0 = std::max(cx0, clampedIndex(ta0, a0, cell, G)), x1 = std::min(cx1 - 1, clampedIndex(ta1, a0, cell, G));
          const int y0 = std::max(cy0, clampedIndex(tb0, b0, cell, G)), y1 = std::min(cy1 - 1, clampedIndex(tb1, b0, cell, G));
          for (int cy = y0; cy <= y1; ++cy)
            for (int cx = x0; cx <= x1; ++cx) {
              const std::size_t c = static_cast<std::size_t>(cy) * G + cx;
              for (std::uint32_t k = start[c]; k < start[c + 1]; ++k) {
                const Receiver& rc = byCell[k];
                if (rc.o.z <= T.zmin) continue;  // in front of the whole triangle
                // The influence region for this receiver's own depth (the tile used its
                // deepest receiver): widened by the light's half-extent x (1/z_t - 1/z).
                // Slack of 1e-4 relative covers the float rounding of a, b and invZ.
                const float kw = (1.0f / T.zmin - rc.invZ) * 1.0001f;
                const float slackA = 1e-4f * (std::abs(rc.a) + 1e-6f), slackB = 1e-4f * (std::abs(rc.b) + 1e-6f);
                if (rc.a < T.a0 - wxf * kw - slackA || rc.a > T.a1 + wxf * kw + slackA ||
                    rc.b < T.b0 - wyf * kw - slackB || rc.b > T.b1 + wyf * kw + slackB)
                  continue;
                if (T.deep) {  // the tile's culls again, for this receiver alone
                  if (onLightSide(T, &rc.o, 1)) {
                    ++planeSkips;
                    continue;
                  }
                  if (outsideLightPyramid(T, rc)) {
                    ++pyramidSkips;
                    continue;
                  }
                }
                std::span<std::uint64_t> mask = masks_.pixel(rc.pixel);
                if (allSamplesSet(S_, mask)) {
                  ++skips;
                  continue;
                }
                ++tests;
                testPair(T, rc.o, mask, scratch.data());
              }
            }
        }
      }
    });
    for (const Tally& k : tally) {
      counts_.pairTests += k.tests;
      counts_.fullSkips += k.skips;
      counts_.planeSkips += k.planeSkips;
      counts_.pyramidSkips += k.pyramidSkips;
    }
    timeTest_ += msSince(tTest);
  }

  /// T's plane and the side of it the light is on (see TriLS).
  void setPlane(TriLS& T) const {
    const glm::dvec3 c = glm::cross(T.v[1] - T.v[0], T.v[2] - T.v[0]);
    const double len = glm::length(c);
    double scale = S_.maxX + S_.maxY;
    for (const glm::dvec3& v : T.v) scale = std::max({scale, std::abs(v.x), std::abs(v.y), std::abs(v.z)});
    T.scale = scale;
    T.tol = 1e-7 * scale;
    if (!(len > 0.0)) return;  // degenerate: lightSide stays 0 (never culled)
    T.n = c / len;
    T.d = glm::dot(T.n, T.v[0]);
    double lo = 1e300, hi = -1e300;
    for (int sx = -1; sx <= 1; sx += 2)
      for (int sy = -1; sy <= 1; sy += 2) {
        const double e = T.n.x * (sx * S_.maxX) + T.n.y * (sy * S_.maxY) - T.d;
        lo = std::min(lo, e);
        hi = std::max(hi, e);
      }
    T.lightSide = lo > T.tol ? 1 : hi < -T.tol ? -1 : 0;
  }

  /// True when the points `ps` (every receiver of a tile: the 8 corners of its frustum
  /// piece; or one receiver) are all strictly on the light's side of T's plane: then
  /// every segment from them to a light point (inside the convex hull of the points and
  /// the light's rectangle) stays on that side and cannot meet T. This bounds the
  /// regions of triangles that cross the light's plane, which are otherwise unbounded
  /// (Sponza's walls and floors, most of its pairs).
  [[nodiscard]] static bool onLightSide(const TriLS& T, const glm::dvec3* ps, int n) {
    if (T.lightSide == 0) return false;
    for (int k = 0; k < n; ++k) {
      const glm::dvec3& p = ps[k];
      const double side = (glm::dot(T.n, p) - T.d) * T.lightSide;
      if (!(side > T.tol + 1e-7 * std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}))) return false;
    }
    return true;
  }
  [[nodiscard]] static bool tileOnLightSide(const TriLS& T, const TileBounds& b) {
    glm::dvec3 c[8];
    b.corners(c);
    return onLightSide(T, c, 8);
  }

  /// True when all of T lies strictly outside one side plane of the pyramid from the
  /// receiver's origin o to the light's bounding rectangle (|x| <= X, |y| <= Y, z = 0).
  /// The side plane through o and the edge x = X is o.z (p.x - X) - (o.x - X) p.z = 0,
  /// negative at the light's centre; the other three follow by symmetry. Every segment
  /// from o to a light sample lies inside the pyramid, so such a T blocks nothing. This
  /// rejects most of the pairs the influence region's box lets through (on Sponza
  /// 80-85% of them, whose projection from o would miss the light) before clipping.
  [[nodiscard]] bool outsideLightPyramid(const TriLS& T, const Receiver& rc) const {
    return outsidePyramids(T, &rc.o, 1, rc.oScale);
  }

  /// The same for every receiver of a tile at once: each side-plane expression is
  /// linear in o, so over the tile's frustum piece it is extreme at one of its 8
  /// corners; T is outside the x = X plane of every receiver's pyramid iff it is for
  /// all 8 corners.
  [[nodiscard]] bool outsideLightPyramidOfTile(const TriLS& T, const TileBounds& b) const {
    glm::dvec3 c[8];
    b.corners(c);
    double scale = 0.0;
    for (const glm::dvec3& q : c) scale = std::max({scale, std::abs(q.x), std::abs(q.y), std::abs(q.z)});
    return outsidePyramids(T, c, 8, scale);
  }

  /// True when, for one of the four side planes, T is strictly outside it for all of
  /// the `n` apexes `os` (|os| <= oScale).
  [[nodiscard]] bool outsidePyramids(const TriLS& T, const glm::dvec3* os, int n, double oScale) const {
    const double X = S_.maxX, Y = S_.maxY;
    const double eps = 1e-9 * (oScale + X + Y) * T.scale;
    bool outXp = true, outXm = true, outYp = true, outYm = true;
    for (int k = 0; k < n; ++k) {
      const glm::dvec3& o = os[k];
      for (const glm::dvec3& p : T.v) {
        outXp = outXp && o.z * (p.x - X) - (o.x - X) * p.z > eps;
        outXm = outXm && o.z * (p.x + X) - (o.x + X) * p.z < -eps;
        outYp = outYp && o.z * (p.y - Y) - (o.y - Y) * p.z > eps;
        outYm = outYm && o.z * (p.y + Y) - (o.y + Y) * p.z < -eps;
      }
      if (!(outXp || outXm || outYp || outYm)) return false;
    }
    return true;
  }

  /// Blocks, in `mask`, the samples s for which the segment o -> s crosses triangle T.
  ///
  /// Only the part of T between the light's plane and the receiver (0 < z < o.z) can
  /// meet such a segment, so T is clipped to that slab first. The blocked samples are
  /// then exactly those inside every edge plane through o of the clipped polygon: a
  /// half-plane per edge in the light's plane (the polygon projected from o).
  void testPair(const TriLS& T, const glm::dvec3& o, std::span<std::uint64_t> mask, std::uint64_t* scratch) const {
    glm::dvec3 poly[8], tmp[8];
    int n = 3;
    poly[0] = T.v[0];
    poly[1] = T.v[1];
    poly[2] = T.v[2];
    const double zLo = 1e-9 * o.z, zHi = o.z * (1.0 - 1e-7);
    auto clip = [&](double bound, bool keepBelow) {
      int m = 0;
      for (int i = 0; i < n; ++i) {
        const glm::dvec3 &a = poly[i], &b = poly[(i + 1) % n];
        const bool ina = keepBelow ? a.z <= bound : a.z >= bound, inb = keepBelow ? b.z <= bound : b.z >= bound;
        if (ina) tmp[m++] = a;
        if (ina != inb) {
          // From the inside vertex towards the outside one (shared edges give the same point).
          const glm::dvec3& in = ina ? a : b;
          const glm::dvec3& out = ina ? b : a;
          tmp[m++] = in + (out - in) * ((bound - in.z) / (out.z - in.z));
        }
      }
      std::copy(tmp, tmp + m, poly);
      n = m;
    };
    if (std::max({T.v[0].z, T.v[1].z, T.v[2].z}) > zHi) clip(zHi, true);
    // (Every vertex: the first clip may have produced a fourth, and missing one that
    // lies behind the light's plane once let a floor crossing it block whole masks.)
    if (n >= 3 && std::any_of(poly, poly + n, [&](const glm::dvec3& v) { return v.z < zLo; })) clip(zLo, false);
    if (n < 3) return;
    // The polygon projected from o onto z = 0; its bounds for the light test and
    // the strata.
    glm::dvec2 q[8];
    double bx0 = 1e300, bx1 = -1e300, by0 = 1e300, by1 = -1e300;
    for (int k = 0; k < n; ++k) {
      const double f = o.z / (o.z - poly[k].z);
      q[k] = {o.x + (poly[k].x - o.x) * f, o.y + (poly[k].y - o.y) * f};
      bx0 = std::min(bx0, q[k].x);
      bx1 = std::max(bx1, q[k].x);
      by0 = std::min(by0, q[k].y);
      by1 = std::max(by1, q[k].y);
    }
    if (bx1 < -S_.maxX || bx0 > S_.maxX || by1 < -S_.maxY || by0 > S_.maxY) return;  // misses the light
    // Each edge plane through o meets z = 0 in the line through the projected edge;
    // orient the lines by the projected polygon's signed area (inside >= 0).
    double area = 0.0;
    for (int k = 0; k < n; ++k) area += q[k].x * q[(k + 1) % n].y - q[(k + 1) % n].x * q[k].y;
    if (area == 0.0) return;  // seen edge-on from o
    const double sg = area > 0.0 ? 1.0 : -1.0;
    Line lines[8];
    for (int k = 0; k < n; ++k) {
      const double dx = q[(k + 1) % n].x - q[k].x, dy = q[(k + 1) % n].y - q[k].y;
      lines[k] = {-dy * sg, dx * sg, (dy * q[k].x - dx * q[k].y) * sg};
    }
    const int nl = n;
    if (p_.test == TestKind::Lut) {
      std::uint64_t* acc = scratch;
      std::uint64_t* t = scratch + S_.words;
      lutMask(S_, lines[0], acc);
      for (int l = 1; l < nl; ++l) {
        lutMask(S_, lines[l], t);
        for (int k = 0; k < S_.words; ++k) acc[k] &= t[k];
      }
      for (int k = 0; k < S_.words; ++k) mask[k] |= acc[k];
      return;
    }
    // Exact: candidate samples are those whose strata meet the projected bounds.
    int c0, c1, r0, r1;
    if (!strataRange(S_, bx0, bx1, by0, by1, c0, c1, r0, r1)) return;
    blockInside(S_, lines, nl, c0, c1, r0, r1, mask);
  }

  Params p_;
  SampleTable S_;
  std::uint64_t signature_ = 0;
  glm::vec2 lightSize_{-1.0f};
  LightShape lightShape_ = LightShape::Point;
  SampleMasks masks_;
  std::vector<bool> closed_;
  std::map<const TriangleMesh*, bool> closedCache_;
  Counts counts_;
  double timeBuild_ = 0, timeRegion_ = 0, timeTest_ = 0;
  std::vector<std::pair<std::string, double>> counters_;
};

}  // namespace

AlgorithmInfo afsmAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "afsm";
  info.summary = "sample-based visibility with alias-free shadow maps: the reference's answer by rasterization";
  info.reference = "E. Sintorn, E. Eisemann, U. Assarsson, Sample Based Visibility for Soft Shadows using Alias-free "
                   "Shadow Maps, EGSR 2008; T. Aila, S. Laine, Alias-Free Shadow Maps, EGSR 2004";
  info.params = {
      {"samples", ParamType::Int, "256", "samples", "light samples: 1 (hard, the light's centre), 16, 64, 128, 256, 1024",
       {}, 1, 1024},
      {"pattern", ParamType::Choice, "jittered", "", "sample pattern; must match the reference's to compare masks",
       {"jittered", "grid", "centres"}},
      {"seed", ParamType::Int, "0", "", "sample-set seed, combined with --seed", {}, 0, 4294967295.0},
      {"test", ParamType::Choice, "exact", "", "exact: line tests per sample; lut: (angle, offset) lookup tables",
       {"exact", "lut"}},
      {"lut_angles", ParamType::Int, "512", "bins", "lut: angle resolution of the table", {}, 8, 4096},
      {"lut_offsets", ParamType::Int, "512", "bins", "lut: offset resolution of the table", {}, 8, 4096},
      {"backface_skip", ParamType::Bool, "true", "", "skip triangles of closed objects that face away from the whole light", {}},
      {"region_scale", ParamType::Float, "1", "", "scale of the influence-region widening; < 1 is NOT conservative "
                                                  "(debugging only)", {}, 0.0, 10.0},
      {"grid_quantile", ParamType::Float, "0.005", "", "fraction of receivers on each side left outside the grid's "
                                                       "bounds (they share the border cells)", {}, 0.0, 0.45},
      {"dump_masks", ParamType::Bool, "false", "", "keep the per-sample occlusion bits (occlusion_masks.bin)", {}},
  };
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    Afsm::Params p;
    p.gridQuantile = ps.getFloat("grid_quantile");
    p.samples.count = ps.getInt("samples");
    validateSampleCount(p.samples.count, "--param afsm.samples");
    p.samples.pattern = parseSamplePattern(ps.getChoice("pattern"));
    p.samples.seed = static_cast<std::uint64_t>(ps.getFloat("seed"));
    p.test = ps.getChoice("test") == "lut" ? TestKind::Lut : TestKind::Exact;
    p.lutAngles = ps.getInt("lut_angles");
    p.lutOffsets = ps.getInt("lut_offsets");
    p.backfaceSkip = ps.getBool("backface_skip");
    p.regionScale = ps.getFloat("region_scale");
    p.dumpMasks = ps.getBool("dump_masks");
    return std::make_unique<Afsm>(p);
  };
  return info;
}

}  // namespace penumbra
