// Building the simulated forest (see world.hpp): terrain function and mesh, tree placement and
// dimensions, stem, branch and understorey meshes, and the Embree scene with its labels.
#include "drivers/sim/world.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "drivers/sim/random.hpp"

namespace sylva::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
constexpr double kBreastHeightM = 1.3;

// Streams of derive_seed(): one per kind of random choice, so adding shrubs never moves a tree.
enum Stream : std::uint64_t {
  kStreamTerrain = 1,
  kStreamPlacement,
  kStreamTree,
  kStreamShrub,
  kStreamSapling,
  kStreamSeedling,
  kStreamLog,
  kStreamStone,
};

/// A triangle mesh being assembled.
struct Mesh {
  std::vector<float> xyz;
  std::vector<std::uint32_t> tri;
  std::uint32_t vertex(const Eigen::Vector3d& p) {
    const auto index = static_cast<std::uint32_t>(xyz.size() / 3);
    xyz.push_back(static_cast<float>(p.x()));
    xyz.push_back(static_cast<float>(p.y()));
    xyz.push_back(static_cast<float>(p.z()));
    return index;
  }
  void triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    tri.push_back(a);
    tri.push_back(b);
    tri.push_back(c);
  }
  /// Joins two rings of `n` vertices starting at a and b into a band of quads.
  void band(std::uint32_t a, std::uint32_t b, std::uint32_t n) {
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::uint32_t k1 = (k + 1) % n;
      triangle(a + k, a + k1, b + k1);
      triangle(a + k, b + k1, b + k);
    }
  }
};

/// Two unit vectors perpendicular to `t` (and to each other), continuous for near-vertical t.
void frame_of(const Eigen::Vector3d& t, Eigen::Vector3d& u, Eigen::Vector3d& v) {
  const Eigen::Vector3d ref =
      std::abs(t.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  u = (ref - ref.dot(t) * t).normalized();
  v = t.cross(u);
}

/// A tapered tube along a polyline with `sides` vertices per ring, closed at the far end.
void add_tube(Mesh& mesh, const std::vector<Eigen::Vector3d>& axis,
              const std::vector<double>& radius_m, std::uint32_t sides) {
  std::uint32_t previous = 0;
  for (std::size_t i = 0; i < axis.size(); ++i) {
    const Eigen::Vector3d t =
        (i + 1 < axis.size() ? axis[i + 1] - axis[i] : axis[i] - axis[i - 1]).normalized();
    Eigen::Vector3d u;
    Eigen::Vector3d v;
    frame_of(t, u, v);
    const std::uint32_t first = static_cast<std::uint32_t>(mesh.xyz.size() / 3);
    for (std::uint32_t k = 0; k < sides; ++k) {
      const double a = kTwoPi * k / sides;
      mesh.vertex(axis[i] + radius_m[i] * (std::cos(a) * u + std::sin(a) * v));
    }
    if (i > 0) mesh.band(previous, first, sides);
    previous = first;
  }
  const std::uint32_t tip = mesh.vertex(axis.back());
  for (std::uint32_t k = 0; k < sides; ++k)
    mesh.triangle(previous + k, previous + (k + 1) % sides, tip);
}

/// add_branch's radius loses this share from its start to its tip (linearly).
constexpr double kBranchTaper = 0.8;
/// A sapling's stem starts this far below the terrain (no gap where the terrain mesh is coarse).
constexpr double kSaplingFootDepthM = 0.1;

/// A straight or bent (droop) tube from `start` in `direction`, `segments` pieces; the radius
/// tapers by kBranchTaper.
void add_branch(Mesh& mesh, const Eigen::Vector3d& start, const Eigen::Vector3d& direction,
                double length_m, double radius_m, double droop_m, std::uint32_t segments,
                std::uint32_t sides) {
  std::vector<Eigen::Vector3d> axis;
  std::vector<double> radius;
  for (std::uint32_t s = 0; s <= segments; ++s) {
    const double f = static_cast<double>(s) / segments;
    axis.push_back(start + f * length_m * direction - Eigen::Vector3d(0, 0, droop_m * f * f));
    radius.push_back(std::max(0.002, radius_m * (1.0 - kBranchTaper * f)));
  }
  add_tube(mesh, axis, radius, sides);
}

Eigen::Vector3d spherical(double azimuth_rad, double elevation_rad) {
  return {std::cos(elevation_rad) * std::cos(azimuth_rad),
          std::cos(elevation_rad) * std::sin(azimuth_rad), std::sin(elevation_rad)};
}

double smooth(double t) { return t * t * (3.0 - 2.0 * t); }

/// Weibull shape k for a coefficient of variation cv (bisection on Gamma ratios).
double weibull_shape(double cv) {
  double lo = 0.2;
  double hi = 60.0;
  for (int i = 0; i < 100; ++i) {
    const double k = 0.5 * (lo + hi);
    const double g1 = std::tgamma(1.0 + 1.0 / k);
    const double c = std::sqrt(std::tgamma(1.0 + 2.0 / k) / (g1 * g1) - 1.0);
    if (c > cv) {
      lo = k;
    } else {
      hi = k;
    }
  }
  return 0.5 * (lo + hi);
}

double dbh_pdf(const SpeciesSpec& sp, double d) {
  if (d <= 0.0) return 0.0;
  if (sp.dbh_distribution == DbhDistribution::kLogNormal) {
    const double s2 = std::log(1.0 + sp.dbh_sd_m * sp.dbh_sd_m / (sp.dbh_mean_m * sp.dbh_mean_m));
    const double mu = std::log(sp.dbh_mean_m) - 0.5 * s2;
    const double z = std::log(d) - mu;
    return std::exp(-z * z / (2.0 * s2)) / (d * std::sqrt(kTwoPi * s2));
  }
  const double k = weibull_shape(sp.dbh_sd_m / sp.dbh_mean_m);
  const double lambda = sp.dbh_mean_m / std::tgamma(1.0 + 1.0 / k);
  const double x = d / lambda;
  return k / lambda * std::pow(x, k - 1.0) * std::exp(-std::pow(x, k));
}

double sample_dbh(const SpeciesSpec& sp, Rng& rng) {
  for (;;) {
    double d = 0.0;
    if (sp.dbh_distribution == DbhDistribution::kLogNormal) {
      const double s2 = std::log(1.0 + sp.dbh_sd_m * sp.dbh_sd_m / (sp.dbh_mean_m * sp.dbh_mean_m));
      const double mu = std::log(sp.dbh_mean_m) - 0.5 * s2;
      d = std::exp(mu + std::sqrt(s2) * rng.normal());
    } else {
      const double k = weibull_shape(sp.dbh_sd_m / sp.dbh_mean_m);
      const double lambda = sp.dbh_mean_m / std::tgamma(1.0 + 1.0 / k);
      double u = rng.uniform();
      while (u <= 0.0) u = rng.uniform();
      d = lambda * std::pow(-std::log(u), 1.0 / k);
    }
    if (d >= sp.dbh_min_m && d <= sp.dbh_max_m) return d;
  }
}

/// Random placement with a minimum spacing (dart throwing on a grid of cells).
Result<std::vector<Eigen::Vector2d>> place_trees(const PlotSpec& plot, Rng& rng) {
  std::vector<Eigen::Vector2d> points;
  points.reserve(plot.tree_count);
  const double cell = plot.min_spacing_m;
  const auto nx = static_cast<int>(std::ceil(plot.size_x_m / cell));
  const auto ny = static_cast<int>(std::ceil(plot.size_y_m / cell));
  std::vector<std::vector<std::uint32_t>> grid(static_cast<std::size_t>(nx) *
                                               static_cast<std::size_t>(ny));
  const std::uint64_t max_attempts = 20000ULL * (plot.tree_count + 1);
  std::uint64_t attempts = 0;
  while (points.size() < plot.tree_count) {
    if (++attempts > max_attempts) {
      return fail(ErrorCode::kConfig,
                  "plot.tree_count: placed only " + std::to_string(points.size()) + " of " +
                      std::to_string(plot.tree_count) + " trees at min_spacing_m " +
                      std::to_string(plot.min_spacing_m) + "; lower the count or the spacing");
    }
    const Eigen::Vector2d p(rng.uniform(0.0, plot.size_x_m), rng.uniform(0.0, plot.size_y_m));
    const int cx = std::min(nx - 1, static_cast<int>(p.x() / cell));
    const int cy = std::min(ny - 1, static_cast<int>(p.y() / cell));
    bool free = true;
    for (int gx = std::max(0, cx - 1); free && gx <= std::min(nx - 1, cx + 1); ++gx) {
      for (int gy = std::max(0, cy - 1); free && gy <= std::min(ny - 1, cy + 1); ++gy) {
        for (std::uint32_t other : grid[static_cast<std::size_t>(gx * ny + gy)]) {
          if ((points[other] - p).norm() < plot.min_spacing_m) {
            free = false;
            break;
          }
        }
      }
    }
    if (!free) continue;
    grid[static_cast<std::size_t>(cx * ny + cy)].push_back(
        static_cast<std::uint32_t>(points.size()));
    points.push_back(p);
  }
  return points;
}

/// Builds tree `tree` (fields already set: id, species, position, dbh target, height) and its
/// stem and branch meshes.
void grow_tree(Tree& tree, const SpeciesSpec& sp, const Terrain& terrain, Rng& rng, Mesh& stem,
               Mesh& branches) {
  const bool conifer = sp.archetype == Archetype::kConifer;
  const double h = tree.height_m;
  // Axis: lean (straight tilt) plus sweep (a bow peaking at mid-height).
  tree.lean_deg = rng.uniform(0.0, sp.lean_max_deg);
  const double lean_dir = rng.uniform(0.0, kTwoPi);
  const double sweep_m = rng.uniform(0.0, sp.sweep_max_m);
  const double sweep_dir = rng.uniform(0.0, kTwoPi);
  const double tan_lean = std::tan(tree.lean_deg * kPi / 180.0);
  const Eigen::Vector3d base(tree.x_m, tree.y_m, tree.z_ground_m);
  const Eigen::Vector3d lean_vec(tan_lean * std::cos(lean_dir), tan_lean * std::sin(lean_dir), 1.0);
  const Eigen::Vector3d sweep_vec(std::cos(sweep_dir), std::sin(sweep_dir), 0.0);
  auto axis_at = [&](double t) {
    const double tc = std::clamp(t, 0.0, h);
    return Eigen::Vector3d(base + t * lean_vec + sweep_m * std::sin(kPi * tc / h) * sweep_vec);
  };
  auto tangent_at = [&](double t) {
    const double tc = std::clamp(t, 0.0, h);
    return Eigen::Vector3d(lean_vec + sweep_m * kPi / h * std::cos(kPi * tc / h) * sweep_vec)
        .normalized();
  };
  // Cross-section shape: ellipse, low harmonics (irregularity), buttress lobes, bark furrows.
  const double ellipticity = rng.uniform(1.0, sp.ellipticity_max);
  const double ellipse_dir = rng.uniform(0.0, kPi);
  const double irregular = conifer ? 0.01 : 0.025;
  const double h3_phase = rng.uniform(0.0, kTwoPi);
  const double h4_phase = rng.uniform(0.0, kTwoPi);
  const int lobes = conifer ? 0 : 4 + static_cast<int>(rng.below(3));
  const double lobe_phase = rng.uniform(0.0, kTwoPi);
  const int furrows = 14 + static_cast<int>(rng.below(8));
  double furrow_phase[3];
  for (double& phase : furrow_phase) phase = rng.uniform(0.0, kTwoPi);
  const double taper_power = conifer ? 1.0 : 0.75;
  auto radius_at = [&](double t, double theta) {
    const double tc = std::max(t, 0.0);
    const double rel = std::max(0.0, (h - tc) / (h - kBreastHeightM));
    const double taper = std::pow(rel, taper_power);
    const double c = std::cos(theta - ellipse_dir);
    const double s = std::sin(theta - ellipse_dir);
    // Unit-area ellipse with axis ratio `ellipticity`.
    const double a = std::sqrt(ellipticity);
    const double b = 1.0 / a;
    const double ellipse = 1.0 / std::sqrt(c * c / (a * a) + s * s / (b * b));
    const double shape = 1.0 + irregular * (std::cos(3.0 * theta + h3_phase) +
                                            0.6 * std::cos(4.0 * theta + h4_phase + 0.1 * tc));
    const double lobe =
        lobes == 0 ? 1.0
                   : 0.4 + 0.6 * std::pow(0.5 + 0.5 * std::cos(lobes * theta + lobe_phase), 2.0);
    const double flare = 1.0 + sp.buttress_factor * 2.0 * std::exp(-tc / 0.45) * lobe;
    double bark = 0.0;
    for (int k = 0; k < 3; ++k) {
      bark += std::sin((furrows + 7 * k) * theta + furrow_phase[k] + 0.7 * k * tc) / 3.0;
    }
    return std::pair<double, double>{taper * ellipse * shape * flare, sp.bark_roughness_m * bark};
  };
  // Breast height reference: the highest ground around the stem foot (the uphill side).
  const double foot_r = 0.6 * tree.dbh_target_m * (1.0 + sp.buttress_factor);
  double uphill = tree.z_ground_m;
  for (int k = 0; k < 24; ++k) {
    const double a = kTwoPi * k / 24;
    uphill = std::max(
        uphill, terrain.height_m(tree.x_m + foot_r * std::cos(a), tree.y_m + foot_r * std::sin(a)));
  }
  tree.z_uphill_m = uphill;
  const double t_dbh = uphill + kBreastHeightM - tree.z_ground_m;
  // Ring heights: below ground (so the stem enters a sloping terrain), dense near breast height,
  // sparser higher up; every multiple of 0.5 m is a ring (stem curve) and so is t_dbh.
  std::vector<double> ts;
  for (int i = -5; i <= 30; ++i) ts.push_back(0.1 * i);
  for (int i = 13; 0.25 * i < std::min(8.0, h); ++i) ts.push_back(0.25 * i);
  for (int i = 17; 0.5 * i < h - 0.25; ++i) ts.push_back(0.5 * i);
  ts.push_back(t_dbh);
  std::sort(ts.begin(), ts.end());
  ts.erase(
      std::unique(ts.begin(), ts.end(), [](double p, double q) { return std::abs(p - q) < 1e-6; }),
      ts.end());
  ts.erase(std::remove_if(ts.begin(), ts.end(), [&](double t) { return t >= h - 0.2; }), ts.end());
  tree.sectors = 64;
  const std::uint32_t n = tree.sectors;
  // The radius of the mesh at (t, theta) for a given scale of the relative profile; bark ridges
  // fade out where the stem gets thin.
  auto ring_radius = [&](double t, double theta, double scale) {
    const auto [rel, bark] = radius_at(t, theta);
    return std::max(0.004, scale * rel + bark * std::min(1.0, rel * 2.0));
  };
  // Scale so that the tape at breast height reads the sampled DBH exactly. Bark stays in absolute
  // millimetres, so the scale is found by a fixed-point iteration (converges in a few steps).
  double radius_scale = 0.5 * tree.dbh_target_m;
  std::vector<Eigen::Vector2d> section(n);
  for (int iter = 0; iter < 12; ++iter) {
    for (std::uint32_t k = 0; k < n; ++k) {
      const double theta = kTwoPi * k / n;
      const double r = ring_radius(t_dbh, theta, radius_scale);
      section[k] = Eigen::Vector2d(r * std::cos(theta), r * std::sin(theta));
    }
    radius_scale *= kPi * tree.dbh_target_m / convex_hull_perimeter_m(section);
  }
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const double t = ts[i];
    if (std::abs(t - t_dbh) < 1e-6) tree.dbh_ring = static_cast<std::uint32_t>(i);
    const Eigen::Vector3d c = axis_at(t);
    Eigen::Vector3d u;
    Eigen::Vector3d v;
    frame_of(tangent_at(t), u, v);
    tree.ring_t_m.push_back(t);
    tree.ring_centre.push_back(c);
    tree.ring_u.push_back(u);
    tree.ring_v.push_back(v);
    const std::uint32_t first = static_cast<std::uint32_t>(stem.xyz.size() / 3);
    for (std::uint32_t k = 0; k < n; ++k) {
      const double theta = kTwoPi * k / n;
      const double r = ring_radius(t, theta, radius_scale);
      tree.ring_radius_m.push_back(r);
      stem.vertex(c + r * (std::cos(theta) * u + std::sin(theta) * v));
    }
    if (i > 0) stem.band(first - n, first, n);
  }
  const std::uint32_t top = stem.vertex(axis_at(h));
  const std::uint32_t last = static_cast<std::uint32_t>(stem.xyz.size() / 3) - 1 - n;
  for (std::uint32_t k = 0; k < n; ++k) stem.triangle(last + k, last + (k + 1) % n, top);

  auto stem_radius = [&](double t) { return radius_scale * radius_at(t, 0.0).first; };
  // Crown: conifers in whorls with branch length shrinking to the top, dead stubs below; broad-
  // leaves with longer, rising branches low on the stem and twigs on them; forks.
  tree.crown_base_m = std::clamp(sp.crown_base_fraction * h * rng.uniform(0.9, 1.1), 1.5, h - 0.5);
  const double crown_radius_m = conifer ? 0.8 + 0.1 * h : 1.0 + 0.2 * h;
  for (double t = tree.crown_base_m; t < h - 0.3; t += sp.whorl_spacing_m * rng.uniform(0.8, 1.2)) {
    const double rel = (h - t) / (h - tree.crown_base_m);
    const double offset = rng.uniform(0.0, kTwoPi);
    for (std::uint32_t b = 0; b < sp.branches_per_whorl; ++b) {
      const double az = offset + kTwoPi * (b + rng.uniform(-0.2, 0.2)) / sp.branches_per_whorl;
      const double len = crown_radius_m * (conifer ? rel : std::sqrt(rel)) * rng.uniform(0.7, 1.1);
      if (len < 0.1) continue;
      const double elev = conifer ? rng.uniform(-0.25, 0.15) : rng.uniform(0.5, 1.0);
      const Eigen::Vector3d dir = spherical(az, elev);
      const double r_b = std::max(0.003, sp.branch_radius_m * std::pow(len / crown_radius_m, 0.7));
      const Eigen::Vector3d start = axis_at(t) + 0.5 * stem_radius(t) * dir;
      add_branch(branches, start, dir, len, r_b, conifer ? 0.25 * len : 0.05 * len, 3, 5);
      if (!conifer) {
        for (int twig = 0; twig < 2; ++twig) {
          const Eigen::Vector3d tdir =
              spherical(az + rng.uniform(-0.8, 0.8), elev + rng.uniform(-0.3, 0.4));
          add_branch(branches, start + rng.uniform(0.4, 0.8) * len * dir, tdir, 0.4 * len,
                     0.5 * r_b, 0.02, 2, 4);
        }
      }
    }
  }
  for (std::uint32_t s = 0; s < sp.dead_stub_count; ++s) {
    const double t = rng.uniform(0.5, tree.crown_base_m);
    const Eigen::Vector3d dir = spherical(rng.uniform(0.0, kTwoPi), rng.uniform(-0.3, 0.3));
    const double len = rng.uniform(0.05, 0.3);
    add_branch(branches, axis_at(t) + 0.7 * stem_radius(t) * dir, dir, len + 0.3 * stem_radius(t),
               rng.uniform(0.005, 0.012), 0.0, 1, 4);
  }
  if (rng.uniform() < sp.fork_probability) {
    tree.forked = true;
    const double t = rng.uniform(std::max(tree.crown_base_m, 0.4 * h), 0.75 * h);
    const Eigen::Vector3d dir = spherical(rng.uniform(0.0, kTwoPi), rng.uniform(0.95, 1.2));
    add_branch(branches, axis_at(t), dir, 0.9 * (h - t), 0.6 * stem_radius(t), 0.0, 4, 12);
  }
}

Eigen::Vector2d free_spot(const std::vector<Tree>& trees, double lo_x, double hi_x, double lo_y,
                          double hi_y, double clearance_m, Rng& rng) {
  for (int attempt = 0;; ++attempt) {
    const Eigen::Vector2d p(rng.uniform(lo_x, hi_x), rng.uniform(lo_y, hi_y));
    bool ok = true;
    for (const Tree& t : trees) {
      if (std::hypot(t.x_m - p.x(), t.y_m - p.y()) < clearance_m + 0.6 * t.dbh_target_m) {
        ok = false;
        break;
      }
    }
    if (ok || attempt > 50) return p;
  }
}

std::uint32_t per_area(double per_ha, double area_m2) {
  return static_cast<std::uint32_t>(std::lround(per_ha * area_m2 / 10'000.0));
}

}  // namespace

const char* to_string(Part part) {
  switch (part) {
    case Part::kTerrain:
      return "terrain";
    case Part::kStone:
      return "stone";
    case Part::kStem:
      return "stem";
    case Part::kBranch:
      return "branch";
    case Part::kShrub:
      return "shrub";
    case Part::kSapling:
      return "sapling";
    case Part::kRegeneration:
      return "regeneration";
    case Part::kDeadWood:
      return "dead_wood";
  }
  return "?";
}

Terrain::Terrain(const TerrainSpec& spec, double size_x_m, double size_y_m, std::uint64_t seed)
    : spec_(spec),
      centre_x_m_(0.5 * size_x_m),
      centre_y_m_(0.5 * size_y_m),
      seed_(derive_seed(seed, kStreamTerrain, 0)) {
  Rng rng(seed_);
  for (double& p : phase_) p = rng.uniform(0.0, kTwoPi);
  rotation_rad_ = rng.uniform(0.0, kPi);
}

double Terrain::value_noise(double x, double y) const {
  const double fx = std::floor(x);
  const double fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx);
  const auto iy = static_cast<std::int64_t>(fy);
  auto lattice = [&](std::int64_t gx, std::int64_t gy) {
    const std::uint64_t h = mix64(seed_ ^ mix64(static_cast<std::uint64_t>(gx) * 0x100000001B3ULL +
                                                static_cast<std::uint64_t>(gy)));
    return static_cast<double>(h >> 11) * 0x1.0p-53 * 2.0 - 1.0;
  };
  const double sx = smooth(x - fx);
  const double sy = smooth(y - fy);
  const double a = lattice(ix, iy) + sx * (lattice(ix + 1, iy) - lattice(ix, iy));
  const double b = lattice(ix, iy + 1) + sx * (lattice(ix + 1, iy + 1) - lattice(ix, iy + 1));
  return a + sy * (b - a);
}

double Terrain::height_m(double x_m, double y_m) const {
  const double dx = x_m - centre_x_m_;
  const double dy = y_m - centre_y_m_;
  const double dir = spec_.slope_direction_deg * kPi / 180.0;
  double z = spec_.slope_percent / 100.0 * (dx * std::cos(dir) + dy * std::sin(dir));
  if (spec_.undulation_amplitude_m > 0.0) {
    const double k = kTwoPi / spec_.undulation_wavelength_m;
    const double c = std::cos(rotation_rad_);
    const double s = std::sin(rotation_rad_);
    const double u = c * dx + s * dy;
    const double v = -s * dx + c * dy;
    z += spec_.undulation_amplitude_m *
         (0.6 * std::sin(k * u + phase_[0]) * std::cos(0.7 * k * v + phase_[1]) +
          0.4 * std::sin(1.3 * k * v + phase_[2]));
  }
  if (spec_.micro_relief_m > 0.0) {
    z += spec_.micro_relief_m *
         (0.7 * value_noise(x_m, y_m) + 0.3 * value_noise(2.1 * x_m + 17.0, 2.1 * y_m - 5.0));
  }
  return z;
}

double convex_hull_perimeter_m(std::vector<Eigen::Vector2d> pts) {
  if (pts.size() < 2) return 0.0;
  std::sort(pts.begin(), pts.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> hull(2 * pts.size());
  std::size_t k = 0;
  for (const auto& p : pts) {  // Andrew's monotone chain
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0) --k;
    hull[k++] = p;
  }
  for (std::size_t i = pts.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  double perimeter = 0.0;
  for (std::size_t i = 1; i < k; ++i) perimeter += (hull[i] - hull[i - 1]).norm();
  return perimeter;
}

void truncated_dbh_moments(const SpeciesSpec& sp, double& mean_m, double& sd_m) {
  const int steps = 20000;
  const double dd = (sp.dbh_max_m - sp.dbh_min_m) / steps;
  double w = 0.0;
  double m1 = 0.0;
  double m2 = 0.0;
  for (int i = 0; i < steps; ++i) {
    const double d = sp.dbh_min_m + (i + 0.5) * dd;
    const double p = dbh_pdf(sp, d);
    w += p;
    m1 += p * d;
    m2 += p * d * d;
  }
  mean_m = m1 / w;
  sd_m = std::sqrt(std::max(0.0, m2 / w - mean_m * mean_m));
}

double Tree::stem_surface_distance_m(const Eigen::Vector3d& p) const {
  // Ring whose plane p lies just above, then linear interpolation to the next ring.
  const double t_p = p.z() - z_ground_m;
  auto it = std::upper_bound(ring_t_m.begin(), ring_t_m.end(), t_p);
  std::size_t i1 = static_cast<std::size_t>(std::clamp<std::ptrdiff_t>(
      it - ring_t_m.begin(), 1, static_cast<std::ptrdiff_t>(ring_t_m.size()) - 1));
  // The rings are tilted for leaning stems: refine by the signed distance to the ring planes.
  auto plane = [&](std::size_t i) { return (p - ring_centre[i]).dot(ring_u[i].cross(ring_v[i])); };
  while (i1 + 1 < ring_t_m.size() && plane(i1) > 0) ++i1;
  while (i1 > 1 && plane(i1 - 1) < 0) --i1;
  const std::size_t i0 = i1 - 1;
  const double d0 = plane(i0);
  const double d1 = plane(i1);
  const double f = std::clamp(d0 / std::max(1e-12, d0 - d1), 0.0, 1.0);
  const Eigen::Vector3d c = (1 - f) * ring_centre[i0] + f * ring_centre[i1];
  const Eigen::Vector3d u = ((1 - f) * ring_u[i0] + f * ring_u[i1]).normalized();
  const Eigen::Vector3d v = ((1 - f) * ring_v[i0] + f * ring_v[i1]).normalized();
  const Eigen::Vector3d q = p - c;
  const double x = q.dot(u);
  const double y = q.dot(v);
  double theta = std::atan2(y, x);
  if (theta < 0) theta += kTwoPi;
  const double pos = theta / kTwoPi * sectors;
  const auto k0 = static_cast<std::uint32_t>(pos) % sectors;
  const std::uint32_t k1 = (k0 + 1) % sectors;
  const double g = pos - std::floor(pos);
  auto r = [&](std::size_t ring) {
    return (1 - g) * ring_radius_m[ring * sectors + k0] + g * ring_radius_m[ring * sectors + k1];
  };
  // The mesh between two vertices is a chord: measure against it, not against the arc.
  const double radius = (1 - f) * r(i0) + f * r(i1);
  const double half = kPi / sectors;
  const double chord = radius * std::cos(half) / std::cos(std::abs(g - 0.5) * 2.0 * half);
  return std::hypot(x, y) - chord;
}

Result<std::unique_ptr<World>> build_world(const Scenario& scenario, const WorldOptions& options) {
  auto world = std::make_unique<World>();
  world->scenario = scenario;
  world->options = options;
  const PlotSpec& plot = scenario.plot;
  const std::uint64_t seed = plot.seed;
  world->terrain = Terrain(scenario.terrain, plot.size_x_m, plot.size_y_m, seed);
  const Terrain& terrain = world->terrain;
  RaySceneOptions scene_options;
  scene_options.memory_limit_bytes = options.embree_memory_limit_bytes;
  auto scene = RayScene::create(scene_options);
  if (!scene) return std::move(scene).error();
  world->scene = std::move(*scene);
  auto add = [&](const Mesh& mesh, GeometryLabel label) -> Result<std::uint32_t> {
    if (mesh.tri.empty()) return kNoTree;
    auto id = world->scene->add_mesh(mesh.xyz, mesh.tri);
    if (!id) return std::move(id).error();
    if (world->labels.size() <= *id) world->labels.resize(*id + 1);
    world->labels[*id] = label;
    world->stats.triangles += mesh.tri.size() / 3;
    return *id;
  };

  // Terrain mesh over the plot and its margin.
  {
    Mesh ground;
    const double lo_x = -options.margin_m;
    const double lo_y = -options.margin_m;
    const auto nx = static_cast<std::uint32_t>(std::ceil((plot.size_x_m + 2 * options.margin_m) /
                                                         options.terrain_cell_m)) +
                    1;
    const auto ny = static_cast<std::uint32_t>(std::ceil((plot.size_y_m + 2 * options.margin_m) /
                                                         options.terrain_cell_m)) +
                    1;
    ground.xyz.reserve(3ULL * nx * ny);
    for (std::uint32_t i = 0; i < nx; ++i) {
      for (std::uint32_t j = 0; j < ny; ++j) {
        const double x = lo_x + i * options.terrain_cell_m;
        const double y = lo_y + j * options.terrain_cell_m;
        ground.vertex({x, y, terrain.height_m(x, y)});
      }
    }
    for (std::uint32_t i = 0; i + 1 < nx; ++i) {
      for (std::uint32_t j = 0; j + 1 < ny; ++j) {
        const std::uint32_t a = i * ny + j;
        const std::uint32_t b = (i + 1) * ny + j;
        ground.triangle(a, b, b + 1);
        ground.triangle(a, b + 1, a + 1);
      }
    }
    auto id = add(ground, {kNoTree, Part::kTerrain, 0.25f});
    if (!id) return std::move(id).error();
  }

  // Trees: positions, species (exact counts by largest remainder), DBH, height.
  Rng placement_rng(derive_seed(seed, kStreamPlacement, 0));
  auto positions = place_trees(plot, placement_rng);
  if (!positions) return std::move(positions).error();
  std::vector<std::uint32_t> species_of;
  {
    std::vector<std::uint32_t> counts(scenario.species.size());
    std::vector<std::pair<double, std::uint32_t>> remainders;
    std::uint32_t assigned = 0;
    for (std::uint32_t s = 0; s < scenario.species.size(); ++s) {
      const double exact = scenario.species[s].share * plot.tree_count;
      counts[s] = static_cast<std::uint32_t>(std::floor(exact));
      assigned += counts[s];
      remainders.emplace_back(exact - counts[s], s);
    }
    std::stable_sort(remainders.begin(), remainders.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    for (std::size_t r = 0; assigned < plot.tree_count; ++r, ++assigned)
      ++counts[remainders[r % remainders.size()].second];
    for (std::uint32_t s = 0; s < counts.size(); ++s)
      species_of.insert(species_of.end(), counts[s], s);
    for (std::size_t i = species_of.size(); i > 1; --i) {  // Fisher-Yates
      std::swap(species_of[i - 1], species_of[placement_rng.below(static_cast<std::uint32_t>(i))]);
    }
  }
  world->trees.reserve(plot.tree_count);
  for (std::uint32_t i = 0; i < plot.tree_count; ++i) {
    const SpeciesSpec& sp = scenario.species[species_of[i]];
    Rng rng(derive_seed(seed, kStreamTree, i));
    Tree tree;
    tree.id = i;
    tree.species = sp.name;
    tree.archetype = sp.archetype;
    tree.x_m = (*positions)[i].x();
    tree.y_m = (*positions)[i].y();
    tree.z_ground_m = terrain.height_m(tree.x_m, tree.y_m);
    tree.dbh_target_m = sample_dbh(sp, rng);
    const double d_cm = 100.0 * tree.dbh_target_m;
    const double curve =
        kBreastHeightM + std::pow(d_cm / (sp.naslund_a + sp.naslund_b * d_cm), 2.0);
    tree.height_m = std::max(3.0, curve * std::exp(sp.height_sd_fraction * rng.normal()));
    Mesh stem;
    Mesh branches;
    grow_tree(tree, sp, terrain, rng, stem, branches);
    auto sid = add(stem, {i, Part::kStem, 0.35f});
    if (!sid) return std::move(sid).error();
    tree.stem_geometry_id = *sid;
    auto bid = add(branches, {i, Part::kBranch, 0.35f});
    if (!bid) return std::move(bid).error();
    tree.branch_geometry_id = *bid;
    world->trees.push_back(std::move(tree));
  }

  // Understorey, dead wood and stones over the plot and its margin.
  const double lo = -options.margin_m;
  const double hi_x = plot.size_x_m + options.margin_m;
  const double hi_y = plot.size_y_m + options.margin_m;
  const double area = (hi_x - lo) * (hi_y - lo);
  const UnderstoreySpec& us = scenario.understorey;
  {
    Mesh shrubs;
    world->stats.shrubs = per_area(us.shrubs_per_ha, area);
    for (std::uint32_t s = 0; s < world->stats.shrubs; ++s) {
      Rng rng(derive_seed(seed, kStreamShrub, s));
      const Eigen::Vector2d p = free_spot(world->trees, lo, hi_x, lo, hi_y, 0.4, rng);
      const Eigen::Vector3d foot(p.x(), p.y(), terrain.height_m(p.x(), p.y()) - 0.05);
      const double size = rng.uniform(0.5, 1.8);
      const auto twigs = 8 + rng.below(12);
      for (std::uint32_t k = 0; k < twigs; ++k) {
        const Eigen::Vector3d dir = spherical(rng.uniform(0.0, kTwoPi), rng.uniform(0.6, 1.4));
        add_branch(shrubs, foot, dir, size * rng.uniform(0.6, 1.0), rng.uniform(0.003, 0.007),
                   0.1 * size, 2, 4);
      }
    }
    auto id = add(shrubs, {kNoTree, Part::kShrub, 0.45f});
    if (!id) return std::move(id).error();
  }
  {
    Mesh saplings;
    world->stats.saplings = per_area(us.saplings_per_ha, area);
    for (std::uint32_t s = 0; s < world->stats.saplings; ++s) {
      Rng rng(derive_seed(seed, kStreamSapling, s));
      const Eigen::Vector2d p = free_spot(world->trees, lo, hi_x, lo, hi_y, 0.5, rng);
      const Eigen::Vector3d foot(p.x(), p.y(), terrain.height_m(p.x(), p.y()) - kSaplingFootDepthM);
      const double d = rng.uniform(0.01, 0.05);
      const double d_cm = 100.0 * d;
      const double height = kBreastHeightM + std::pow(d_cm / (1.0 + 0.25 * d_cm), 2.0);
      const Eigen::Vector3d dir =
          spherical(rng.uniform(0.0, kTwoPi), kPi / 2 - rng.uniform(0.0, 0.1));
      add_branch(saplings, foot, dir, height, 0.6 * d, 0.0, 4, 6);
      // The truth's DBH is the mesh's diameter at breast height, on add_branch's taper.
      const double f_bh = std::min(1.0, (kBreastHeightM + kSaplingFootDepthM) / height);
      world->saplings.push_back({foot.x(), foot.y(), terrain.height_m(p.x(), p.y()),
                                 2.0 * 0.6 * d * (1.0 - kBranchTaper * f_bh), height});
      for (int b = 0; b < 5; ++b) {
        const double t = rng.uniform(0.4, 0.9) * height;
        add_branch(saplings, foot + t * dir,
                   spherical(rng.uniform(0.0, kTwoPi), rng.uniform(-0.2, 0.6)),
                   rng.uniform(0.2, 0.6), 0.004, 0.05, 1, 3);
      }
    }
    auto id = add(saplings, {kNoTree, Part::kSapling, 0.35f});
    if (!id) return std::move(id).error();
  }
  {
    Mesh seedlings;
    world->stats.seedlings = per_area(us.regeneration_per_ha, area);
    for (std::uint32_t s = 0; s < world->stats.seedlings; ++s) {
      Rng rng(derive_seed(seed, kStreamSeedling, s));
      const Eigen::Vector2d p = free_spot(world->trees, lo, hi_x, lo, hi_y, 0.3, rng);
      const Eigen::Vector3d foot(p.x(), p.y(), terrain.height_m(p.x(), p.y()) - 0.05);
      const double height = rng.uniform(0.2, 1.0);
      add_branch(seedlings, foot, spherical(0.0, kPi / 2), height, rng.uniform(0.003, 0.006), 0.0,
                 1, 4);
      for (int b = 0; b < 3; ++b) {
        add_branch(seedlings, foot + Eigen::Vector3d(0, 0, rng.uniform(0.3, 0.9) * height),
                   spherical(rng.uniform(0.0, kTwoPi), rng.uniform(0.0, 0.6)), 0.3 * height, 0.003,
                   0.0, 1, 3);
      }
    }
    auto id = add(seedlings, {kNoTree, Part::kRegeneration, 0.45f});
    if (!id) return std::move(id).error();
  }
  {
    Mesh logs;
    world->stats.logs = us.dead_wood_count;
    for (std::uint32_t s = 0; s < us.dead_wood_count; ++s) {
      Rng rng(derive_seed(seed, kStreamLog, s));
      const Eigen::Vector2d p =
          free_spot(world->trees, 0.0, plot.size_x_m, 0.0, plot.size_y_m, 1.0, rng);
      const double radius = rng.uniform(0.08, 0.25);
      const double length = rng.uniform(2.0, 8.0);
      const double az = rng.uniform(0.0, kTwoPi);
      std::vector<Eigen::Vector3d> axis;
      std::vector<double> radii;
      const int rings = 1 + static_cast<int>(std::ceil(length));
      for (int k = 0; k < rings; ++k) {
        const double f = static_cast<double>(k) / (rings - 1);
        const double x = p.x() + (f - 0.5) * length * std::cos(az);
        const double y = p.y() + (f - 0.5) * length * std::sin(az);
        axis.emplace_back(x, y, terrain.height_m(x, y) + 0.7 * radius);
        radii.push_back(radius * (1.0 - 0.3 * f));
      }
      add_tube(logs, axis, radii, 10);
    }
    auto id = add(logs, {kNoTree, Part::kDeadWood, 0.3f});
    if (!id) return std::move(id).error();
  }
  {
    Mesh stones;
    world->stats.stones = scenario.terrain.stone_count;
    for (std::uint32_t s = 0; s < scenario.terrain.stone_count; ++s) {
      Rng rng(derive_seed(seed, kStreamStone, s));
      const Eigen::Vector2d p = free_spot(world->trees, lo, hi_x, lo, hi_y, 0.3, rng);
      const double r = rng.uniform(0.1, 0.4);
      const Eigen::Vector3d c(p.x(), p.y(), terrain.height_m(p.x(), p.y()) - 0.3 * r);
      const std::uint32_t rings = 5;
      const std::uint32_t sides = 8;
      const std::uint32_t first = static_cast<std::uint32_t>(stones.xyz.size() / 3);
      const std::uint32_t bottom = stones.vertex(c - Eigen::Vector3d(0, 0, 0.6 * r));
      for (std::uint32_t i = 1; i < rings; ++i) {
        const double el = -kPi / 2 + kPi * i / rings;
        for (std::uint32_t k = 0; k < sides; ++k) {
          const double bump = rng.uniform(0.85, 1.15);
          const Eigen::Vector3d d = spherical(kTwoPi * k / sides, el);
          stones.vertex(c + bump * r * Eigen::Vector3d(d.x(), d.y(), 0.6 * d.z()));
        }
      }
      const std::uint32_t top = stones.vertex(c + Eigen::Vector3d(0, 0, 0.6 * r));
      const std::uint32_t ring0 = first + 1;
      for (std::uint32_t k = 0; k < sides; ++k)
        stones.triangle(bottom, ring0 + (k + 1) % sides, ring0 + k);
      for (std::uint32_t i = 0; i + 2 < rings; ++i)
        stones.band(ring0 + i * sides, ring0 + (i + 1) * sides, sides);
      const std::uint32_t last = ring0 + (rings - 2) * sides;
      for (std::uint32_t k = 0; k < sides; ++k)
        stones.triangle(last + k, last + (k + 1) % sides, top);
    }
    auto id = add(stones, {kNoTree, Part::kStone, 0.4f});
    if (!id) return std::move(id).error();
  }
  if (auto st = world->scene->commit(); !st) return std::move(st).error();
  return world;
}

}  // namespace sylva::sim
