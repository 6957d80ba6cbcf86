#include "penumbra/rt/shadow_rays.h"

#include <embree3/rtcore.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "embree_ray.h"
#include "penumbra/core/error.h"
#include "penumbra/core/sampling.h"

namespace penumbra {

namespace {
constexpr float kTFar = kShadowRayTFar;
// Contacts within a relative 1e-7 of the origin do not count (see the header). At a
// concave crease whose other face contains the normal's direction (a floor meeting a
// wall at 90 degrees), a view sample clamped onto the shared edge keeps its offset
// origin in that face's plane, and Embree reported a hit at t = 0 for every sample:
// isolated black pixels in the reference, where afsm (which clips triangles to
// z < o.z (1 - 1e-7), the same rule) and an exact open-segment test see none.
constexpr float kTNear = 1e-7f;

// Baseline x86-64 has no popcnt instruction; std::popcount would call libgcc.
inline int popcount16(std::uint32_t v) {
  v = v - ((v >> 1) & 0x5555u);
  v = (v & 0x3333u) + ((v >> 2) & 0x3333u);
  v = (v + (v >> 4)) & 0x0f0fu;
  return static_cast<int>((v + (v >> 8)) & 0x1fu);
}

/// tfar of a shadow ray: kTFar of the segment to a point sample (a surface the light
/// sample sits on does not occlude it, see the header); a direction's ray has no end.
float shadowRayTFar(bool direction) { return direction ? std::numeric_limits<float>::infinity() : kTFar; }

/// The shadow ray from o to a point sample (d = sample - o), or with `direction` along
/// a sun's sample direction, t in [shadowRayTNear, shadowRayTFar].
RTCRay shadowRay(const glm::vec3& o, const glm::vec3& sample, bool direction) {
  return detail::makeEmbreeRay(o, direction ? sample : sample - o, shadowRayTNear(o, direction),
                               shadowRayTFar(direction));
}
}  // namespace

// For directions t is in scene units: kTNear of o's largest coordinate, the scale of
// its offset (at least 1/32, as offsetRayOrigin's).
float shadowRayTNear(const glm::vec3& o, bool direction) {
  return direction ? kTNear * std::max({std::abs(o.x), std::abs(o.y), std::abs(o.z), 1.0f / 32.0f}) : kTNear;
}

bool shadowRayOccluded(const EmbreeScene& scene, const glm::vec3& o, const glm::vec3& s, bool direction) {
  return scene.occluded(o, direction ? s : s - o, shadowRayTNear(o, direction), shadowRayTFar(direction));
}

void SamplePositions::assign(std::span<const glm::vec3> positions, bool areDirections) {
  directions = areDirections;
  aos.assign(positions.begin(), positions.end());
  const std::size_t padded = (positions.size() + 15) / 16 * 16;
  x.resize(padded);
  y.resize(padded);
  z.resize(padded);
  for (std::size_t i = 0; i < padded; ++i) {
    const glm::vec3& p = positions[std::min(i, positions.size() - 1)];
    x[i] = p.x;
    y[i] = p.y;
    z[i] = p.z;
  }
}

int traceReceiver(const EmbreeScene& scene, const glm::vec3& wsPos, const glm::vec3& n,
                  std::span<const glm::vec3> samples, RayQuery query, std::span<std::uint64_t> mask,
                  ShadowRayCounts& counts) {
  SamplePositions sp;
  sp.assign(samples);
  return traceReceiver(scene, wsPos, n, sp, query, mask, counts);
}

int traceReceiver(const EmbreeScene& scene, const glm::vec3& wsPos, const glm::vec3& n, const SamplePositions& sp,
                  RayQuery query, std::span<std::uint64_t> mask, ShadowRayCounts& counts) {
  const std::span<const glm::vec3> samples = sp.aos;
  const int N = static_cast<int>(samples.size());
  PENUMBRA_CHECK(mask.size() * 64 >= samples.size(), "mask words ", mask.size(), " samples ", N);
  std::fill(mask.begin(), mask.end(), 0ull);
  const glm::vec3 o = offsetRayOrigin(wsPos, n);
  RTCScene rs = scene.handle();
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  int visible = 0;
  auto setBit = [&](int i) { mask[static_cast<std::size_t>(i) >> 6] |= 1ull << (i & 63); };
  // Directions are points at infinity: the horizon rule takes a = omega (p = 0), and
  // rays have no end (see the header).
  const bool dirs = sp.directions;
  const glm::vec3 horizonP = dirs ? glm::vec3(0.0f) : wsPos;
  // Samples behind the tangent plane are occluded without a ray (core/sampling.h).
  auto belowHorizon = [&](int i) {
    if (aboveHorizon(n, horizonP, samples[i])) return false;
    setBit(i);
    ++counts.belowHorizon;
    return true;
  };

  switch (query) {
    case RayQuery::Single: {
      for (int i = 0; i < N; ++i) {
        if (belowHorizon(i)) continue;
        RTCRay r = shadowRay(o, samples[i], dirs);
        rtcOccluded1(rs, &ctx, &r);
        ++counts.traced;
        if (r.tfar < 0.0f) setBit(i);
        else ++visible;
      }
      break;
    }
    case RayQuery::Packet16: {
      // Lane-invariant fields are written once per receiver; each packet refills
      // directions, tfar (Embree overwrites it on a hit) and validity from the SoA
      // sample arrays. The horizon test is core/sampling.h's, four lanes at a time,
      // so every query kind agrees.
      alignas(64) RTCRay16 r;
      alignas(64) int valid[16];
      for (int k = 0; k < 16; ++k) {
        r.org_x[k] = o.x;
        r.org_y[k] = o.y;
        r.org_z[k] = o.z;
        r.tnear[k] = shadowRayTNear(o, dirs);
        r.time[k] = 0.0f;
        r.mask[k] = 0xffffffffu;
        r.id[k] = static_cast<unsigned>(k);
        r.flags[k] = 0;
      }
      for (int base = 0; base < N; base += 16) {
        const int n16 = std::min(16, N - base);
        const std::uint32_t lanes = n16 == 16 ? 0xffffu : (1u << n16) - 1u;
        std::uint32_t aboveBits = 0;
#if defined(__SSE2__)
        // Directions: dir = sample (subtract 0) and tfar = inf.
        const __m128 ox = _mm_set1_ps(dirs ? 0.0f : o.x), oy = _mm_set1_ps(dirs ? 0.0f : o.y),
                     oz = _mm_set1_ps(dirs ? 0.0f : o.z);
        const __m128 tfar = _mm_set1_ps(shadowRayTFar(dirs)), zero = _mm_setzero_ps();
        for (int k = 0; k < 16; k += 4) {
          const __m128 sx = _mm_loadu_ps(&sp.x[base + k]), sy = _mm_loadu_ps(&sp.y[base + k]),
                       sz = _mm_loadu_ps(&sp.z[base + k]);
          _mm_store_ps(&r.dir_x[k], _mm_sub_ps(sx, ox));
          _mm_store_ps(&r.dir_y[k], _mm_sub_ps(sy, oy));
          _mm_store_ps(&r.dir_z[k], _mm_sub_ps(sz, oz));
          _mm_store_ps(&r.tfar[k], tfar);
          const __m128 ok = aboveHorizon4(n, horizonP, sx, sy, sz);
          _mm_store_ps(reinterpret_cast<float*>(&valid[k]), ok);
          aboveBits |= static_cast<std::uint32_t>(_mm_movemask_ps(ok)) << k;
        }
#else
        for (int k = 0; k < 16; ++k) {
          const float sx = sp.x[base + k], sy = sp.y[base + k], sz = sp.z[base + k];
          r.dir_x[k] = dirs ? sx : sx - o.x;
          r.dir_y[k] = dirs ? sy : sy - o.y;
          r.dir_z[k] = dirs ? sz : sz - o.z;
          r.tfar[k] = shadowRayTFar(dirs);
          const bool ok = aboveHorizon(n, horizonP, {sx, sy, sz});
          valid[k] = ok ? -1 : 0;
          aboveBits |= static_cast<std::uint32_t>(ok) << k;
        }
#endif
        aboveBits &= lanes;
        for (int k = n16; k < 16; ++k) valid[k] = 0;
        std::uint32_t occluded = lanes & ~aboveBits;  // below the horizon
        counts.belowHorizon += static_cast<std::uint64_t>(popcount16(occluded));
        if (aboveBits) {
          rtcOccluded16(valid, rs, &ctx, &r);
          counts.traced += static_cast<std::uint64_t>(popcount16(aboveBits));
          std::uint32_t hits = 0;
#if defined(__SSE2__)
          for (int k = 0; k < 16; k += 4)
            hits |= static_cast<std::uint32_t>(_mm_movemask_ps(_mm_cmplt_ps(_mm_load_ps(&r.tfar[k]), zero))) << k;
#else
          for (int k = 0; k < 16; ++k) hits |= static_cast<std::uint32_t>(r.tfar[k] < 0.0f) << k;
#endif
          hits &= aboveBits;
          occluded |= hits;
          visible += popcount16(aboveBits & ~hits);
        }
        mask[static_cast<std::size_t>(base) >> 6] |= static_cast<std::uint64_t>(occluded) << (base & 63);
      }
      break;
    }
    case RayQuery::Stream: {
      thread_local std::vector<RTCRay> rays;
      thread_local std::vector<int> index;
      rays.clear();
      index.clear();
      for (int i = 0; i < N; ++i) {
        if (belowHorizon(i)) continue;
        RTCRay r = shadowRay(o, samples[i], dirs);
        rays.push_back(r);
        index.push_back(i);
      }
      if (!rays.empty())
        rtcOccluded1M(rs, &ctx, rays.data(), static_cast<unsigned>(rays.size()), sizeof(RTCRay));
      counts.traced += rays.size();
      for (std::size_t k = 0; k < rays.size(); ++k) {
        if (rays[k].tfar < 0.0f) setBit(index[k]);
        else ++visible;
      }
      break;
    }
  }
  return visible;
}

}  // namespace penumbra
