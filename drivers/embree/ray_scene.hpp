// RayScene: triangle meshes and ray casting, the one interface to Embree 3.
//
// Used by the simulator (casting the sensor's beams into the forest) and by the global terrain
// (vertical rays against local terrain meshes). Only ray_scene.cpp includes Embree, so an upgrade
// to Embree 4 touches one file. Embree's own allocations are reported through its memory monitor
// and refused beyond `memory_limit_bytes`, so they count against sylva's memory budget; the
// allocation guard counts the heap allocations Embree makes on a steady-state thread apart
// (alloc_guard::LibraryScope around every Embree call that may allocate).
// Thread-safety: add/remove/commit from one thread; cast() from any number of threads after
// commit().
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>

#include "core/base/result.hpp"

namespace sylva {

struct Ray {
  float origin_m[3] = {0, 0, 0};
  float direction[3] = {0, 0, 1};  ///< need not be normalised; distances are in its units
  float near_m = 0.0f;
  float far_m = 1e30f;
};

struct RayHit {
  bool hit = false;
  float distance = 0.0f;           ///< along the ray, in units of |direction|
  std::uint32_t geometry_id = 0;   ///< as returned by add_mesh()
  std::uint32_t primitive_id = 0;  ///< triangle index within the mesh
  float normal[3] = {0, 0, 0};     ///< geometric normal, not normalised
  float u = 0.0f;                  ///< barycentric coordinates of the hit in its triangle:
  float v = 0.0f;                  ///< p = (1 - u - v) * v0 + u * v1 + v * v2
};

struct RaySceneOptions {
  std::int64_t memory_limit_bytes = 1LL << 30;
  int threads = 0;  ///< Embree build threads; 0 = Embree's default
};

class RayScene {
 public:
  static Result<std::unique_ptr<RayScene>> create(const RaySceneOptions& options = {});
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;
  struct Impl;  ///< Embree handles, defined in ray_scene.cpp only

  /// Adds a triangle mesh: xyz holds 3 floats per vertex, triangles 3 vertex indices each.
  Result<std::uint32_t> add_mesh(std::span<const float> xyz,
                                 std::span<const std::uint32_t> triangles);
  /// Moves the vertices of a mesh added earlier (same vertex count, same triangles): Embree's
  /// buffer is rewritten in place, so re-posing a mesh allocates nothing of sylva's.
  Status update_mesh_vertices(std::uint32_t geometry_id, std::span<const float> xyz);
  /// Removes a mesh added earlier.
  Status remove_mesh(std::uint32_t geometry_id);
  /// Builds the acceleration structure; needed after add/remove before cast().
  Status commit();
  /// Nearest hit along the ray.
  [[nodiscard]] RayHit cast(const Ray& ray) const;
  /// Bytes Embree currently holds.
  [[nodiscard]] std::int64_t memory_bytes() const {
    return memory_bytes_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::int64_t memory_high_water_bytes() const {
    return memory_high_water_bytes_.load(std::memory_order_relaxed);
  }

 private:
  RayScene() = default;
  std::unique_ptr<Impl> impl_;
  std::int64_t memory_limit_bytes_ = 0;
  // Relaxed: statistics and a soft limit, updated from Embree's build threads.
  std::atomic<std::int64_t> memory_bytes_{0};
  std::atomic<std::int64_t> memory_high_water_bytes_{0};
  friend bool embree_memory_monitor(void*, std::int64_t, bool);
};

}  // namespace sylva
