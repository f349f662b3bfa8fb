// Band cylinders: two-circle fit, tilt and radius checks, Eq. 1 and the published surface share.
#include "core/segmentation/band_cylinder.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/algo/circle_common.hpp"

namespace sylva {

double distance_to_axis_m(const Point3f& p, const BandCylinder& c) {
  const double ax = c.top_m.x_m - c.bottom_m.x_m, ay = c.top_m.y_m - c.bottom_m.y_m,
               az = c.top_m.z_m - c.bottom_m.z_m;
  const double px = p.x_m - c.bottom_m.x_m, py = p.y_m - c.bottom_m.y_m,
               pz = p.z_m - c.bottom_m.z_m;
  const double length2 = ax * ax + ay * ay + az * az;
  if (!(length2 > 0.0)) return std::hypot(px, py);
  // |p x a| / |a|
  const double cx = py * az - pz * ay, cy = pz * ax - px * az, cz = px * ay - py * ax;
  return std::sqrt((cx * cx + cy * cy + cz * cz) / length2);
}

Point3d axis_at_height(const BandCylinder& c, double z_m) {
  const double dz = c.top_m.z_m - c.bottom_m.z_m;
  if (!(std::abs(dz) > 0.0)) return {c.bottom_m.x_m, c.bottom_m.y_m, z_m};
  const double t = (z_m - c.bottom_m.z_m) / dz;
  return {c.bottom_m.x_m + t * (c.top_m.x_m - c.bottom_m.x_m),
          c.bottom_m.y_m + t * (c.top_m.y_m - c.bottom_m.y_m), z_m};
}

double fitness_paper_eq1(std::span<const Point3f> points, const BandCylinder& c) {
  std::uint64_t within_outer = 0, within_inner = 0;
  const double outer = 1.2 * c.radius_m, inner = 0.5 * c.radius_m;
  for (const Point3f& p : points) {
    const double d = distance_to_axis_m(p, c);
    within_outer += d <= outer ? 1 : 0;
    within_inner += d <= inner ? 1 : 0;
  }
  if (within_outer == 0) return 0.0;
  if (within_inner == 0) return std::numeric_limits<double>::infinity();
  return static_cast<double>(within_outer) / static_cast<double>(within_inner);
}

double fitness_surface_share(std::span<const Point3f> points, const BandCylinder& c) {
  std::uint64_t inside = 0, near_surface = 0;
  for (const Point3f& p : points) {
    const double d = distance_to_axis_m(p, c);
    if (d > 1.1 * c.radius_m) continue;
    ++inside;
    near_surface += std::abs(d - c.radius_m) <= 0.1 * c.radius_m ? 1 : 0;
  }
  return inside == 0 ? 0.0 : static_cast<double>(near_surface) / static_cast<double>(inside);
}

double cylinder_fitness(std::span<const Point3f> points, const BandCylinder& c,
                        FitnessScore score) {
  return score == FitnessScore::kPaperEq1 ? fitness_paper_eq1(points, c)
                                          : fitness_surface_share(points, c);
}

bool fitness_passes(double fitness, const SegmentationConfig& config) {
  return config.fitness == FitnessScore::kPaperEq1 ? fitness > config.min_fitness
                                                   : fitness >= kMinPublishedSurfaceShare;
}

BandCylinderFitter::BandCylinderFitter(const SegmentationConfig& config,
                                       std::size_t max_cluster_points)
    : config_(config), slice_(max_cluster_points) {}

CylinderFit BandCylinderFitter::fit(std::span<const Point3f> cluster, CircleFitter& fitter) {
  CylinderFit out;
  float min_z = std::numeric_limits<float>::infinity(), max_z = -min_z;
  for (const Point3f& p : cluster) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m)) continue;
    min_z = std::min(min_z, p.z_m);
    max_z = std::max(max_z, p.z_m);
  }
  const double thickness = config_.cylinder_slice_thickness_m;
  // The two slices must not be one: the cluster spans at least two slice thicknesses.
  if (!(static_cast<double>(max_z) - static_cast<double>(min_z) >= 2.0 * thickness)) {
    out.reject = CylinderReject::kTooFewPoints;
    return out;
  }
  Circle circles[2];
  const double lows[2] = {static_cast<double>(min_z), static_cast<double>(max_z) - thickness};
  for (int s = 0; s < 2; ++s) {
    slice_.clear();
    bool truncated = false;
    for (const Point3f& p : cluster) {
      if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m)) continue;
      if (p.z_m >= lows[s] && p.z_m <= lows[s] + thickness) {
        if (!slice_.try_push_back(Point2f{p.x_m, p.y_m})) truncated = true;
      }
    }
    truncated_slices_ += truncated ? 1 : 0;
    if (slice_.size() < 3) {
      out.reject = CylinderReject::kTooFewPoints;
      return out;
    }
    const CircleFitResult result =
        fitter.fit(slice_.span(), CircleWindow{}, config_.min_radius_m, config_.max_radius_m);
    if (!result.found) {
      out.reject = s == 0 ? CylinderReject::kNoBottomCircle : CylinderReject::kNoTopCircle;
      return out;
    }
    if (config_.min_arc_deg > 0.0 &&
        widest_arc_deg(slice_.span(), result.circle) < config_.min_arc_deg) {
      out.reject = CylinderReject::kArc;
      return out;
    }
    circles[s] = result.circle;
  }
  BandCylinder& c = out.cylinder;
  c.bottom_m = {circles[0].cx_m, circles[0].cy_m, lows[0] + 0.5 * thickness};
  c.top_m = {circles[1].cx_m, circles[1].cy_m, lows[1] + 0.5 * thickness};
  c.radius_m = 0.5 * (circles[0].r_m + circles[1].r_m);
  const double horizontal = std::hypot(c.top_m.x_m - c.bottom_m.x_m, c.top_m.y_m - c.bottom_m.y_m);
  c.tilt_deg = std::atan2(horizontal, c.top_m.z_m - c.bottom_m.z_m) * 180.0 / std::numbers::pi;
  if (c.radius_m < config_.min_radius_m || c.radius_m > config_.max_radius_m) {
    out.reject = CylinderReject::kRadius;
    return out;
  }
  if (c.tilt_deg > config_.max_tilt_deg) {
    out.reject = CylinderReject::kTilt;
    return out;
  }
  out.fitness = cylinder_fitness(cluster, c, config_.fitness);
  if (!fitness_passes(out.fitness, config_)) out.reject = CylinderReject::kFitness;
  return out;
}

}  // namespace sylva
