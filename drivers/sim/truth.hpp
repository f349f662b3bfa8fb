// Ground truth of a simulated world, as a forester and a surveyor would measure it, written as
// CSV files for the evaluation: truth/trees.csv, truth/stem_curve.csv, truth/dtm.csv.
//
// DBH is what a forester's tape reads: the girth at breast height (1.3 m above the ground on the
// uphill side of the stem) divided by pi, where the girth is the perimeter of the convex hull of
// the cross-section (a tape bridges bark furrows and buttress hollows). The cross-section is the
// stem ring perpendicular to the axis (a tape is wrapped square to the stem), at the point where
// the axis is 1.3 m above the uphill ground. The stem curve uses the same definition every 0.5 m
// of height above z_ground_m, with the cross-section centroid as centre.
#pragma once

#include <string>
#include <vector>

#include "core/base/result.hpp"
#include "drivers/sim/world.hpp"

namespace sylva::sim {

struct TreeTruth {
  std::uint32_t tree_id = 0;
  std::string species;
  double x_m = 0.0;
  double y_m = 0.0;
  double z_ground_m = 0.0;
  double dbh_m = 0.0;
  double height_m = 0.0;
  double lean_deg = 0.0;
  double crown_base_m = 0.0;
};

struct StemCurvePoint {
  std::uint32_t tree_id = 0;
  double h_m = 0.0;  ///< above z_ground_m
  double x_m = 0.0;  ///< centroid of the cross-section
  double y_m = 0.0;
  double diameter_m = 0.0;  ///< convex-hull girth / pi
};

/// Girth / pi of stem ring `ring` of `tree` (convex hull of the ring polygon).
double ring_diameter_m(const Tree& tree, std::uint32_t ring);
/// Tape DBH of every tree, and the other columns of trees.csv.
std::vector<TreeTruth> tree_truth(const World& world);
/// The stem curve of every tree every `step_m` from `step_m` up to the last ring below the top.
std::vector<StemCurvePoint> stem_curve(const World& world, double step_m = 0.5);

/// Writes DIR/trees.csv, DIR/stem_curve.csv, DIR/saplings.csv (the understorey's thin stems, not
/// inventory trees) and DIR/dtm.csv (0.25 m grid over the plot); creates DIR if needed.
Status write_truth(const World& world, const std::string& dir, double dtm_cell_m = 0.25);

}  // namespace sylva::sim
