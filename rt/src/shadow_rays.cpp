#include "penumbra/rt/shadow_rays.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "penumbra/scenes/error.h"

namespace penumbra {

namespace {
constexpr float kTFar = 1.0f - 1e-4f;
}

glm::vec3 offsetRayOrigin(const glm::vec3& p, const glm::vec3& n) {
  // Constants from Waechter & Binder (2019): 256 ulps, and an absolute 1/65536
  // within 1/32 of the origin where ulps become too small.
  constexpr float kOrigin = 1.0f / 32.0f, kFloatScale = 1.0f / 65536.0f, kIntScale = 256.0f;
  glm::vec3 out;
  for (int a = 0; a < 3; ++a) {
    const auto offI = static_cast<std::int32_t>(kIntScale * n[a]);
    const std::int32_t bits = std::bit_cast<std::int32_t>(p[a]) + (p[a] < 0.0f ? -offI : offI);
    const float pi = std::bit_cast<float>(bits);
    out[a] = std::abs(p[a]) < kOrigin ? p[a] + kFloatScale * n[a] : pi;
  }
  return out;
}

int traceReceiver(const EmbreeScene& scene, const glm::vec3& wsPos, const glm::vec3& n,
                  std::span<const glm::vec3> samples, RayQuery query, std::span<std::uint64_t> mask,
                  ShadowRayCounts& counts) {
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
  auto above = [&](int i) { return glm::dot(n, samples[i] - wsPos) > 0.0f; };

  switch (query) {
    case RayQuery::Single: {
      for (int i = 0; i < N; ++i) {
        if (!above(i)) {
          setBit(i);
          ++counts.belowHorizon;
          continue;
        }
        const glm::vec3 d = samples[i] - o;
        RTCRay r{};
        r.org_x = o.x;
        r.org_y = o.y;
        r.org_z = o.z;
        r.dir_x = d.x;
        r.dir_y = d.y;
        r.dir_z = d.z;
        r.tnear = 0.0f;
        r.tfar = kTFar;
        r.mask = 0xffffffffu;
        rtcOccluded1(rs, &ctx, &r);
        ++counts.traced;
        if (r.tfar < 0.0f) setBit(i);
        else ++visible;
      }
      break;
    }
    case RayQuery::Packet16: {
      alignas(64) RTCRay16 r;
      alignas(64) int valid[16];
      for (int base = 0; base < N; base += 16) {
        const int n16 = std::min(16, N - base);
        int live = 0;
        for (int k = 0; k < 16; ++k) {
          const int i = base + k;
          valid[k] = 0;
          if (k >= n16) continue;
          if (!above(i)) {
            setBit(i);
            ++counts.belowHorizon;
            continue;
          }
          const glm::vec3 d = samples[i] - o;
          r.org_x[k] = o.x;
          r.org_y[k] = o.y;
          r.org_z[k] = o.z;
          r.dir_x[k] = d.x;
          r.dir_y[k] = d.y;
          r.dir_z[k] = d.z;
          r.tnear[k] = 0.0f;
          r.tfar[k] = kTFar;
          r.time[k] = 0.0f;
          r.mask[k] = 0xffffffffu;
          r.id[k] = static_cast<unsigned>(k);
          r.flags[k] = 0;
          valid[k] = -1;
          ++live;
        }
        if (!live) continue;
        rtcOccluded16(valid, rs, &ctx, &r);
        counts.traced += static_cast<std::uint64_t>(live);
        for (int k = 0; k < n16; ++k) {
          if (!valid[k]) continue;
          if (r.tfar[k] < 0.0f) setBit(base + k);
          else ++visible;
        }
      }
      break;
    }
    case RayQuery::Stream: {
      thread_local std::vector<RTCRay> rays;
      thread_local std::vector<int> index;
      rays.clear();
      index.clear();
      for (int i = 0; i < N; ++i) {
        if (!above(i)) {
          setBit(i);
          ++counts.belowHorizon;
          continue;
        }
        const glm::vec3 d = samples[i] - o;
        RTCRay r{};
        r.org_x = o.x;
        r.org_y = o.y;
        r.org_z = o.z;
        r.dir_x = d.x;
        r.dir_y = d.y;
        r.dir_z = d.z;
        r.tnear = 0.0f;
        r.tfar = kTFar;
        r.mask = 0xffffffffu;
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
