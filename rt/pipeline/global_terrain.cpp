// GlobalTerrain (see global_terrain.hpp).
#include "rt/pipeline/global_terrain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/base/buffer_bytes.hpp"
#include "core/geometry/pose_math.hpp"

namespace sylva {
namespace {
constexpr std::uint32_t kNoVertex = 0xFFFFFFFFu;
constexpr float kMinWeight = 0.01f;  // a rim vertex still counts, a little
constexpr int kMaxLayers = 64;       // meshes one vertical ray may pierce
}  // namespace

Status GlobalTerrain::configure(const GlobalTerrainConfig& config,
                                std::int64_t embree_memory_limit_bytes,
                                std::size_t max_local_nodes) {
  config_ = config;
  memory_limit_bytes_ = embree_memory_limit_bytes;
  RaySceneOptions options;
  options.memory_limit_bytes = embree_memory_limit_bytes;
  auto scene = RayScene::create(options);
  if (!scene) return std::move(scene).error();
  scene_ = std::move(*scene);
  locals_.clear();
  heights_.clear();
  weights_.clear();
  quads_.clear();
  local_of_geometry_.clear();
  grid_ = TerrainGrid{};
  grid_.resolution_m = config.grid_resolution_m;
  locals_.reserve(config.max_local_terrains);
  local_of_geometry_.reserve(config.max_local_terrains);
  grid_.height_m.reserve(config.max_cells);
  if (max_local_nodes > 0) {
    const std::size_t kept = max_local_nodes * config.max_local_terrains;
    heights_.reserve(kept);
    weights_.reserve(kept);
    quads_.reserve(kept);
    vertices_.reserve(3 * max_local_nodes);
    vertex_of_node_.reserve(max_local_nodes);
    triangles_.reserve(6 * max_local_nodes);
  }
  return {};
}

std::uint64_t GlobalTerrain::buffer_bytes() const noexcept {
  return sylva::buffer_bytes(grid_.height_m) + sylva::buffer_bytes(heights_) +
         sylva::buffer_bytes(weights_) + sylva::buffer_bytes(quads_) +
         sylva::buffer_bytes(vertices_) + sylva::buffer_bytes(vertex_of_node_) +
         sylva::buffer_bytes(triangles_) + sylva::buffer_bytes(locals_);
}

std::int64_t GlobalTerrain::embree_bytes() const noexcept {
  return scene_ ? scene_->memory_bytes() : 0;
}
std::int64_t GlobalTerrain::embree_high_water_bytes() const noexcept {
  return scene_ ? scene_->memory_high_water_bytes() : 0;
}

Status GlobalTerrain::pose_vertices(Local& local, const PoseGraphView& poses) {
  const auto pose = poses.pose_at(local.stamp_ns);
  if (!pose) {
    return fail(ErrorCode::kNotFound,
                "global terrain: no pose for payload " + std::to_string(local.stamp_ns));
  }
  const Eigen::Isometry3d map_from_local = to_isometry(gravity_aligned(*pose));
  vertices_.clear();
  local.max_z = -std::numeric_limits<double>::infinity();
  local.min_x = local.min_y = std::numeric_limits<double>::infinity();
  local.max_x = local.max_y = -std::numeric_limits<double>::infinity();
  const float* h = heights_.data() + local.first_node;
  for (std::uint32_t iy = 0; iy < local.ny; ++iy) {
    for (std::uint32_t ix = 0; ix < local.nx; ++ix) {
      const float z = h[static_cast<std::size_t>(iy) * local.nx + ix];
      if (!std::isfinite(z)) continue;
      const double lx = local.origin_x_m + ix * local.resolution_m;
      const double ly = local.origin_y_m + iy * local.resolution_m;
      const Eigen::Vector3d m = map_from_local * Eigen::Vector3d(lx, ly, z);
      vertices_.insert(vertices_.end(), {static_cast<float>(m.x()), static_cast<float>(m.y()),
                                         static_cast<float>(m.z())});
      local.min_x = std::min(local.min_x, m.x());
      local.max_x = std::max(local.max_x, m.x());
      local.min_y = std::min(local.min_y, m.y());
      local.max_y = std::max(local.max_y, m.y());
      local.max_z = std::max(local.max_z, m.z());
    }
  }
  return {};
}

Status GlobalTerrain::add_mesh(Local& local, const PoseGraphView& poses) {
  if (auto s = pose_vertices(local, poses); !s) return s;
  const std::size_t nodes = static_cast<std::size_t>(local.nx) * local.ny;
  const float* h = heights_.data() + local.first_node;
  vertex_of_node_.assign(nodes, kNoVertex);
  std::uint32_t next = 0;
  for (std::size_t n = 0; n < nodes; ++n) {
    if (std::isfinite(h[n])) vertex_of_node_[n] = next++;
  }
  triangles_.clear();
  local.first_quad = quads_.size();
  local.quad_count = 0;
  for (std::uint32_t iy = 0; iy + 1 < local.ny; ++iy) {
    for (std::uint32_t ix = 0; ix + 1 < local.nx; ++ix) {
      const std::size_t n = static_cast<std::size_t>(iy) * local.nx + ix;
      const std::uint32_t a = vertex_of_node_[n], b = vertex_of_node_[n + 1],
                          c = vertex_of_node_[n + local.nx], d = vertex_of_node_[n + local.nx + 1];
      if (a == kNoVertex || b == kNoVertex || c == kNoVertex || d == kNoVertex) continue;
      triangles_.insert(triangles_.end(), {a, b, d, a, d, c});
      quads_.push_back(static_cast<std::uint32_t>(n));
      ++local.quad_count;
    }
  }
  if (triangles_.empty()) return {};  // nothing to blend (e.g. a payload without ground)
  auto id = scene_->add_mesh(vertices_, triangles_);
  if (!id) {
    quads_.resize(local.first_quad);
    return std::move(id).error();
  }
  local.geometry_id = *id;
  local.in_scene = true;
  if (local_of_geometry_.size() <= *id) local_of_geometry_.resize(*id + 1, kNoVertex);
  top_z_m_ = std::max(top_z_m_, local.max_z);
  return {};
}

Status GlobalTerrain::repose_mesh(Local& local, const PoseGraphView& poses) {
  if (!local.in_scene) return pose_vertices(local, poses);
  if (auto s = pose_vertices(local, poses); !s) return s;
  if (auto s = scene_->update_mesh_vertices(local.geometry_id, vertices_); !s) return s;
  top_z_m_ = std::max(top_z_m_, local.max_z);
  return {};
}

Status GlobalTerrain::resize_grid() {
  double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
  double max_x = -min_x, max_y = -min_x;
  for (const Local& l : locals_) {
    if (!l.in_scene) continue;
    min_x = std::min(min_x, l.min_x);
    min_y = std::min(min_y, l.min_y);
    max_x = std::max(max_x, l.max_x);
    max_y = std::max(max_y, l.max_y);
  }
  if (!std::isfinite(min_x)) return {};
  const double r = config_.grid_resolution_m;
  const double ox = std::floor(min_x / r) * r, oy = std::floor(min_y / r) * r;
  const auto nx = static_cast<std::uint32_t>(std::floor((max_x - ox) / r)) + 1;
  const auto ny = static_cast<std::uint32_t>(std::floor((max_y - oy) / r)) + 1;
  if (static_cast<std::uint64_t>(nx) * ny > config_.max_cells) {
    return fail(ErrorCode::kCapacity, "global terrain: " + std::to_string(nx) + " x " +
                                          std::to_string(ny) + " cells exceed max_cells " +
                                          std::to_string(config_.max_cells));
  }
  if (!grid_.empty() && ox == grid_.origin_x_m && oy == grid_.origin_y_m && nx == grid_.nx &&
      ny == grid_.ny) {
    return {};
  }
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  // Keep what was cast before: both grids share the resolution and lie on the same lattice, and
  // the grid only grows (its bounds are those of every mesh in the scene), so each old node
  // moves to an index at least its own: moved in place from the last node down.
  const auto dx = static_cast<std::int64_t>(std::llround((grid_.origin_x_m - ox) / r));
  const auto dy = static_cast<std::int64_t>(std::llround((grid_.origin_y_m - oy) / r));
  const bool contained =
      !grid_.empty() && dx >= 0 && dy >= 0 && dx + grid_.nx <= nx && dy + grid_.ny <= ny;
  std::vector<float>& h = grid_.height_m;
  if (!contained) {
    // Only after rounding at the rim can the old grid stick out of the new one: cast anew.
    recast_all_ = !grid_.empty();
    h.assign(static_cast<std::size_t>(nx) * ny, kNaN);
  } else {
    const std::uint32_t old_nx = grid_.nx, old_ny = grid_.ny;
    h.resize(static_cast<std::size_t>(nx) * ny, kNaN);
    for (std::uint32_t iy = old_ny; iy-- > 0;) {
      for (std::uint32_t ix = old_nx; ix-- > 0;) {
        const std::size_t to =
            static_cast<std::size_t>(iy + dy) * nx + static_cast<std::size_t>(ix + dx);
        h[to] = h[static_cast<std::size_t>(iy) * old_nx + ix];
      }
    }
    for (std::uint32_t iy = 0; iy < ny; ++iy) {
      const bool old_row = iy >= dy && iy < dy + old_ny;
      for (std::uint32_t ix = 0; ix < nx; ++ix) {
        if (!old_row || ix < dx || ix >= dx + old_nx)
          h[static_cast<std::size_t>(iy) * nx + ix] = kNaN;
      }
    }
  }
  grid_.origin_x_m = ox;
  grid_.origin_y_m = oy;
  grid_.resolution_m = r;
  grid_.nx = nx;
  grid_.ny = ny;
  return {};
}

Status GlobalTerrain::cast_region(double min_x, double min_y, double max_x, double max_y) {
  if (grid_.empty()) return {};
  if (auto s = scene_->commit(); !s) return s;
  const double r = grid_.resolution_m;
  const auto clamp_index = [](double v, std::uint32_t n) {
    return static_cast<std::uint32_t>(std::clamp(v, 0.0, static_cast<double>(n - 1)));
  };
  const std::uint32_t x0 = clamp_index(std::floor((min_x - grid_.origin_x_m) / r), grid_.nx);
  const std::uint32_t x1 = clamp_index(std::ceil((max_x - grid_.origin_x_m) / r), grid_.nx);
  const std::uint32_t y0 = clamp_index(std::floor((min_y - grid_.origin_y_m) / r), grid_.ny);
  const std::uint32_t y1 = clamp_index(std::ceil((max_y - grid_.origin_y_m) / r), grid_.ny);
  const float top = static_cast<float>(top_z_m_ + 10.0);
  for (std::uint32_t iy = y0; iy <= y1; ++iy) {
    for (std::uint32_t ix = x0; ix <= x1; ++ix) {
      Ray ray;
      ray.origin_m[0] = static_cast<float>(grid_.origin_x_m + ix * r);
      ray.origin_m[1] = static_cast<float>(grid_.origin_y_m + iy * r);
      ray.origin_m[2] = top;
      ray.direction[0] = 0.0f;
      ray.direction[1] = 0.0f;
      ray.direction[2] = -1.0f;
      double weighted = 0.0, weight_sum = 0.0;
      for (int layer = 0; layer < kMaxLayers; ++layer) {
        const RayHit hit = scene_->cast(ray);
        ++rays_cast_;
        if (!hit.hit) break;
        const std::uint32_t local_index = local_of_geometry_[hit.geometry_id];
        if (local_index < locals_.size()) {
          // Quad q's triangles are (a, b, d) and (a, d, c), a its corner node (see add_mesh).
          const Local& l = locals_[local_index];
          const std::size_t a = quads_[l.first_quad + hit.primitive_id / 2], b = a + 1,
                            c = a + l.nx, d = c + 1;
          const float* wn = weights_.data() + l.first_node;
          const bool first = hit.primitive_id % 2 == 0;
          const double w =
              (1.0 - hit.u - hit.v) * wn[a] + hit.u * wn[first ? b : d] + hit.v * wn[first ? d : c];
          weighted += w * (static_cast<double>(top) - hit.distance);
          weight_sum += w;
        }
        ray.near_m = hit.distance + 1e-3f;  // continue below this mesh
      }
      grid_.height_m[static_cast<std::size_t>(iy) * grid_.nx + ix] =
          weight_sum > 0.0 ? static_cast<float>(weighted / weight_sum)
                           : std::numeric_limits<float>::quiet_NaN();
    }
  }
  return {};
}

Status GlobalTerrain::add_local(StampNs payload_stamp_ns, const TerrainGrid& local,
                                const PoseGraphView& poses) {
  if (local.empty()) return {};
  const std::size_t nodes = static_cast<std::size_t>(local.nx) * local.ny;
  Local entry;
  entry.stamp_ns = payload_stamp_ns;
  entry.origin_x_m = local.origin_x_m;
  entry.origin_y_m = local.origin_y_m;
  entry.resolution_m = local.resolution_m;
  entry.nx = local.nx;
  entry.ny = local.ny;
  entry.first_node = heights_.size();
  heights_.insert(heights_.end(), local.height_m.begin(), local.height_m.begin() + nodes);
  // Eq. 2 weights: the sensor sits at the local frame's origin. A node the cloth only bridges
  // (no ground points under it: occlusion, or the blind zone under the sensor's own path) is
  // trusted far less than a measured one, wherever it is.
  const double half_extent = std::max(
      0.5 * std::min((local.nx - 1) * local.resolution_m, (local.ny - 1) * local.resolution_m),
      1e-6);
  for (std::uint32_t iy = 0; iy < local.ny; ++iy) {
    for (std::uint32_t ix = 0; ix < local.nx; ++ix) {
      const double lx = local.origin_x_m + ix * local.resolution_m;
      const double ly = local.origin_y_m + iy * local.resolution_m;
      const double support = local.supported(ix, iy) ? 1.0 : config_.unsupported_node_weight;
      const double w = 1.0 - std::hypot(lx, ly) / half_extent;
      weights_.push_back(
          std::max(static_cast<float>(std::max(w, static_cast<double>(kMinWeight)) * support),
                   std::numeric_limits<float>::min()));
    }
  }
  locals_.push_back(entry);
  Local& added = locals_.back();
  const auto forget = [&] {
    heights_.resize(added.first_node);
    weights_.resize(added.first_node);
    locals_.pop_back();
  };
  if (auto s = add_mesh(added, poses); !s) {
    forget();
    return s;
  }
  if (!added.in_scene) return {};
  local_of_geometry_[added.geometry_id] = static_cast<std::uint32_t>(locals_.size() - 1);
  recast_all_ = false;
  if (auto s = resize_grid(); !s) return s;
  if (recast_all_) {
    return cast_region(grid_.origin_x_m, grid_.origin_y_m,
                       grid_.origin_x_m + (grid_.nx - 1) * grid_.resolution_m,
                       grid_.origin_y_m + (grid_.ny - 1) * grid_.resolution_m);
  }
  return cast_region(added.min_x, added.min_y, added.max_x, added.max_y);
}

Status GlobalTerrain::rebuild(const PoseGraphView& poses) {
  top_z_m_ = -std::numeric_limits<double>::infinity();
  for (Local& l : locals_) {
    if (auto s = repose_mesh(l, poses); !s) return s;
  }
  grid_.nx = grid_.ny = 0;  // recast from scratch; the storage stays
  grid_.height_m.clear();
  if (auto s = resize_grid(); !s) return s;
  if (grid_.empty()) return {};
  return cast_region(grid_.origin_x_m, grid_.origin_y_m,
                     grid_.origin_x_m + (grid_.nx - 1) * grid_.resolution_m,
                     grid_.origin_y_m + (grid_.ny - 1) * grid_.resolution_m);
}

}  // namespace sylva
