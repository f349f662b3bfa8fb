// Convex hulls for the canopy of a tree: an incremental 3-D convex hull over pre-sized buffers
// (volume, faces), the 2-D convex hull of the points' XY projection (crown projection area), and
// CanopyHull, which selects a tree's canopy points (Freißmuth et al. 2024, Sec. III-E: more than
// canopy_min_height_m above the terrain and farther than canopy_axis_distance_diameters stem
// diameters from the axis) and measures them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/base/fixed_vector.hpp"
#include "core/base/result.hpp"
#include "core/base/types.hpp"

namespace sylva {

/// A triangle of a hull, counter-clockwise seen from outside; plane n.p = offset, n unit outward.
struct HullFace {
  std::uint32_t a = 0;
  std::uint32_t b = 0;
  std::uint32_t c = 0;
  double nx = 0.0;
  double ny = 0.0;
  double nz = 0.0;
  double offset = 0.0;
};

/// Incremental convex hull in 3-D (Clarkson-Shor style, visibility by plane tests, horizon by
/// directed edges). O(n * faces), after an Akl-Toussaint prefilter that leaves out the points
/// deep inside the polytope of 26 extreme points; every buffer is sized for `max_points` at
/// construction, so compute() allocates nothing.
class ConvexHull3 {
 public:
  explicit ConvexHull3(std::size_t max_points);

  /// Computes the hull of `points`. kCapacity if there are more than max_points. Fewer than four
  /// points, or all of them (nearly) coplanar, give an empty, degenerate hull of volume 0.
  /// `use_prefilter` = false builds from every point (the reference the prefilter is tested
  /// against).
  Status compute(std::span<const Point3d> points, bool use_prefilter = true);

  [[nodiscard]] bool degenerate() const { return degenerate_; }
  [[nodiscard]] std::span<const HullFace> faces() const { return faces_.span(); }
  /// The points the hull was built from, indexed by the faces: the input in its order, less the
  /// ones the prefilter proved interior.
  [[nodiscard]] std::span<const Point3d> points() const { return points_.span(); }
  /// Enclosed volume, m^3 (0 when degenerate).
  [[nodiscard]] double volume_m3() const;
  /// Number of distinct points used by the faces.
  [[nodiscard]] std::size_t vertex_count() const;

 private:
  /// Copies into points_ the input points that are not deep inside the extremes' polytope.
  void prefilter(std::span<const Point3d> points);

  FixedVector<Point3d> points_;
  FixedVector<HullFace> faces_;
  FixedVector<std::uint8_t> visible_;          // per face, during one insertion
  FixedVector<std::uint32_t> horizon_;         // directed edges (u, v), flattened
  mutable FixedVector<std::uint8_t> is_used_;  // per point, for vertex_count()
  FixedVector<Point3d> filter_points_;         // the prefilter's extreme points, their hull
  FixedVector<HullFace> filter_faces_;
  FixedVector<std::uint8_t> filter_visible_;
  FixedVector<std::uint32_t> filter_horizon_;
  double eps_m_ = 0.0;
  bool degenerate_ = true;
};

/// Area of the 2-D convex hull of the XY projection of `points`, m^2, by Andrew's monotone chain.
/// `scratch` must hold points.size() + 1 elements per buffer (sorted copy and the chain).
double projected_hull_area_m2(std::span<const Point3d> points, std::span<Point3d> sorted_scratch,
                              std::span<Point3d> chain_scratch);

/// What CanopyHull measured.
struct CanopyMetrics {
  std::uint32_t canopy_points = 0;
  std::uint32_t hull_vertices = 0;
  double hull_volume_m3 = 0.0;
  double projected_area_m2 = 0.0;
  bool degenerate = true;  ///< fewer than four non-coplanar canopy points
};

/// The canopy of one tree: collects its points (add_point) and measures their hulls (compute).
class CanopyHull {
 public:
  explicit CanopyHull(std::size_t max_points);

  void clear() { points_.clear(); }
  /// Adds a canopy point (in a local frame: coordinates near 0 keep precision); false when full.
  [[nodiscard]] bool add_point(const Point3d& p) { return points_.try_push_back(p); }
  [[nodiscard]] std::size_t size() const { return points_.size(); }
  /// Hull volume and projected area of the collected points.
  Result<CanopyMetrics> compute();

 private:
  FixedVector<Point3d> points_;
  FixedVector<Point3d> sorted_;
  FixedVector<Point3d> chain_;
  ConvexHull3 hull_;
};

}  // namespace sylva
