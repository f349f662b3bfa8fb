// Truth measurements and their CSV files (see truth.hpp).
#include "drivers/sim/truth.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>

namespace sylva::sim {
namespace {
constexpr double kPi = 3.14159265358979323846;

std::vector<Eigen::Vector2d> ring_polygon(const Tree& tree, std::uint32_t ring) {
  std::vector<Eigen::Vector2d> poly;
  poly.reserve(tree.sectors);
  for (std::uint32_t k = 0; k < tree.sectors; ++k) {
    const double a = 2.0 * kPi * k / tree.sectors;
    const double r = tree.ring_radius_m[ring * tree.sectors + k];
    poly.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return poly;
}

/// Area centroid of the ring polygon, in the plot frame.
Eigen::Vector3d ring_centroid(const Tree& tree, std::uint32_t ring) {
  const auto poly = ring_polygon(tree, ring);
  double area = 0.0;
  Eigen::Vector2d c(0, 0);
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const auto& p = poly[i];
    const auto& q = poly[(i + 1) % poly.size()];
    const double cross = p.x() * q.y() - q.x() * p.y();
    area += cross;
    c += (p + q) * cross;
  }
  c /= 3.0 * area;
  return tree.ring_centre[ring] + c.x() * tree.ring_u[ring] + c.y() * tree.ring_v[ring];
}

Status open_for_writing(std::ofstream& out, const std::string& path) {
  out.open(path, std::ios::binary | std::ios::trunc);
  if (!out) return fail(ErrorCode::kIo, path + ": cannot open for writing");
  out.precision(9);
  return {};
}
}  // namespace

double ring_diameter_m(const Tree& tree, std::uint32_t ring) {
  return convex_hull_perimeter_m(ring_polygon(tree, ring)) / kPi;
}

std::vector<TreeTruth> tree_truth(const World& world) {
  std::vector<TreeTruth> out;
  out.reserve(world.trees.size());
  for (const Tree& t : world.trees) {
    out.push_back({t.id, t.species, t.x_m, t.y_m, t.z_ground_m, ring_diameter_m(t, t.dbh_ring),
                   t.height_m, t.lean_deg, t.crown_base_m});
  }
  return out;
}

std::vector<StemCurvePoint> stem_curve(const World& world, double step_m) {
  std::vector<StemCurvePoint> out;
  for (const Tree& t : world.trees) {
    for (std::uint32_t i = 0; i < t.ring_t_m.size(); ++i) {
      const double h = t.ring_t_m[i];
      const double k = std::round(h / step_m);
      if (k < 1.0 || std::abs(h - k * step_m) > 1e-6) continue;
      const Eigen::Vector3d c = ring_centroid(t, i);
      out.push_back({t.id, k * step_m, c.x(), c.y(), ring_diameter_m(t, i)});
    }
  }
  return out;
}

Status write_truth(const World& world, const std::string& dir, double dtm_cell_m) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return fail(ErrorCode::kIo, dir + ": cannot create the directory: " + ec.message());
  {
    std::ofstream out;
    const std::string path = dir + "/trees.csv";
    if (auto st = open_for_writing(out, path); !st) return st;
    out << "tree_id,species,x_m,y_m,z_ground_m,dbh_m,height_m,lean_deg,crown_base_m\n";
    for (const auto& t : tree_truth(world)) {
      out << t.tree_id << ',' << t.species << ',' << t.x_m << ',' << t.y_m << ',' << t.z_ground_m
          << ',' << t.dbh_m << ',' << t.height_m << ',' << t.lean_deg << ',' << t.crown_base_m
          << '\n';
    }
    if (!out) return fail(ErrorCode::kIo, path + ": write failed");
  }
  {
    std::ofstream out;
    const std::string path = dir + "/stem_curve.csv";
    if (auto st = open_for_writing(out, path); !st) return st;
    out << "tree_id,h_m,x_m,y_m,diameter_m\n";
    for (const auto& p : stem_curve(world)) {
      out << p.tree_id << ',' << p.h_m << ',' << p.x_m << ',' << p.y_m << ',' << p.diameter_m
          << '\n';
    }
    if (!out) return fail(ErrorCode::kIo, path + ": write failed");
  }
  {
    std::ofstream out;
    const std::string path = dir + "/saplings.csv";
    if (auto st = open_for_writing(out, path); !st) return st;
    out << "x_m,y_m,z_ground_m,dbh_m,height_m\n";
    for (const Sapling& s : world.saplings) {
      out << s.x_m << ',' << s.y_m << ',' << s.z_ground_m << ',' << s.dbh_m << ',' << s.height_m
          << '\n';
    }
    if (!out) return fail(ErrorCode::kIo, path + ": write failed");
  }
  {
    std::ofstream out;
    const std::string path = dir + "/dtm.csv";
    if (auto st = open_for_writing(out, path); !st) return st;
    out << "x_m,y_m,z_m\n";
    const auto nx = static_cast<int>(std::floor(world.scenario.plot.size_x_m / dtm_cell_m + 1e-9));
    const auto ny = static_cast<int>(std::floor(world.scenario.plot.size_y_m / dtm_cell_m + 1e-9));
    for (int i = 0; i <= nx; ++i) {
      for (int j = 0; j <= ny; ++j) {
        const double x = i * dtm_cell_m;
        const double y = j * dtm_cell_m;
        out << x << ',' << y << ',' << world.terrain.height_m(x, y) << '\n';
      }
    }
    if (!out) return fail(ErrorCode::kIo, path + ": write failed");
  }
  return {};
}

}  // namespace sylva::sim
