// `adaptive`: adaptive shadow maps (R. Fernando, S. Fernandez, K. Bala, D. P.
// Greenberg, "Adaptive Shadow Maps", SIGGRAPH 2001; §2.3.4 of the mobile study), as a
// quadtree of map pages refined where shadow edges fall, within a page budget, like
// adaptive and virtual shadow maps.
//
// The base is the light's default map (the fitted orthographic map of a sun, the
// light's own perspective map otherwise). Page (level l, x, y) is the base image's
// square [x, x + 1) x [y, y + 1) in units of base / 2^l, rendered at the page
// resolution (the light's map divided by sqrt(pages) with `split_texels`, so the
// budget's texels equal the light map's). The root (level 0) covers everything.
// Refinement, one round per level (the pipeline renders each round's pages and asks
// again, shadows/algorithm.h): every covered view sample finds its finest page; it
// asks for that page's child under it when, in that page,
//   * it lies at a shadow edge: the hard test (with its bias) at its own texel and at
//     the 8 neighbouring texels does not agree, and
//   * the page is too coarse for the screen: one texel covers more than a pixel
//     (texel footprint > 1; raster/footprint.h), Fernando's resolution criterion;
//   * and the child's level is at most max_level.
// Children asked for by the most view samples are added first (ties: lower level, then
// row, then column), until the budget of `pages` pages (root included) is used.
// Each view sample is then tested (hard or PCF) on its finest page.
//
// Departures from the paper: the paper refines from the previous frame's pages and
// a cache with an LRU budget; here every frame refines from the root within one
// frame's rounds (no temporal reuse), and edges are found from the page's own hard
// test rather than from depth discontinuities in the map.
#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <unordered_map>

#include "map_filter.h"
#include "penumbra/core/parallel.h"
#include "penumbra/raster/footprint.h"
#include "penumbra/shadows/light_views.h"
#include "penumbra/shadows/registry.h"

namespace penumbra {

namespace {

using namespace detail;


struct Page {
  int level = 0, x = 0, y = 0;
  bool operator<(const Page& o) const { return std::tie(level, y, x) < std::tie(o.level, o.y, o.x); }
  bool operator==(const Page& o) const { return level == o.level && x == o.x && y == o.y; }
  /// A unique key (levels <= 12: x, y < 4096).
  [[nodiscard]] std::uint64_t key() const {
    return (static_cast<std::uint64_t>(level) << 48) | (static_cast<std::uint64_t>(y) << 24) | static_cast<std::uint64_t>(x);
  }
};

class Adaptive final : public ShadowAlgorithm {
 public:
  struct Params {
    MapFilter filter;
    int pages = 16, maxLevel = 6;
    bool splitTexels = true;
  };
  explicit Adaptive(const Params& p) : p_(p) {}

  [[nodiscard]] std::vector<LightPass> planLightPasses(const LightPassContext& ctx) const override {
    State& st = state_;
    st = State{};
    st.lightIndex = ctx.lightIndex;
    st.base = defaultLightPass(ctx).view;
    const double shrink = p_.splitTexels ? 1.0 / std::sqrt(static_cast<double>(p_.pages)) : 1.0;
    st.pageW = std::max(1, static_cast<int>(std::lround(ctx.light.map.width * shrink)));
    st.pageH = std::max(1, static_cast<int>(std::lround(ctx.light.map.height * shrink)));
    return {addPage(Page{0, 0, 0}, ctx.raster)};
  }

  [[nodiscard]] std::vector<LightPass> refineLightPasses(const LightPassContext& ctx) const override {
    State& st = state_;
    PENUMBRA_CHECK(st.lightIndex == ctx.lightIndex && ctx.rendered.size() == st.pages.size(), "adaptive: ",
                   ctx.rendered.size(), " maps for ", st.pages.size(), " pages");
    const int budget = p_.pages - static_cast<int>(st.pages.size());
    if (budget <= 0) return {};
    const LightCentre light = ctx.light.centre();
    const ViewSampleBuffer& view = ctx.view;
    // Requests per child page, counted per row and merged in row order (integers).
    std::vector<std::map<Page, int>> perRow(static_cast<std::size_t>(view.height));
    parallelFor(0, static_cast<std::size_t>(view.height), 1, [&](std::size_t y) {
      for (int x = 0; x < view.width; ++x) {
        const ViewSample& s = view.at(x, static_cast<int>(y));
        if (!s.covered()) continue;
        const int m = finestPage(glm::dvec3(s.wsPos));
        if (m < 0) continue;
        const Page& pg = st.pages[m];
        if (pg.level >= p_.maxLevel) continue;
        const LightDepthMap& map = ctx.rendered[m];
        if (!atShadowEdge(s, light, map)) continue;
        if (!(texelFootprintPixels(ctx.camera, map.view, s, x, y) > 1.0)) continue;
        Page child;
        if (!childUnder(pg, glm::dvec3(s.wsPos), child) || st.index.count(child.key())) continue;
        ++perRow[y][child];
      }
    });
    std::map<Page, int> requests;
    for (const auto& row : perRow)
      for (const auto& [pg, n] : row) requests[pg] += n;
    std::vector<std::pair<Page, int>> order(requests.begin(), requests.end());
    std::stable_sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
    std::vector<LightPass> passes;
    for (const auto& [pg, n] : order) {
      if (static_cast<int>(passes.size()) >= budget) break;
      passes.push_back(addPage(pg, ctx.raster));
    }
    return passes;
  }

  void buildMaps(const ShadowInputs& in) override {
    PENUMBRA_CHECK(state_.lightIndex == in.lightIndex && in.maps.size() == state_.pages.size(), "adaptive: ",
                   in.maps.size(), " maps for ", state_.pages.size(), " pages");
    pyramids_.resize(in.maps.size());
    if (p_.filter.usesPyramid())
      for (std::size_t m = 0; m < in.maps.size(); ++m) pyramids_[m].build(in.maps[m]);
  }

  void computeVisibility(const ShadowInputs& in, std::span<float> vis) override {
    const LightCentre light = in.light.centre();
    forEachCoveredSample(in, vis, [&](const ViewSample& s, std::size_t p) {
      const int m = finestPage(glm::dvec3(s.wsPos));
      return m < 0 ? 1.0
                   : mapFilterVisibility(s, light, in.maps[m], &pyramids_[m], p_.filter, in.seed, p, in.lightIndex);
    });
  }

  void mapOfPixels(const ShadowInputs& in, std::span<std::int32_t> mapIndex) const override {
    for (std::size_t p = 0; p < in.view.samples.size(); ++p) {
      const ViewSample& s = in.view.samples[p];
      mapIndex[p] = s.covered() ? finestPage(glm::dvec3(s.wsPos)) : -1;
    }
  }

  [[nodiscard]] Counters counters() const override {
    int deepest = 0;
    for (const Page& pg : state_.pages) deepest = std::max(deepest, pg.level);
    return {{"pages", static_cast<double>(state_.pages.size())},
            {"deepest_level", static_cast<double>(deepest)},
            {"page_texels", static_cast<double>(state_.pageW) * state_.pageH}};
  }

 private:
  struct State {
    std::size_t lightIndex = static_cast<std::size_t>(-1);
    RasterView base;
    int pageW = 1, pageH = 1;
    std::vector<Page> pages;                       // in plan order: pages[i] is map i
    std::unordered_map<std::uint64_t, int> index;  // key(page) -> map index
  };

  /// Registers `pg` and returns its pass.
  LightPass addPage(const Page& pg, const RasterConfig& raster) const {
    State& st = state_;
    const double span = 1.0 / static_cast<double>(1 << pg.level);
    const double x0 = pg.x * span * st.base.width, x1 = (pg.x + 1) * span * st.base.width;
    const double y0 = pg.y * span * st.base.height, y1 = (pg.y + 1) * span * st.base.height;
    LightPass pass;
    pass.label = "page " + std::to_string(pg.level) + "/" + std::to_string(pg.x) + "/" + std::to_string(pg.y);
    pass.raster = raster;
    pass.view = cropView(st.base, x0, y0, x1, y1, st.pageW, st.pageH);
    st.index[pg.key()] = static_cast<int>(st.pages.size());
    st.pages.push_back(pg);
    return pass;
  }

  /// The base-image position of p (NaN if outside the base's depth range).
  [[nodiscard]] bool baseTexel(const glm::dvec3& p, double& bx, double& by) const {
    const RasterView& b = state_.base;
    if (!b.inDepthRange(p)) return false;
    const glm::dvec3 q = b.project(p);
    if (!(q.x >= 0.0 && q.x < b.width && q.y >= 0.0 && q.y < b.height)) return false;
    bx = q.x / b.width;
    by = q.y / b.height;
    return true;
  }

  /// Index of the finest page holding p, -1 if none (outside the base).
  [[nodiscard]] int finestPage(const glm::dvec3& p) const {
    double bx, by;
    if (!baseTexel(p, bx, by)) return -1;
    int found = -1;
    for (int level = 0; level <= p_.maxLevel; ++level) {
      const int n = 1 << level;
      const Page pg{level, std::min(n - 1, static_cast<int>(bx * n)), std::min(n - 1, static_cast<int>(by * n))};
      const auto it = state_.index.find(pg.key());
      if (it == state_.index.end()) break;  // children exist only under existing pages
      found = it->second;
    }
    return found;
  }

  [[nodiscard]] bool childUnder(const Page& pg, const glm::dvec3& p, Page& child) const {
    double bx, by;
    if (!baseTexel(p, bx, by)) return false;
    const int n = 1 << (pg.level + 1);
    child = {pg.level + 1, std::min(n - 1, static_cast<int>(bx * n)), std::min(n - 1, static_cast<int>(by * n))};
    return true;
  }

  /// Whether the hard test of s disagrees between its texel and one of the 8 around it.
  [[nodiscard]] bool atShadowEdge(const ViewSample& s, const LightCentre& light, const LightDepthMap& map) const {
    DepthBias bias = p_.filter.bias;
    const ReceiverLookup r = lookupReceiver(s, light, map.view, bias, false);
    if (r.kind != ReceiverLookup::Kind::Inside) return false;
    const int tx = fastFloor(r.sx), ty = fastFloor(r.sy);
    int lit = 0, tested = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = tx + dx, y = ty + dy;
        if (x < 0 || y < 0 || x >= map.width() || y >= map.height()) continue;
        lit += map.depthAt(x, y) >= r.base ? 1 : 0;
        ++tested;
      }
    return lit != 0 && lit != tested;
  }

  Params p_;
  mutable State state_;  // of the light being rendered (plan, refinement rounds, then its maps)
  std::vector<MinMaxPyramid> pyramids_;
};

}  // namespace

AlgorithmInfo adaptiveAlgorithmInfo() {
  AlgorithmInfo info;
  info.name = "adaptive";
  info.summary = "adaptive shadow maps: a quadtree of map pages refined where shadow edges fall, within a page budget";
  info.reference = "R. Fernando, S. Fernandez, K. Bala, D. P. Greenberg, Adaptive Shadow Maps, SIGGRAPH 2001";
  info.params = {
      {"pages", ParamType::Int, "16", "pages", "page budget, the root page included", {}, 1, 1024},
      {"max_level", ParamType::Int, "6", "", "deepest quadtree level (a level-l page spans 1 / 2^l of the base map)",
       {}, 0, 12},
      {"split_texels", ParamType::Bool, "true", "", "share the light's map texels: each page is (W x H) / pages; "
                                                    "false: each is W x H", {}},
  };
  for (auto& p : mapFilterParams()) info.params.push_back(p);
  info.create = [](const ParamSet& ps) -> std::unique_ptr<ShadowAlgorithm> {
    Adaptive::Params p;
    p.filter = mapFilterFrom(ps);
    p.pages = ps.getInt("pages");
    p.maxLevel = ps.getInt("max_level");
    p.splitTexels = ps.getBool("split_texels");
    return std::make_unique<Adaptive>(p);
  };
  return info;
}

}  // namespace penumbra
