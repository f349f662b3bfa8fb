// Non-maximum suppression over the band cylinders and the Voronoi-style assignment of a
// payload's points to the surviving axes (Freißmuth et al. 2024, Sec. III-C, after Cabo 2018).
//
// Both are pure and allocate nothing: the caller passes the candidates, the output buffers and
// the label array. Regressions covered by tests: no candidate is skipped (the published code
// never considered the last DBSCAN cluster of a band), no tree is dropped or merged when every
// point is within reach of some axis, and a tree in a payload corner keeps its points.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/base/fixed_vector.hpp"
#include "core/base/types.hpp"
#include "core/segmentation/band_cylinder.hpp"

namespace sylva {

/// A cylinder that passed its checks, with where it came from.
struct CylinderCandidate {
  BandCylinder cylinder{};
  double fitness = 0.0;
  std::uint32_t points = 0;   ///< cluster size (tie-break: more support first)
  std::uint32_t band = 0;     ///< 0, 1, 2
  std::uint32_t cluster = 0;  ///< index of the cluster in its band
  std::uint32_t id = 0;       ///< input position (final tie-break: deterministic order)
};

/// Sorts `candidates` by fitness (descending; ties by more points, then by id) and appends to
/// `kept` each candidate whose axis, at `reference_height_m`, is farther than `nms_radius_m` in
/// XY from every candidate kept before it. Returns the number kept; candidates beyond kept's
/// capacity are suppressed and counted in `overflow` (never silently).
std::size_t suppress_non_maxima(std::span<CylinderCandidate> candidates, double reference_height_m,
                                double nms_radius_m, FixedVector<BandCylinder>& kept,
                                std::uint32_t& overflow);

struct AssignmentStats {
  std::uint32_t assigned = 0;
  std::uint32_t unassigned = 0;  ///< farther than max_distance from every axis
  std::uint32_t non_finite = 0;  ///< skipped points with a NaN/inf coordinate (label -1)
};

/// The axes in a grid of square cells by where they run over a height range, so that the nearest
/// axis of a point is found by rings of cells around it instead of by visiting every axis (a
/// deciduous payload has 150 axes and 6 M points). Exact: the same axis as visiting them all.
class AxisIndex {
 public:
  /// Cell side: about the spacing of stems (the NMS radius keeps axes 1 m apart).
  static constexpr double kCellM = 1.0;
  static constexpr std::size_t kMaxCellsPerSide = 256;  ///< wider grids get larger cells
  static constexpr std::size_t kMaxEntries = 1u << 18;  ///< (axis, cell) pairs

  /// Allocates the grid (start-up only).
  void configure();
  /// Indexes `axes` (kept by the caller, unchanged until the queries end) as they run between
  /// heights z_low_m and z_high_m. False when they need more cells than kMaxEntries holds (then
  /// index() stays unusable and the caller visits every axis).
  bool build(std::span<const BandCylinder> axes, double z_low_m, double z_high_m);
  [[nodiscard]] bool built() const noexcept { return built_; }
  /// Index of the axis nearest to `p` in XY at p's height if within `max_distance_m`, else -1;
  /// equal distances go to the lower index. p's height must lie within the built range.
  [[nodiscard]] std::int32_t nearest(const Point3f& p, double max_distance_m) const;
  [[nodiscard]] double z_low_m() const noexcept { return z_low_m_; }
  [[nodiscard]] double z_high_m() const noexcept { return z_high_m_; }
  [[nodiscard]] std::uint64_t buffer_bytes() const noexcept;

 private:
  std::span<const BandCylinder> axes_;
  std::vector<std::uint32_t> cell_start_;  ///< per cell (row-major), then one past the last
  std::vector<std::uint32_t> entries_;     ///< axis indices, by cell, ascending within a cell
  double x0_ = 0.0, y0_ = 0.0, cell_m_ = kCellM;
  std::int64_t nx_ = 0, ny_ = 0;
  double z_low_m_ = 0.0, z_high_m_ = 0.0;
  bool built_ = false;
};

/// labels[i] = index of the axis nearest to points[i] (XY distance to the axis at the point's
/// height) if within `max_distance_m`, else -1. Equal distances go to the lower index.
/// labels.size() must equal points.size() (otherwise nothing is written and all are counted as
/// unassigned). `index`, when built from `axes` over a height range, finds the same axis faster
/// for the points within that range.
AssignmentStats assign_to_axes(std::span<const Point3f> points, std::span<const BandCylinder> axes,
                               double max_distance_m, std::span<std::int32_t> labels,
                               const AxisIndex* index = nullptr);

}  // namespace sylva
