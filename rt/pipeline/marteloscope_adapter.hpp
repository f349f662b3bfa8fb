// From a mission's state to the Marteloscope the exporters write (drivers/export/), and the one
// call that writes every export into a folder.
//
// The state is the Tree Manager (clusters, posed by the current pose graph), the per-tree results,
// the global terrain grid and the poses: a live Mission gives it, and so does a TreeStore replay
// (store_replay.hpp). Geometry the Mission does not keep is derived here: the crown outline
// (XY hull of the canopy points) and crown mesh (3-D hull), the frustum-stack mesh of every stem
// curve, the plot outline (hull of trajectory and trees grown by output.plot_buffer_m), and the
// segmented tree points with their tree ids.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/mapping/pose_graph_view.hpp"
#include "core/terrain/terrain_grid.hpp"
#include "core/tree/tree_manager.hpp"
#include "drivers/export/marteloscope.hpp"
#include "rt/pipeline/config_loader.hpp"
#include "rt/pipeline/mission.hpp"

namespace sylva {

/// What build_marteloscope reads. `trees` is not const because coverage is computed on demand.
struct MissionState {
  TreeManager* trees = nullptr;
  const std::vector<TreeResult>* results = nullptr;
  const TerrainGrid* terrain = nullptr;
  const PoseGraphView* poses = nullptr;
  Point3d output_offset_m{};  ///< map frame + this = output coordinates
};

struct ExportOptions {
  bool clouds = true;  ///< trees.las and the points in the model
};

/// The state as a Marteloscope (CRS and plot buffer from `config.drivers.output`).
exports::Marteloscope build_marteloscope(const MissionState& state, const SylvaConfig& config,
                                         const ExportOptions& options);

/// One tree as the tree list has it (position, DBH and traits, stem curve, coverage), without its
/// points and crown geometry: what build_marteloscope starts each tree from, and what the live view
/// shows (rt/pipeline/live_view.hpp). nullopt for a dead tree or one tree_listing() does not list
/// (its rules are in rt/pipeline/mission.hpp). `coverage`, when given, is the tree's current
/// coverage (not computed again).
std::optional<exports::ExportTree> export_tree(const MissionState& state, const TreeRecord& tree,
                                               const SylvaConfig& config,
                                               const Coverage* coverage = nullptr);

/// The state of a live Mission.
MissionState mission_state(Mission& mission, const Point3d& output_offset_m);

/// Writes trees.csv, stem_curve.csv, terrain.csv, trajectory.csv, marteloscope.gpkg, trees.las
/// (with clouds), stems.ply, crowns.ply, terrain.ply and dtm.tif into `directory`, each
/// atomically. Stops at the first failure and names the file. `written` gets the file names.
Status write_exports(const exports::Marteloscope& m, const std::string& directory,
                     std::vector<std::string>* written = nullptr);

}  // namespace sylva
