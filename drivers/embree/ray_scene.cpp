// The only file that includes Embree (3.13 as Debian 12 ships it). See ray_scene.hpp.
#include "drivers/embree/ray_scene.hpp"

#include <embree3/rtcore.h>

#include <cstring>
#include <limits>
#include <mutex>
#include <string>
#include <vector>

#include "core/base/alloc_guard.hpp"

namespace sylva {

struct RayScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  // Embree reports errors through a callback; the last one is kept for the next Status.
  std::mutex error_mutex;
  std::string last_error;
  std::vector<bool> attached;              // by geometry id
  std::vector<std::size_t> vertex_counts;  // by geometry id
};

namespace {
// Mesh slots reserved at creation (one per local terrain of a mission, one per stem in the
// simulator's world) so that adding a mesh does not grow sylva's own bookkeeping.
constexpr std::size_t kReservedMeshes = 4096;

void embree_error(void* user, RTCError code, const char* message) {
  auto* impl = static_cast<RayScene::Impl*>(user);
  std::lock_guard lock(impl->error_mutex);
  impl->last_error =
      "Embree error " + std::to_string(static_cast<int>(code)) + ": " + (message ? message : "");
}

std::string take_error(RayScene::Impl& impl) {
  std::lock_guard lock(impl.error_mutex);
  std::string e =
      impl.last_error.empty() ? std::string("Embree failed without a message") : impl.last_error;
  impl.last_error.clear();
  return e;
}
}  // namespace

bool embree_memory_monitor(void* user, std::int64_t bytes, bool post) {
  auto* self = static_cast<RayScene*>(user);
  const std::int64_t now = self->memory_bytes_.fetch_add(bytes, std::memory_order_relaxed) + bytes;
  if (bytes > 0 && !post && now > self->memory_limit_bytes_) {
    self->memory_bytes_.fetch_sub(bytes, std::memory_order_relaxed);
    return false;  // refuse: Embree reports RTC_ERROR_OUT_OF_MEMORY
  }
  std::int64_t high = self->memory_high_water_bytes_.load(std::memory_order_relaxed);
  while (now > high && !self->memory_high_water_bytes_.compare_exchange_weak(high, now)) {
  }
  return true;
}

namespace {
bool monitor_trampoline(void* user, ssize_t bytes, bool post) {
  return embree_memory_monitor(user, static_cast<std::int64_t>(bytes), post);
}
}  // namespace

Result<std::unique_ptr<RayScene>> RayScene::create(const RaySceneOptions& options) {
  std::unique_ptr<RayScene> self(new RayScene());
  self->impl_ = std::make_unique<Impl>();
  self->impl_->attached.reserve(kReservedMeshes);
  self->impl_->vertex_counts.reserve(kReservedMeshes);
  self->memory_limit_bytes_ = options.memory_limit_bytes;
  const std::string config =
      options.threads > 0 ? "threads=" + std::to_string(options.threads) : "";
  self->impl_->device = rtcNewDevice(config.c_str());
  if (self->impl_->device == nullptr) {
    return fail(ErrorCode::kInternal,
                "Embree: rtcNewDevice failed (error " +
                    std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
  }
  rtcSetDeviceErrorFunction(self->impl_->device, embree_error, self->impl_.get());
  rtcSetDeviceMemoryMonitorFunction(self->impl_->device, monitor_trampoline, self.get());
  self->impl_->scene = rtcNewScene(self->impl_->device);
  if (self->impl_->scene == nullptr) return fail(ErrorCode::kInternal, take_error(*self->impl_));
  rtcSetSceneBuildQuality(self->impl_->scene, RTC_BUILD_QUALITY_MEDIUM);
  return self;
}

RayScene::~RayScene() {
  if (!impl_) return;
  if (impl_->scene != nullptr) rtcReleaseScene(impl_->scene);
  if (impl_->device != nullptr) rtcReleaseDevice(impl_->device);
}

Result<std::uint32_t> RayScene::add_mesh(std::span<const float> xyz,
                                         std::span<const std::uint32_t> triangles) {
  if (xyz.size() % 3 != 0 || triangles.size() % 3 != 0) {
    return fail(ErrorCode::kInvalidArgument,
                "RayScene::add_mesh: vertex and index counts must be multiples of 3");
  }
  const std::size_t vertex_count = xyz.size() / 3;
  for (std::uint32_t index : triangles) {
    if (index >= vertex_count) {
      return fail(ErrorCode::kInvalidArgument, "RayScene::add_mesh: triangle index " +
                                                   std::to_string(index) + " >= vertex count " +
                                                   std::to_string(vertex_count));
    }
  }
  unsigned id = RTC_INVALID_GEOMETRY_ID;
  {
    alloc_guard::LibraryScope embree;
    RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    if (geometry == nullptr) return fail(ErrorCode::kCapacity, take_error(*impl_));
    // Embree reads vertex buffers with 16-byte loads: one spare float at the end.
    auto* vertices = static_cast<float*>(
        rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                3 * sizeof(float), vertex_count + 1));
    auto* indices = static_cast<std::uint32_t*>(
        rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                3 * sizeof(std::uint32_t), triangles.size() / 3));
    if (vertices == nullptr || indices == nullptr) {
      rtcReleaseGeometry(geometry);
      return fail(ErrorCode::kCapacity, take_error(*impl_));
    }
    std::memcpy(vertices, xyz.data(), xyz.size_bytes());
    std::memcpy(indices, triangles.data(), triangles.size_bytes());
    rtcCommitGeometry(geometry);
    id = rtcAttachGeometry(impl_->scene, geometry);
    rtcReleaseGeometry(geometry);
  }
  if (id == RTC_INVALID_GEOMETRY_ID) return fail(ErrorCode::kCapacity, take_error(*impl_));
  if (impl_->attached.size() <= id) {  // grows past the reserve only beyond kReservedMeshes
    impl_->attached.resize(id + 1, false);
    impl_->vertex_counts.resize(id + 1, 0);
  }
  impl_->attached[id] = true;
  impl_->vertex_counts[id] = vertex_count;
  return static_cast<std::uint32_t>(id);
}

Status RayScene::update_mesh_vertices(std::uint32_t geometry_id, std::span<const float> xyz) {
  if (geometry_id >= impl_->attached.size() || !impl_->attached[geometry_id]) {
    return fail(ErrorCode::kNotFound,
                "RayScene::update_mesh_vertices: no mesh " + std::to_string(geometry_id));
  }
  if (xyz.size() != 3 * impl_->vertex_counts[geometry_id]) {
    return fail(ErrorCode::kInvalidArgument,
                "RayScene::update_mesh_vertices: mesh " + std::to_string(geometry_id) + " has " +
                    std::to_string(impl_->vertex_counts[geometry_id]) + " vertices, given " +
                    std::to_string(xyz.size() / 3));
  }
  alloc_guard::LibraryScope embree;
  RTCGeometry geometry = rtcGetGeometry(impl_->scene, geometry_id);
  auto* vertices =
      static_cast<float*>(rtcGetGeometryBufferData(geometry, RTC_BUFFER_TYPE_VERTEX, 0));
  if (vertices == nullptr) return fail(ErrorCode::kInternal, take_error(*impl_));
  std::memcpy(vertices, xyz.data(), xyz.size_bytes());
  rtcUpdateGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0);
  rtcCommitGeometry(geometry);
  return {};
}

Status RayScene::remove_mesh(std::uint32_t geometry_id) {
  if (geometry_id >= impl_->attached.size() || !impl_->attached[geometry_id]) {
    return fail(ErrorCode::kNotFound,
                "RayScene::remove_mesh: no mesh " + std::to_string(geometry_id));
  }
  alloc_guard::LibraryScope embree;
  rtcDetachGeometry(impl_->scene, geometry_id);
  impl_->attached[geometry_id] = false;
  return {};
}

Status RayScene::commit() {
  alloc_guard::LibraryScope embree;  // the BVH build
  rtcCommitScene(impl_->scene);
  if (rtcGetDeviceError(impl_->device) != RTC_ERROR_NONE)
    return fail(ErrorCode::kCapacity, take_error(*impl_));
  return {};
}

RayHit RayScene::cast(const Ray& ray) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit query{};
  query.ray.org_x = ray.origin_m[0];
  query.ray.org_y = ray.origin_m[1];
  query.ray.org_z = ray.origin_m[2];
  query.ray.dir_x = ray.direction[0];
  query.ray.dir_y = ray.direction[1];
  query.ray.dir_z = ray.direction[2];
  query.ray.tnear = ray.near_m;
  query.ray.tfar = ray.far_m;
  query.ray.mask = std::numeric_limits<unsigned>::max();
  query.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  query.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &query);
  RayHit hit;
  if (query.hit.geomID == RTC_INVALID_GEOMETRY_ID) return hit;
  hit.hit = true;
  hit.distance = query.ray.tfar;
  hit.geometry_id = query.hit.geomID;
  hit.primitive_id = query.hit.primID;
  hit.normal[0] = query.hit.Ng_x;
  hit.normal[1] = query.hit.Ng_y;
  hit.normal[2] = query.hit.Ng_z;
  hit.u = query.hit.u;
  hit.v = query.hit.v;
  return hit;
}

}  // namespace sylva
