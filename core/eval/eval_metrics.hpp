// Pure evaluation maths for `sylva eval`: one-to-one tree matching (greedy nearest pair first),
// error statistics (RMSE, bias, standard deviation), linear stem-curve interpolation and sampling
// of a regular terrain grid. No I/O: rt/pipeline/evaluation.cpp reads the CSVs and calls these.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include "core/base/result.hpp"

namespace sylva::eval {

/// A position in the map frame's XY plane.
struct PointXY {
  double x_m = 0.0;
  double y_m = 0.0;
};

/// The pairing of detections to truths: `truth_of_detection[d]` is the truth index matched to
/// detection d, or -1; `detection_of_truth[t]` the reverse.
struct Matching {
  std::vector<long> truth_of_detection;
  std::vector<long> detection_of_truth;
  std::vector<double> distance_m;  ///< per detection: XY distance to its truth (NaN when unmatched)
};

/// One-to-one matching within `radius_m` in XY, greedy nearest pair first: all pairs closer than
/// the radius are sorted by (distance, detection index, truth index) and accepted when neither side
/// is taken yet. Deterministic; not the Hungarian optimum, but equal to it whenever the trees are
/// further apart than twice the radius (the usual case for a 1 m radius).
Matching match_nearest_pairs(std::span<const PointXY> detections, std::span<const PointXY> truths,
                             double radius_m);

/// A rigid motion of the XY plane: p' = R(yaw) p + (dx, dy).
struct RigidXY {
  double yaw_rad = 0.0;
  double dx_m = 0.0;
  double dy_m = 0.0;
  [[nodiscard]] PointXY apply(const PointXY& p) const;
};

/// The rigid motion (no scale) that maps `from` onto `to` in the least-squares sense (2-D
/// Procrustes / Umeyama without scale). Pairs are index-aligned; kInvalidArgument for fewer than
/// two pairs or different sizes; one pair gives a pure translation only when `from` has a single
/// point, so at least two are required for the yaw.
Result<RigidXY> fit_rigid_xy(std::span<const PointXY> from, std::span<const PointXY> to);

/// Error statistics of a set of signed errors (result - truth).
struct ErrorStats {
  std::size_t n = 0;
  double rmse = 0.0;  ///< sqrt(mean(e^2)); NaN when n == 0
  double bias = 0.0;  ///< mean(e); NaN when n == 0
  double std = 0.0;   ///< population standard deviation sqrt(mean((e - bias)^2)); NaN when n == 0
};

/// RMSE, bias and standard deviation of `errors` (NaN fields when empty).
ErrorStats error_stats(std::span<const double> errors);

/// One row of a stem curve: diameter and centre at height h above the ground.
struct CurveSample {
  double h_m = 0.0;
  double x_m = 0.0;
  double y_m = 0.0;
  double diameter_m = 0.0;
};

/// The curve sample at height `h_m`, interpolated linearly between the two rows of `curve` (sorted
/// by h_m ascending) around it; kNotFound when h_m lies outside [front().h_m, back().h_m].
Result<CurveSample> interpolate_curve(std::span<const CurveSample> curve, double h_m);

/// A node of a terrain grid.
struct GridNode {
  double x_m = 0.0;
  double y_m = 0.0;
  double z_m = 0.0;
};

/// A regular XY grid of heights built from its nodes (any order, some nodes may be missing).
class GridSampler {
 public:
  /// Builds the grid: the cell size per axis is the smallest gap between distinct node coordinates
  /// (one axis with a single coordinate borrows the other's). kInvalidArgument when a node is off
  /// the grid (more than 1 % of a cell) or two nodes share a cell; `node_index` of the offender is
  /// written to `bad_node` so the caller can name its line.
  static Result<GridSampler> build(std::span<const GridNode> nodes, std::size_t* bad_node);

  /// The height at (x, y): bilinear when the four surrounding nodes are known, else the nearest
  /// node when it lies within half a cell on both axes; kNotFound otherwise.
  [[nodiscard]] Result<double> sample(double x_m, double y_m) const;

  [[nodiscard]] double cell_x_m() const { return cell_x_m_; }
  [[nodiscard]] double cell_y_m() const { return cell_y_m_; }

 private:
  [[nodiscard]] double at(long ix, long iy) const;  // NaN outside or unknown

  double x0_m_ = 0.0;
  double y0_m_ = 0.0;
  double cell_x_m_ = 1.0;
  double cell_y_m_ = 1.0;
  long nx_ = 0;
  long ny_ = 0;
  std::vector<double> z_m_;  // nx_ * ny_, row-major in y; NaN = unknown
};

}  // namespace sylva::eval
