// GlobalTerrain (see global_terrain.hpp).
#include "rt/pipeline/global_terrain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/geometry/pose_math.hpp"

namespace sylva {
namespace {
constexpr std::uint32_t kNoVertex = 0xFFFFFFFFu;
constexpr float kMinWeight = 0.01f;  // a rim vertex still counts, a little
constexpr int kMaxLayers = 64;       // meshes one vertical ray may pierce
}  // namespace

Status GlobalTerrain::configure(const GlobalTerrainConfig& config,
                                std::int64_t embree_memory_limit_bytes) {
  config_ = config;
  memory_limit_bytes_ = embree_memory_limit_bytes;
  RaySceneOptions options;
  options.memory_limit_bytes = embree_memory_limit_bytes;
  auto scene = RayScene::create(options);
  if (!scene) return std::move(scene).error();
  scene_ = std::move(*scene);
  locals_.clear();
  local_of_geometry_.clear();
  grid_ = TerrainGrid{};
  grid_.resolution_m = config.grid_resolution_m;
  return {};
}

Status GlobalTerrain::add_mesh(Local& local, const PoseGraphView& poses) {
  const auto pose = poses.pose_at(local.stamp_ns);
  if (!pose) {
    return fail(ErrorCode::kNotFound,
                "global terrain: no pose for payload " + std::to_string(local.stamp_ns));
  }
  if (local.in_scene) {
    if (auto s = scene_->remove_mesh(local.geometry_id); !s) return s;
    local.in_scene = false;
  }
  const Eigen::Isometry3d map_from_local = to_isometry(gravity_aligned(*pose));
  const TerrainGrid& g = local.grid;
  const double half_extent =
      std::max(0.5 * std::min((g.nx - 1) * g.resolution_m, (g.ny - 1) * g.resolution_m), 1e-6);
  std::vector<float> xyz;
  std::vector<std::uint32_t> triangles;
  local.weights.clear();
  local.triangles.clear();
  std::vector<std::uint32_t> vertex_of_node(static_cast<std::size_t>(g.nx) * g.ny, kNoVertex);
  local.max_z = -std::numeric_limits<double>::infinity();
  local.min_x = local.min_y = std::numeric_limits<double>::infinity();
  local.max_x = local.max_y = -std::numeric_limits<double>::infinity();
  std::uint32_t next = 0;
  for (std::uint32_t iy = 0; iy < g.ny; ++iy) {
    for (std::uint32_t ix = 0; ix < g.nx; ++ix) {
      const float h = g.node(ix, iy);
      if (!std::isfinite(h)) continue;
      const double lx = g.origin_x_m + ix * g.resolution_m, ly = g.origin_y_m + iy * g.resolution_m;
      const Eigen::Vector3d m = map_from_local * Eigen::Vector3d(lx, ly, h);
      xyz.insert(xyz.end(),
                 {static_cast<float>(m.x()), static_cast<float>(m.y()), static_cast<float>(m.z())});
      // Eq. 2: the sensor sits at the local frame's origin.
      // A node the cloth only bridges (no ground points under it: occlusion, or the blind zone
      // under the sensor's own path) is trusted far less than a measured one, wherever it is.
      const double support = g.supported(ix, iy) ? 1.0 : config_.unsupported_node_weight;
      const double w = 1.0 - std::hypot(lx, ly) / half_extent;
      local.weights.push_back(
          std::max(static_cast<float>(std::max(w, static_cast<double>(kMinWeight)) * support),
                   std::numeric_limits<float>::min()));
      vertex_of_node[static_cast<std::size_t>(iy) * g.nx + ix] = next++;
      local.min_x = std::min(local.min_x, m.x());
      local.max_x = std::max(local.max_x, m.x());
      local.min_y = std::min(local.min_y, m.y());
      local.max_y = std::max(local.max_y, m.y());
      local.max_z = std::max(local.max_z, m.z());
    }
  }
  for (std::uint32_t iy = 0; iy + 1 < g.ny; ++iy) {
    for (std::uint32_t ix = 0; ix + 1 < g.nx; ++ix) {
      const auto at = [&](std::uint32_t x, std::uint32_t y) {
        return vertex_of_node[static_cast<std::size_t>(y) * g.nx + x];
      };
      const std::uint32_t a = at(ix, iy), b = at(ix + 1, iy), c = at(ix, iy + 1),
                          d = at(ix + 1, iy + 1);
      if (a == kNoVertex || b == kNoVertex || c == kNoVertex || d == kNoVertex) continue;
      triangles.insert(triangles.end(), {a, b, d, a, d, c});
    }
  }
  if (triangles.empty()) return {};  // nothing to blend (e.g. a payload without ground)
  auto id = scene_->add_mesh(xyz, triangles);
  if (!id) return std::move(id).error();
  local.geometry_id = *id;
  local.in_scene = true;
  local.triangles = std::move(triangles);  // hit.primitive_id -> its vertices' weights
  if (local_of_geometry_.size() <= *id) local_of_geometry_.resize(*id + 1, kNoVertex);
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
  TerrainGrid grown;
  grown.origin_x_m = ox;
  grown.origin_y_m = oy;
  grown.resolution_m = r;
  grown.nx = nx;
  grown.ny = ny;
  grown.height_m.assign(static_cast<std::size_t>(nx) * ny, std::numeric_limits<float>::quiet_NaN());
  // Keep what was cast before (both grids share the resolution and lie on the same lattice).
  if (!grid_.empty()) {
    const auto dx = static_cast<std::int64_t>(std::llround((grid_.origin_x_m - ox) / r));
    const auto dy = static_cast<std::int64_t>(std::llround((grid_.origin_y_m - oy) / r));
    for (std::uint32_t iy = 0; iy < grid_.ny; ++iy) {
      for (std::uint32_t ix = 0; ix < grid_.nx; ++ix) {
        const std::int64_t gx = ix + dx, gy = iy + dy;
        if (gx < 0 || gy < 0 || gx >= nx || gy >= ny) continue;
        grown.height_m[static_cast<std::size_t>(gy) * nx + static_cast<std::size_t>(gx)] =
            grid_.node(ix, iy);
      }
    }
  }
  grid_ = std::move(grown);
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
          const Local& l = locals_[local_index];
          const std::uint32_t* tri = &l.triangles[3 * static_cast<std::size_t>(hit.primitive_id)];
          const double w = (1.0 - hit.u - hit.v) * l.weights[tri[0]] + hit.u * l.weights[tri[1]] +
                           hit.v * l.weights[tri[2]];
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

Status GlobalTerrain::add_local(StampNs payload_stamp_ns, TerrainGrid local,
                                const PoseGraphView& poses) {
  if (local.empty()) return {};
  Local entry;
  entry.stamp_ns = payload_stamp_ns;
  entry.grid = std::move(local);
  locals_.push_back(std::move(entry));
  Local& added = locals_.back();
  if (auto s = add_mesh(added, poses); !s) {
    locals_.pop_back();
    return s;
  }
  if (!added.in_scene) return {};
  local_of_geometry_[added.geometry_id] = static_cast<std::uint32_t>(locals_.size() - 1);
  if (auto s = resize_grid(); !s) return s;
  return cast_region(added.min_x, added.min_y, added.max_x, added.max_y);
}

Status GlobalTerrain::rebuild(const PoseGraphView& poses) {
  top_z_m_ = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < locals_.size(); ++i) {
    if (auto s = add_mesh(locals_[i], poses); !s) return s;
    if (locals_[i].in_scene)
      local_of_geometry_[locals_[i].geometry_id] = static_cast<std::uint32_t>(i);
  }
  grid_ = TerrainGrid{};
  grid_.resolution_m = config_.grid_resolution_m;
  if (auto s = resize_grid(); !s) return s;
  if (grid_.empty()) return {};
  return cast_region(grid_.origin_x_m, grid_.origin_y_m,
                     grid_.origin_x_m + (grid_.nx - 1) * grid_.resolution_m,
                     grid_.origin_y_m + (grid_.ny - 1) * grid_.resolution_m);
}

}  // namespace sylva
