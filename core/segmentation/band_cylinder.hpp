// Cylinders fitted to height-band clusters (Freißmuth et al. 2024, Sec. III-C): two circles, one
// in a slice at the bottom and one at the top of the cluster, give an axis and a radius; the
// fitness of the cylinder is either the paper's Eq. 1 or the published code's surface share.
//
// Reading of Eq. 1 (docs/STEMS.md): phi = N(1.2 r) / N(0.5 r). Taken literally, with
// N(theta) = sum_i H(d_i - theta), N counts the points *farther* than theta from the axis; the
// ratio is then 0 for a perfect stem, grows with points beyond the surface and ignores points
// inside the stem, the opposite of the text ("penalizes points inside the cylinder and prefers
// points close to its surface") and of a fitness that is maximised. We implement what the text
// says: N(theta) counts the points *within* theta (H(theta - d)), so phi = (points within 1.2 r)
// / (points within 0.5 r): interior points raise the denominator, surface points only the
// numerator. phi >= 1, higher is better, +infinity when no point lies inside 0.5 r.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/algo/circle_fit.hpp"
#include "core/base/fixed_vector.hpp"
#include "core/base/types.hpp"
#include "core/config.hpp"

namespace sylva {

/// A cylinder between two axis points (bottom below top), in the gravity-aligned frame.
struct BandCylinder {
  Point3d bottom_m{};
  Point3d top_m{};
  double radius_m = 0.0;
  double tilt_deg = 0.0;  ///< angle of the axis from vertical
};

/// Why a cluster gave no cylinder.
enum class CylinderReject : std::uint8_t {
  kNone,
  kTooFewPoints,    ///< a slice had fewer than 3 points, or the cluster is too short
  kNoBottomCircle,  ///< the fitter found no circle in the bottom slice
  kNoTopCircle,
  kRadius,   ///< mean radius outside [min_radius_m, max_radius_m]
  kTilt,     ///< axis more than max_tilt_deg from vertical
  kFitness,  ///< fitness below the threshold of the selected score
  kArc       ///< a circle traced a narrower unbroken arc than segmentation.min_arc_deg
};

struct CylinderFit {
  CylinderReject reject = CylinderReject::kNone;
  BandCylinder cylinder{};
  double fitness = 0.0;
  [[nodiscard]] bool ok() const { return reject == CylinderReject::kNone; }
};

/// The published code's threshold on its surface-share score (it has no configuration key).
inline constexpr double kMinPublishedSurfaceShare = 0.25;

/// Distance of p from the (infinite) axis line of `c`, m.
double distance_to_axis_m(const Point3f& p, const BandCylinder& c);
/// The axis point at height z (extended beyond the two axis points), XY only matters.
Point3d axis_at_height(const BandCylinder& c, double z_m);

/// Eq. 1 as read above: (points with d <= 1.2 r) / (points with d <= 0.5 r); +inf when the
/// denominator is 0 and the numerator is not, 0 for no point within 1.2 r.
double fitness_paper_eq1(std::span<const Point3f> points, const BandCylinder& c);
/// The published code's score: share of the points within 0.1 r of the surface among the points
/// within 1.1 r of the axis, in [0, 1]; 0 when no point lies within 1.1 r.
double fitness_surface_share(std::span<const Point3f> points, const BandCylinder& c);
/// The score selected by `score`.
double cylinder_fitness(std::span<const Point3f> points, const BandCylinder& c, FitnessScore score);
/// Whether `fitness` passes the threshold of `score` (min_fitness for Eq. 1, 0.25 published).
bool fitness_passes(double fitness, const SegmentationConfig& config);

/// Fits cylinders to band clusters; buffers sized at construction, fit() allocates nothing.
class BandCylinderFitter {
 public:
  BandCylinderFitter(const SegmentationConfig& config, std::size_t max_cluster_points);

  /// Fits the cylinder of one cluster (height-normalised, gravity-aligned) with `fitter` in the
  /// bottom and top slices of cylinder_slice_thickness_m, checks radius and tilt, scores it.
  /// Clusters with more than max_cluster_points points use only the first max_cluster_points
  /// points of each slice (counted in truncated_slices()).
  CylinderFit fit(std::span<const Point3f> cluster, CircleFitter& fitter);

  [[nodiscard]] std::uint64_t truncated_slices() const { return truncated_slices_; }

 private:
  SegmentationConfig config_;
  FixedVector<Point2f> slice_;
  std::uint64_t truncated_slices_ = 0;
};

}  // namespace sylva
