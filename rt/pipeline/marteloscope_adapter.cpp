// Mission state -> Marteloscope, and the exports folder (see marteloscope_adapter.hpp).
#include "rt/pipeline/marteloscope_adapter.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "core/stem/canopy_hull.hpp"
#include "drivers/export/exporters.hpp"
#include "drivers/export/gdal_export.hpp"

namespace sylva {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kStemRingVertices = 16;
constexpr std::size_t kMaxHullPoints = 4000;  // the 3-D hull is O(n * faces): subsample beyond

double cross(const Point3d& o, const Point3d& a, const Point3d& b) {
  return (a.x_m - o.x_m) * (b.y_m - o.y_m) - (a.y_m - o.y_m) * (b.x_m - o.x_m);
}

/// Andrew's monotone chain: the XY convex hull of `p`, counter-clockwise, not closed, into
/// `hull`. Sorts `p` in place; `hull`'s capacity is reused (the exports call it once per tree,
/// on canopies of up to millions of points: no copy of them).
void hull_2d_into(std::vector<Point3d>& p, std::vector<Point3d>& hull) {
  std::sort(p.begin(), p.end(), [](const Point3d& a, const Point3d& b) {
    return a.x_m < b.x_m || (a.x_m == b.x_m && a.y_m < b.y_m);
  });
  if (p.size() < 3) {
    hull.assign(p.begin(), p.end());
    return;
  }
  hull.resize(p.size() + 1);  // the chain never holds more than n + 1 points
  std::vector<Point3d>& h = hull;
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
}

std::vector<Point3d> hull_2d(std::vector<Point3d> p) {
  std::vector<Point3d> hull;
  hull_2d_into(p, hull);
  return hull;
}

/// The frustum stack of a stem curve: a ring per row, side quads, bottom and top caps.
exports::MeshPart stem_mesh(std::uint32_t tree_id, std::span<const exports::StemCurvePoint> curve) {
  exports::MeshPart mesh;
  mesh.tree_id = tree_id;
  if (curve.size() < 2) return mesh;
  for (const exports::StemCurvePoint& c : curve) {
    const double r = c.diameter_m / 2.0;
    for (int k = 0; k < kStemRingVertices; ++k) {
      const double a = 2.0 * std::numbers::pi * k / kStemRingVertices;
      mesh.vertices.push_back({c.x_m + r * std::cos(a), c.y_m + r * std::sin(a), c.z_m});
    }
  }
  const auto n = static_cast<std::uint32_t>(kStemRingVertices);
  for (std::uint32_t ring = 0; ring + 1 < curve.size(); ++ring) {
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::uint32_t a = ring * n + k, b = ring * n + (k + 1) % n;
      mesh.faces.push_back({a, b, b + n});
      mesh.faces.push_back({a, b + n, a + n});
    }
  }
  const auto bottom = static_cast<std::uint32_t>(mesh.vertices.size());
  mesh.vertices.push_back({curve.front().x_m, curve.front().y_m, curve.front().z_m});
  const auto top = static_cast<std::uint32_t>(mesh.vertices.size());
  mesh.vertices.push_back({curve.back().x_m, curve.back().y_m, curve.back().z_m});
  const std::uint32_t last = static_cast<std::uint32_t>(curve.size() - 1) * n;
  for (std::uint32_t k = 0; k < n; ++k) {
    mesh.faces.push_back({bottom, (k + 1) % n, k});
    mesh.faces.push_back({top, last + k, last + (k + 1) % n});
  }
  return mesh;
}

/// The trajectory and the trees' XY hull, grown by `buffer_m` (Minkowski sum with a 16-gon).
std::vector<Point3d> plot_outline(const exports::Marteloscope& m, double buffer_m) {
  std::vector<Point3d> seeds;
  for (const Point3d& p : m.trajectory) seeds.push_back(p);
  for (const exports::ExportTree& t : m.trees) seeds.push_back({t.x_m, t.y_m, 0.0});
  std::vector<Point3d> hull = hull_2d(seeds);
  if (buffer_m <= 0.0) return hull;
  std::vector<Point3d> grown;
  for (const Point3d& p : hull) {
    for (int k = 0; k < 16; ++k) {
      const double a = 2.0 * std::numbers::pi * k / 16;
      grown.push_back({p.x_m + buffer_m * std::cos(a), p.y_m + buffer_m * std::sin(a), 0.0});
    }
  }
  return hull_2d(grown);
}

}  // namespace

MissionState mission_state(Mission& mission, const Point3d& output_offset_m) {
  MissionState s;
  s.trees = const_cast<TreeManager*>(&mission.trees());  // coverage() is the only non-const call
  s.results = &mission.results();
  s.terrain = &mission.terrain().grid();
  s.poses = &mission.poses();
  s.output_offset_m = output_offset_m;
  return s;
}

std::optional<exports::ExportTree> export_tree(const MissionState& state, const TreeRecord& t,
                                               const SylvaConfig& config,
                                               const Coverage* coverage) {
  if (!t.alive) return std::nullopt;
  const TerrainGrid& grid = *state.terrain;
  const TreeResult* r = t.id < state.results->size() ? &(*state.results)[t.id] : nullptr;
  const bool ok = r != nullptr && r->reconstructed;
  if (!listed_in_tree_list(t, r, config.method.reconstruction, state.trees->payload_count())) {
    return std::nullopt;
  }
  exports::ExportTree e;
  e.id = t.id;
  e.reconstructed = ok;
  e.n_clusters = t.cluster_count;
  if (ok) {
    const TreeTraits& tr = r->traits;
    e.x_m = tr.x_m;
    e.y_m = tr.y_m;
    e.z_m = tr.terrain_z_m;
    e.dbh_m = tr.has_dbh ? tr.dbh_m : kNaN;
    e.height_m = tr.tree_height_m;
    e.stem_height_m = tr.stem_height_m;
    e.lean_deg = tr.lean_deg;
    e.stem_volume_m3 = tr.stem_volume_m3;
    e.crown_area_m2 = tr.canopy.projected_area_m2;
    e.crown_volume_m3 = tr.canopy.hull_volume_m3;
    e.coverage_deg = r->coverage_deg;
    e.quality = tr.fitted_fraction;
    for (const StemCurveRow& row : r->curve) {
      e.curve.push_back({row.h_m, row.x_m, row.y_m, tr.terrain_z_m + row.h_m, row.diameter_m});
    }
  } else {
    e.x_m = t.position_map.x_m;
    e.y_m = t.position_map.y_m;
    e.z_m = grid.height_at(e.x_m, e.y_m).value_or(kNaN);
    e.dbh_m = e.height_m = e.stem_height_m = e.lean_deg = kNaN;
    e.stem_volume_m3 = e.crown_area_m2 = e.crown_volume_m3 = e.quality = kNaN;
    const double angle_rad = coverage != nullptr
                                 ? coverage->angle_rad
                                 : state.trees->coverage(t.id, *state.poses).angle_rad;
    e.coverage_deg = angle_rad * 180.0 / std::numbers::pi;
  }
  return e;
}

exports::Marteloscope build_marteloscope(const MissionState& state, const SylvaConfig& config,
                                         const ExportOptions& options) {
  exports::Marteloscope m;
  m.crs = config.drivers.output.crs;
  m.origin_m = state.output_offset_m;
  const TerrainGrid& grid = *state.terrain;
  m.terrain = {grid.origin_x_m, grid.origin_y_m, grid.resolution_m,
               grid.nx,         grid.ny,         grid.height_m};
  for (const StampedPose& k : state.poses->keyframes())
    m.trajectory.push_back(k.pose.translation_m);

  TreeManager& tm = *state.trees;
  std::uint32_t max_cluster_points = 0;
  std::size_t alive_points = 0;
  for (const TreeRecord& t : tm.trees()) {
    if (!t.alive) continue;
    tm.for_each_cluster(t.id, [&](std::uint32_t, StampNs, std::uint32_t count) {
      max_cluster_points = std::max(max_cluster_points, count);
      alive_points += count;
    });
  }
  if (options.clouds) {
    // At most every alive tree's points: reserved once, the cloud does not pass through the
    // doubling growth that held up to 1.5 times its final size (31 M points: 0.5 GB) in copies.
    m.points.reserve(alive_points);
    m.point_tree_ids.reserve(alive_points);
  }
  FixedVector<Point3d> scratch(std::max<std::uint32_t>(max_cluster_points, 1));
  ConvexHull3 hull3(kMaxHullPoints);
  const double canopy_min_height_m = config.method.reconstruction.canopy_min_height_m;

  // Reused from tree to tree (their capacity is the largest canopy's): a fresh vector and a
  // copy per tree left the allocator holding ~0.4 GB after the mixed plot's 130 trees.
  std::vector<Point3d> canopy, outline, sample;
  for (const TreeRecord& t : tm.trees()) {
    if (!t.alive) continue;
    std::optional<exports::ExportTree> listed = export_tree(state, t, config);
    if (!listed) continue;
    exports::ExportTree& e = *listed;
    const bool ok = e.reconstructed;
    // The tree's points: the cloud, and its canopy for the crown geometry.
    canopy.clear();
    tm.for_each_cluster(t.id, [&](std::uint32_t cluster, StampNs, std::uint32_t) {
      if (!tm.cluster_points_map(cluster, *state.poses, scratch)) return;
      for (const Point3d& p : scratch) {
        if (options.clouds) {
          m.points.push_back(
              {static_cast<float>(p.x_m), static_cast<float>(p.y_m), static_cast<float>(p.z_m)});
          m.point_tree_ids.push_back(t.id);
        }
        if (std::isfinite(e.z_m) && p.z_m > e.z_m + canopy_min_height_m) canopy.push_back(p);
      }
    });
    // The 3-D hull's sample first: the 2-D hull below sorts the canopy.
    sample.clear();
    if (canopy.size() >= 4) {
      const std::size_t stride = canopy.size() / kMaxHullPoints + 1;
      for (std::size_t i = 0; i < canopy.size(); i += stride) sample.push_back(canopy[i]);
    }
    if (canopy.size() >= 3) {
      double z_sum = 0.0;
      for (const Point3d& p : canopy) z_sum += p.z_m;
      hull_2d_into(canopy, outline);
      e.crown_outline.assign(outline.begin(), outline.end());
      for (Point3d& p : e.crown_outline) p.z_m = z_sum / static_cast<double>(canopy.size());
    }
    if (!sample.empty()) {
      if (hull3.compute(sample) && !hull3.degenerate()) {
        exports::MeshPart crown;
        crown.tree_id = t.id;
        std::vector<std::uint32_t> remap(hull3.points().size(), exports::MeshPart::kNoTree);
        for (const HullFace& f : hull3.faces()) {
          std::array<std::uint32_t, 3> face{};
          const std::uint32_t idx[3] = {f.a, f.b, f.c};
          for (int k = 0; k < 3; ++k) {
            if (remap[idx[k]] == exports::MeshPart::kNoTree) {
              remap[idx[k]] = static_cast<std::uint32_t>(crown.vertices.size());
              crown.vertices.push_back(hull3.points()[idx[k]]);
            }
            face[static_cast<std::size_t>(k)] = remap[idx[k]];
          }
          crown.faces.push_back(face);
        }
        m.crown_meshes.push_back(std::move(crown));
      }
    }
    if (ok && e.curve.size() >= 2) m.stem_meshes.push_back(stem_mesh(t.id, e.curve));
    m.trees.push_back(std::move(*listed));
  }
  m.plot_outline = plot_outline(m, config.drivers.output.plot_buffer_m);
  return m;
}

Status write_exports(const exports::Marteloscope& m, const std::string& directory,
                     std::vector<std::string>* written) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec)
    return fail(ErrorCode::kIo, directory + ": cannot create the output folder: " + ec.message());
  const auto note = [&](const char* name) {
    if (written != nullptr) written->push_back(name);
  };
  const std::string d = directory + "/";
  struct Step {
    const char* name;
    Status (*write)(const std::string&, const exports::Marteloscope&);
  };
  static const Step steps[] = {
      {"trees.csv", exports::write_trees_csv},
      {"stem_curve.csv", exports::write_stem_curve_csv},
      {"terrain.csv", exports::write_terrain_csv},
      {"trajectory.csv", exports::write_trajectory_csv},
      {"marteloscope.gpkg", exports::write_geopackage},
      {"stems.ply",
       [](const std::string& p, const exports::Marteloscope& mm) {
         return exports::write_mesh_ply(p, mm.stem_meshes, mm.origin_m);
       }},
      {"crowns.ply",
       [](const std::string& p, const exports::Marteloscope& mm) {
         return exports::write_mesh_ply(p, mm.crown_meshes, mm.origin_m);
       }},
      {"terrain.ply",
       [](const std::string& p, const exports::Marteloscope& mm) {
         const exports::MeshPart mesh = exports::terrain_mesh(mm.terrain);
         return exports::write_mesh_ply(p, std::span(&mesh, 1), mm.origin_m);
       }},
  };
  for (const Step& s : steps) {
    if (auto st = s.write(d + s.name, m); !st) return st;
    note(s.name);
  }
  if (!m.terrain.height_m.empty()) {
    if (auto st = exports::write_dtm_geotiff(d + "dtm.tif", m); !st) return st;
    note("dtm.tif");
  }
  if (!m.points.empty()) {
    if (auto st = exports::write_trees_las(d + "trees.las", m); !st) return st;
    note("trees.las");
  }
  return {};
}

}  // namespace sylva
