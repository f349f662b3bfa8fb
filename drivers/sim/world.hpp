// The simulated forest: terrain, trees by archetype, understorey, dead wood and stones, built from
// a Scenario and one seed into an Embree scene, with a label per geometry id (which tree, which
// part) so that simulated returns can be checked against the truth.
//
// Plot frame: x east, y north, z up, metres; the plot is [0, size_x_m] x [0, size_y_m]. The terrain
// and the understorey extend `margin_m` beyond it so the scanner sees no edge of the world.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/base/result.hpp"
#include "drivers/embree/ray_scene.hpp"
#include "drivers/sim/scenario.hpp"

namespace sylva::sim {

enum class Part : std::uint8_t {
  kTerrain,
  kStone,
  kStem,
  kBranch,  ///< live and dead branches, stubs and fork leaders
  kShrub,
  kSapling,
  kRegeneration,
  kDeadWood,
};
const char* to_string(Part part);

inline constexpr std::uint32_t kNoTree = 0xFFFFFFFFu;

struct GeometryLabel {
  std::uint32_t tree_id = kNoTree;  ///< index into World::trees for stems and branches
  Part part = Part::kTerrain;
  float reflectivity = 0.3f;  ///< diffuse reflectance at the sensor's wavelength
};

/// The ground surface without stones: slope + undulation + micro-relief, a pure function.
class Terrain {
 public:
  Terrain() = default;
  Terrain(const TerrainSpec& spec, double size_x_m, double size_y_m, std::uint64_t seed);
  /// Ground height at (x, y) in the plot frame.
  [[nodiscard]] double height_m(double x_m, double y_m) const;

 private:
  [[nodiscard]] double value_noise(double x, double y) const;
  TerrainSpec spec_{};
  double centre_x_m_ = 0.0;
  double centre_y_m_ = 0.0;
  double phase_[3] = {0, 0, 0};
  double rotation_rad_ = 0.0;
  std::uint64_t seed_ = 0;
};

/// One tree of the inventory: its parameters and its stem as rings perpendicular to the axis.
struct Tree {
  std::uint32_t id = 0;
  std::string species;
  Archetype archetype = Archetype::kConifer;
  double x_m = 0.0;  ///< stem centre where the axis meets z_ground_m
  double y_m = 0.0;
  double z_ground_m = 0.0;    ///< terrain height at the stem centre
  double z_uphill_m = 0.0;    ///< highest ground around the stem foot (breast height reference)
  double dbh_target_m = 0.0;  ///< sampled from the species distribution
  double height_m = 0.0;      ///< above z_ground_m
  double lean_deg = 0.0;
  double crown_base_m = 0.0;  ///< height of the lowest live branch above z_ground_m
  bool forked = false;
  // Stem rings: ring i lies at axis height ring_t_m[i] above z_ground_m, centred on ring_centre[i],
  // in the plane spanned by ring_u[i], ring_v[i]; vertex k at angle 2 pi k / sectors has radius
  // ring_radius_m[i * sectors + k].
  std::uint32_t sectors = 0;
  std::vector<double> ring_t_m;
  std::vector<Eigen::Vector3d> ring_centre;
  std::vector<Eigen::Vector3d> ring_u;
  std::vector<Eigen::Vector3d> ring_v;
  std::vector<double> ring_radius_m;
  std::uint32_t dbh_ring = 0;  ///< the ring a tape at breast height lies on
  std::uint32_t stem_geometry_id = 0;
  std::uint32_t branch_geometry_id = 0;  ///< kNoTree when the tree has no branch at all

  /// Distance of `p` from the stem surface (positive outside), from the ring model; for points
  /// between the lowest and the highest ring.
  [[nodiscard]] double stem_surface_distance_m(const Eigen::Vector3d& p) const;
};

/// One sapling of the understorey: a thin stem below the inventory's caliper limit, not a tree of
/// the inventory. The truth lists them so that an evaluation can say which false detections stand
/// on one.
struct Sapling {
  double x_m = 0.0;  ///< stem foot
  double y_m = 0.0;
  double z_ground_m = 0.0;
  double dbh_m = 0.0;     ///< mesh diameter 1.3 m above the foot along the stem
  double height_m = 0.0;  ///< stem length
};

struct WorldOptions {
  double margin_m = 15.0;
  double terrain_cell_m = 0.25;
  std::int64_t embree_memory_limit_bytes = 3LL << 30;
};

struct WorldStats {
  std::uint64_t triangles = 0;
  std::uint32_t shrubs = 0;
  std::uint32_t saplings = 0;
  std::uint32_t seedlings = 0;
  std::uint32_t logs = 0;
  std::uint32_t stones = 0;
};

struct World {
  Scenario scenario;
  Terrain terrain;
  std::vector<Tree> trees;
  std::vector<Sapling> saplings;  ///< inside the plot and its margin
  std::unique_ptr<RayScene> scene;
  std::vector<GeometryLabel> labels;  ///< by geometry id
  WorldOptions options;
  WorldStats stats;

  [[nodiscard]] const GeometryLabel& label(std::uint32_t geometry_id) const {
    return labels[geometry_id];
  }
};

/// Builds the world of `scenario` (everything from scenario.plot.seed) and commits its scene.
Result<std::unique_ptr<World>> build_world(const Scenario& scenario,
                                           const WorldOptions& options = {});

/// Perimeter of the convex hull of a closed polygon given as (x, y) pairs.
double convex_hull_perimeter_m(std::vector<Eigen::Vector2d> points);

/// Mean and standard deviation of a species' DBH distribution truncated to [min, max], by
/// numerical integration (the oracle for the truth tests).
void truncated_dbh_moments(const SpeciesSpec& species, double& mean_m, double& sd_m);

}  // namespace sylva::sim
