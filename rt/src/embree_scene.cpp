#include "penumbra/rt/embree_scene.h"

#include <embree3/rtcore.h>

#include <cstring>
#include <limits>

#include "embree_ray.h"
#include "penumbra/core/error.h"

namespace penumbra {

namespace {
void embreeError(void*, RTCError code, const char* str) {
  PENUMBRA_CHECK(false, "Embree error ", static_cast<int>(code), ": ", str ? str : "");
}
}  // namespace

struct EmbreeScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  RTCGeometry geom = nullptr;
  std::size_t numVerts = 0, numTris = 0;

  Impl() {
    device = rtcNewDevice(nullptr);
    PENUMBRA_CHECK(device != nullptr, "rtcNewDevice failed, error ", static_cast<int>(rtcGetDeviceError(nullptr)));
    rtcSetDeviceErrorFunction(device, embreeError, nullptr);
  }
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

EmbreeScene::EmbreeScene() : impl_(std::make_unique<Impl>()) {}
EmbreeScene::~EmbreeScene() = default;

void EmbreeScene::build(const WorldGeometry& world) {
  Impl& im = *impl_;
  const std::size_t nv = world.wsPositions.size(), nt = world.triangles.size();
  refitted_ = im.scene && im.numVerts == nv && im.numTris == nt;
  if (!refitted_) {
    if (im.scene) rtcReleaseScene(im.scene);
    im.scene = rtcNewScene(im.device);
    rtcSetSceneBuildQuality(im.scene, RTC_BUILD_QUALITY_HIGH);
    rtcSetSceneFlags(im.scene, RTC_SCENE_FLAG_ROBUST);
    im.geom = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    // Embree reads vertex buffers with 16-byte loads: pad by one float.
    rtcSetNewGeometryBuffer(im.geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, sizeof(float) * 3, nv + 1);
    rtcSetNewGeometryBuffer(im.geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, sizeof(unsigned) * 3, nt);
    rtcSetGeometryBuildQuality(im.geom, RTC_BUILD_QUALITY_REFIT);
    im.numVerts = nv;
    im.numTris = nt;
  }
  auto* v = static_cast<float*>(rtcGetGeometryBufferData(im.geom, RTC_BUFFER_TYPE_VERTEX, 0));
  if (nv > 0) std::memcpy(v, world.wsPositions.data(), nv * sizeof(glm::vec3));  // (an empty world's data() may be null)
  v[nv * 3] = v[nv * 3 + 1] = v[nv * 3 + 2] = 0.0f;
  if (!refitted_) {
    auto* idx = static_cast<unsigned*>(rtcGetGeometryBufferData(im.geom, RTC_BUFFER_TYPE_INDEX, 0));
    if (nt > 0) std::memcpy(idx, world.triangles.data(), nt * sizeof(glm::uvec3));
    rtcCommitGeometry(im.geom);
    rtcAttachGeometryByID(im.scene, im.geom, 0);
    rtcReleaseGeometry(im.geom);
  } else {
    rtcUpdateGeometryBuffer(im.geom, RTC_BUFFER_TYPE_VERTEX, 0);
    rtcCommitGeometry(im.geom);
  }
  rtcCommitScene(im.scene);
}

RTCSceneTy* EmbreeScene::handle() const { return impl_->scene; }

bool EmbreeScene::occluded(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay ray = detail::makeEmbreeRay(origin, dir, tnear, tfar);
  rtcOccluded1(impl_->scene, &ctx, &ray);
  return ray.tfar < 0.0f;  // Embree sets tfar to -inf on a hit
}

unsigned EmbreeScene::intersect(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar,
                                float& tHit) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray = detail::makeEmbreeRay(origin, dir, tnear, tfar);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return kNoHit;
  tHit = rh.ray.tfar;
  return rh.hit.primID;
}

}  // namespace penumbra
