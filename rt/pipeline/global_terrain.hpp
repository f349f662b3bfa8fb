// GlobalTerrain: the map-frame terrain model blended from every payload's local CSF terrain
// (paper Sec. III-D, Eq. 2).
//
// Each local terrain is a height grid in its payload's gravity-aligned sensor frame, so it moves
// with the pose graph. To build the global model, every local grid becomes a triangle mesh in the
// map frame, each vertex weighted by Eq. 2, w(x) = 1 - |x - x_sensor| / (min(l, w) / 2) (clamped
// to a small positive floor so a cell seen only at a grid's rim still gets a height), and
// vertical rays on a regular map grid are cast against all meshes with Embree; each ray's height
// is the weighted mean of the heights where it pierces the meshes. Adding a payload recasts the
// cells under it; a new pose-graph version re-poses every mesh and recasts everything.
// Memory: configure() reserves the blended grid (max_cells), the kept local grids (heights and
// per-node weights for max_local_terrains grids of the cloth's size) and the scratch of one
// mesh, so that adding a payload and re-posing allocate nothing of sylva's within those
// capacities (beyond them the arrays grow: counted by the allocation guard, nothing is lost).
// Embree holds each mesh's vertices and indices and its BVH, under its memory monitor.
// Lives in the pipeline because it joins core's TerrainGrid with drivers' RayScene.
// Not thread-safe: owned by the payload worker.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/base/result.hpp"
#include "core/config.hpp"
#include "core/geometry/pose_math.hpp"
#include "core/mapping/pose_graph_view.hpp"
#include "core/terrain/terrain_grid.hpp"
#include "drivers/embree/ray_scene.hpp"

namespace sylva {

class GlobalTerrain {
 public:
  /// `max_local_nodes`: nodes of the largest local grid (the cloth's capacity); 0 = not known
  /// (nothing is reserved for the local grids then).
  Status configure(const GlobalTerrainConfig& config, std::int64_t embree_memory_limit_bytes,
                   std::size_t max_local_nodes = 0);

  /// Adds a payload's local terrain (grid in the payload's gravity-aligned sensor frame).
  Status add_local(StampNs payload_stamp_ns, const TerrainGrid& local, const PoseGraphView& poses);
  /// Re-poses every local terrain with a new pose-graph version and recasts the whole grid.
  Status rebuild(const PoseGraphView& poses);

  /// The blended map-frame terrain (NaN where no local terrain reaches).
  [[nodiscard]] const TerrainGrid& grid() const { return grid_; }
  [[nodiscard]] std::optional<double> height_at(double x_m, double y_m) const {
    return grid_.height_at(x_m, y_m);
  }
  [[nodiscard]] std::size_t local_count() const { return locals_.size(); }
  [[nodiscard]] std::uint64_t rays_cast() const { return rays_cast_; }
  /// The bytes configure() reserved (for the memory budget); Embree's are under its monitor.
  [[nodiscard]] std::uint64_t buffer_bytes() const noexcept;
  /// What Embree holds now and at most so far (its memory monitor: meshes and BVH); 0 before the
  /// first mesh.
  [[nodiscard]] std::int64_t embree_bytes() const noexcept;
  [[nodiscard]] std::int64_t embree_high_water_bytes() const noexcept;

 private:
  // A kept local terrain: its grid's geometry, its node heights and Eq. 2 weights in nodes_, and
  // its mesh's quads (two triangles each, Embree primitives 2q and 2q + 1) in quads_.
  struct Local {
    StampNs stamp_ns = 0;
    double origin_x_m = 0.0, origin_y_m = 0.0, resolution_m = 1.0;  // gravity-aligned frame
    std::uint32_t nx = 0, ny = 0;
    std::size_t first_node = 0;  // into heights_ and weights_, nx * ny of them
    std::size_t first_quad = 0;  // into quads_
    std::size_t quad_count = 0;
    std::uint32_t geometry_id = 0;
    bool in_scene = false;
    double min_x = 0, min_y = 0, max_x = 0, max_y = 0, max_z = 0;  // map-frame bounds
  };
  /// Fills vertices_ with the local's finite nodes in the map frame (and its bounds).
  Status pose_vertices(Local& local, const PoseGraphView& poses);
  Status add_mesh(Local& local, const PoseGraphView& poses);
  Status repose_mesh(Local& local, const PoseGraphView& poses);
  Status cast_region(double min_x, double min_y, double max_x, double max_y);
  Status resize_grid();

  GlobalTerrainConfig config_{};
  std::int64_t memory_limit_bytes_ = 0;
  std::unique_ptr<RayScene> scene_;
  std::vector<Local> locals_;
  std::vector<float> heights_;                 // every kept local's node heights
  std::vector<float> weights_;                 // their Eq. 2 weights, per node
  std::vector<std::uint32_t> quads_;           // node index (iy * nx + ix) of each quad's corner
  std::vector<float> vertices_;                // scratch: one mesh's vertices, xyz
  std::vector<std::uint32_t> vertex_of_node_;  // scratch: one grid's node -> vertex
  std::vector<std::uint32_t> triangles_;       // scratch: one mesh's triangles
  std::vector<std::uint32_t> local_of_geometry_;
  TerrainGrid grid_;
  bool recast_all_ = false;  // resize_grid() could not keep the old cells
  double top_z_m_ = 0.0;
  std::uint64_t rays_cast_ = 0;
};

}  // namespace sylva
