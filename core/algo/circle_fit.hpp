// Circles in the horizontal plane: the types every circle fitter shares, the fitter interface,
// and Bullock's explicit least-squares fit (Bullock 2006), free and fixed radius.
//
// The robust fitters (RHT, Hough, RANSAC, RANSAC*) implement CircleFitter in their own files; the
// reconstruction picks one by configuration (ReconstructionConfig::fitter). A fitter is called once
// per slice (a batch), so the interface is virtual; inside, everything is templates and flat
// arrays.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <span>

namespace sylva {

/// A point of a horizontal slice, metres.
struct Point2f {
  float x_m = 0.0f;
  float y_m = 0.0f;
};

/// The length of (dx, dy) in metres. std::hypot guards against an overflow that metre
/// coordinates never reach, at several times the cost, in the hottest loops of the circle fits.
inline double radial_distance(double dx, double dy) { return std::sqrt(dx * dx + dy * dy); }

struct Circle {
  double cx_m = 0.0;
  double cy_m = 0.0;
  double r_m = 0.0;
};

/// An optional search window around a previous circle (the stem's slice below).
struct CircleWindow {
  bool active = false;
  Circle previous{};
  double max_centre_step_m = 0.1;  ///< the centre may move this far from previous
  double radius_low = 0.9;         ///< radius in [radius_low, radius_high] x previous.r_m
  double radius_high = 1.05;
};

struct CircleFitResult {
  bool found = false;
  Circle circle{};
  std::uint32_t support = 0;  ///< points the fitter counted for this circle (votes or inliers)
};

/// A robust circle fitter. Configured (and its buffers sized) at construction; fit() allocates
/// nothing. Deterministic: the same reseed() value and input give the same circle.
class CircleFitter {
 public:
  virtual ~CircleFitter() = default;
  /// Fits one circle with radius in [min_radius_m, max_radius_m] (and inside `window` if active).
  virtual CircleFitResult fit(std::span<const Point2f> points, const CircleWindow& window,
                              double min_radius_m, double max_radius_m) = 0;
  /// Restarts the fitter's random sequence (per tree, so results do not depend on order).
  virtual void reseed(std::uint64_t seed) = 0;
};

/// Bullock's explicit algebraic least-squares circle; nullopt for fewer than 3 points or
/// collinear points.
std::optional<Circle> fit_circle_bullock(std::span<const Point2f> points);
/// Least-squares centre for a given radius (Gauss-Newton from `initial`); nullopt if it diverges.
std::optional<Circle> fit_circle_bullock_fixed_radius(std::span<const Point2f> points,
                                                      double radius_m, const Circle& initial);

/// Plain Bullock fit behind the CircleFitter interface: no outlier rejection (a baseline).
class BullockFitter final : public CircleFitter {
 public:
  CircleFitResult fit(std::span<const Point2f> points, const CircleWindow& window,
                      double min_radius_m, double max_radius_m) override;
  void reseed(std::uint64_t) override {}
};

}  // namespace sylva
