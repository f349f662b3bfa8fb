// Single-tree stem reconstruction: slicing, NMS initialisation, windowed tracking, Hyyppä
// alignment, trimmed Bullock fit, frustum stack and traits.
#include "core/stem/stem_reconstruction.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>

#include "core/algo/circle_common.hpp"

namespace sylva {

namespace {

/// The first trimming band around the fitter's circle, as a fraction of its radius: wide enough
/// to keep the whole bark when the fitter's centre is off by a few centimetres, narrow enough to
/// drop most branch and twig points, which sit farther out.
constexpr double kInitialBandFraction = 0.3;
/// Narrowest trimming band, m: bark roughness and sensor noise are of this order.
constexpr double kMinBand_m = 0.01;
/// The band is this many RMS residuals of the previous inliers.
constexpr double kBandSigmas = 3.0;
constexpr int kMaxTrimIterations = 20;
/// Fewest points for a slice circle (Bullock needs 3; a few more make it meaningful).
constexpr std::uint32_t kMinSlicePoints = 5;
/// Slices fitted without a window before the NMS picks the initial circle (paper: three).
constexpr std::uint32_t kInitialCandidates = 3;
/// Points within this share of the radius of the circle count towards a slice's score.
constexpr double kScoreBandFraction = 0.1;
/// The axis line needs this many circles to be meaningful.
constexpr std::size_t kMinCirclesForAxis = 4;
/// Slack of the gate around the window (noise, bark), at least kMinBand_m.
constexpr double kGateSlackFraction = 0.1;
/// The silhouette test's directions over 180 degrees, and the share of points it ignores at each
/// end of an extent.
constexpr int kSilhouetteDirections = 8;
constexpr double kSilhouetteTrimFraction = 0.05;

/// Fitted slices nearest to the one being fitted that give the axis slope.
constexpr std::size_t kAxisCircles = 4;
/// Two slice circles can be one stem when their radii are within this factor (a metre of taper
/// is a few per cent; a circle fitted to a root flare, undergrowth or a misregistered blob is
/// off by more).
constexpr double kSameStemRadiusRatio = 1.25;

double distance_to(const Point2f& p, const Circle& c) {
  return radial_distance(static_cast<double>(p.x_m) - c.cx_m, static_cast<double>(p.y_m) - c.cy_m);
}

/// The least-squares slope of the axis through `circles` (x and y against z), its magnitude
/// clamped to `max_tan`; nullopt with fewer than two distinct heights.
std::optional<StemAxisSlope> least_squares_slope(std::span<const StemCircle> circles,
                                                 double max_tan) {
  if (circles.size() < 2) return std::nullopt;
  double zm = 0.0, xm = 0.0, ym = 0.0;
  for (const StemCircle& c : circles) {
    zm += c.z_m;
    xm += c.x_m;
    ym += c.y_m;
  }
  const auto n = static_cast<double>(circles.size());
  zm /= n;
  xm /= n;
  ym /= n;
  double szz = 0.0, szx = 0.0, szy = 0.0;
  for (const StemCircle& c : circles) {
    szz += (c.z_m - zm) * (c.z_m - zm);
    szx += (c.z_m - zm) * (c.x_m - xm);
    szy += (c.z_m - zm) * (c.y_m - ym);
  }
  if (!(szz > 1e-6)) return std::nullopt;
  StemAxisSlope slope{szx / szz, szy / szz};
  const double magnitude = std::hypot(slope.tx, slope.ty);
  if (magnitude > max_tan) {
    const double f = magnitude > 0.0 ? max_tan / magnitude : 0.0;
    slope.tx *= f;
    slope.ty *= f;
  }
  return slope;
}

/// The least-squares slope of the kAxisCircles circles nearest to height z_m.
std::optional<StemAxisSlope> slope_nearest(std::span<const StemCircle> circles, double z_m,
                                           double max_tan) {
  std::array<StemCircle, kAxisCircles> near{};
  std::size_t n = 0;
  const auto gap = [z_m](const StemCircle& c) { return std::abs(c.z_m - z_m); };
  for (const StemCircle& c : circles) {
    if (n < near.size()) {
      near[n++] = c;
      continue;
    }
    StemCircle* farthest = std::max_element(
        near.begin(), near.end(), [&](const auto& a, const auto& b) { return gap(a) < gap(b); });
    if (gap(c) < gap(*farthest)) *farthest = c;
  }
  return least_squares_slope(std::span<const StemCircle>(near.data(), n), max_tan);
}

/// `c` moved along the axis slope by dz_m of height.
Circle along_axis(const Circle& c, StemAxisSlope slope, double dz_m) {
  return {c.cx_m + slope.tx * dz_m, c.cy_m + slope.ty * dz_m, c.r_m};
}

/// The frame of the slice at height z_m through the axis point (ox, oy) with slope `slope`.
StemSliceFrame slice_frame(double z_m, double ox_m, double oy_m, StemAxisSlope slope) {
  StemSliceFrame f;
  f.z_m = z_m;
  f.ox_m = ox_m;
  f.oy_m = oy_m;
  f.slope = slope;
  const double t = std::hypot(slope.tx, slope.ty);
  if (t > 0.0) {
    f.ux = slope.tx / t;
    f.uy = slope.ty / t;
    f.squeeze = 1.0 / std::sqrt(1.0 + t * t);
  }
  return f;
}

Point2f to_slice(const StemSliceFrame& f, const Point3f& p) {
  const double dz = static_cast<double>(p.z_m) - f.z_m;
  double dx = static_cast<double>(p.x_m) - f.ox_m - dz * f.slope.tx;
  double dy = static_cast<double>(p.y_m) - f.oy_m - dz * f.slope.ty;
  const double along = (1.0 - f.squeeze) * (dx * f.ux + dy * f.uy);
  dx -= along * f.ux;
  dy -= along * f.uy;
  return {static_cast<float>(f.ox_m + dx), static_cast<float>(f.oy_m + dy)};
}

/// A circle of the slice's plane with its centre back in the map frame (its radius is the
/// stem's, perpendicular to the axis).
Circle to_map(const StemSliceFrame& f, const Circle& c) {
  double dx = c.cx_m - f.ox_m, dy = c.cy_m - f.oy_m;
  const double along = (1.0 / f.squeeze - 1.0) * (dx * f.ux + dy * f.uy);
  dx += along * f.ux;
  dy += along * f.uy;
  return {f.ox_m + dx, f.oy_m + dy, c.r_m};
}

/// The window for slice steps `steps` away from the circle `previous` (upward when going_up).
CircleWindow window_from(const Circle& previous, std::uint32_t steps, bool going_up,
                         const ReconstructionConfig& config) {
  CircleWindow window;
  window.active = true;
  window.previous = previous;
  const double n = static_cast<double>(steps);
  window.max_centre_step_m = config.max_centre_step_m * n;
  const double low = std::pow(config.radius_window_low, n);
  const double high = std::pow(config.radius_window_high, n);
  // Going down the stem the radius grows: the window is the upward one inverted.
  window.radius_low = going_up ? low : 1.0 / high;
  window.radius_high = going_up ? high : 1.0 / low;
  return window;
}

bool inside_window(const Circle& c, const CircleWindow& window) {
  if (!window.active) return true;
  const double step = std::hypot(c.cx_m - window.previous.cx_m, c.cy_m - window.previous.cy_m);
  return step <= window.max_centre_step_m && c.r_m >= window.radius_low * window.previous.r_m &&
         c.r_m <= window.radius_high * window.previous.r_m;
}

/// How far from the tree a known terrain node may be to stand in for the terrain under it, m.
constexpr double kTerrainSearch_m = 3.0;

/// Height of the known grid node nearest to (x, y) within `radius_m`; nullopt if none.
std::optional<double> nearest_known_height(const TerrainGrid& grid, double x_m, double y_m,
                                           double radius_m) {
  if (grid.empty() || !(grid.resolution_m > 0.0)) return std::nullopt;
  const double gx = (x_m - grid.origin_x_m) / grid.resolution_m;
  const double gy = (y_m - grid.origin_y_m) / grid.resolution_m;
  const double reach = radius_m / grid.resolution_m;
  const auto clamp_index = [](double v, std::uint32_t n) {
    return static_cast<std::uint32_t>(std::clamp(v, 0.0, static_cast<double>(n - 1)));
  };
  const std::uint32_t x0 = clamp_index(std::floor(gx - reach), grid.nx);
  const std::uint32_t x1 = clamp_index(std::ceil(gx + reach), grid.nx);
  const std::uint32_t y0 = clamp_index(std::floor(gy - reach), grid.ny);
  const std::uint32_t y1 = clamp_index(std::ceil(gy + reach), grid.ny);
  double best = radius_m * radius_m;
  std::optional<double> height;
  for (std::uint32_t iy = y0; iy <= y1; ++iy) {
    for (std::uint32_t ix = x0; ix <= x1; ++ix) {
      const float h = grid.node(ix, iy);
      if (!std::isfinite(h)) continue;
      const double dx = grid.origin_x_m + grid.resolution_m * ix - x_m;
      const double dy = grid.origin_y_m + grid.resolution_m * iy - y_m;
      if (dx * dx + dy * dy <= best) {
        best = dx * dx + dy * dy;
        height = h;
      }
    }
  }
  return height;
}

}  // namespace

StemReconstructor::StemReconstructor(const ReconstructionConfig& config,
                                     const SegmentationConfig& segmentation,
                                     const StemCapacity& capacity)
    : config_(config),
      min_radius_m_(segmentation.min_radius_m),
      max_lean_tan_(
          std::tan(std::clamp(config.max_lean_deg, 0.0, 89.0) * std::numbers::pi / 180.0)),
      max_radius_m_(segmentation.max_radius_m),
      capacity_(capacity),
      slice_points_(capacity.max_slice_points),
      inliers_(capacity.max_slice_points),
      projections_(capacity.max_slice_points),
      cluster_slices_(capacity.max_clusters),
      fits_(capacity.max_slices),
      circles_(capacity.max_slices + 1),  // + the breast-height slice
      stem_(capacity.max_slices + 1),
      curve_(capacity.max_slices + 1),
      canopy_(capacity.max_canopy_points) {}

void StemReconstructor::collect_slice(std::span<const std::span<const Point3f>> clusters,
                                      const StemSliceFrame& frame, const CircleWindow& window) {
  const double z_centre_m = frame.z_m;
  slice_points_.clear();
  cluster_slices_.clear();
  const double half = 0.5 * config_.slice_thickness_m;
  // With a window, no admissible circle reaches points outside this annulus around the previous
  // centre, so dropping them loses no inlier and keeps branches away from the fitter.
  double inner_m = 0.0, outer_m = std::numeric_limits<double>::infinity();
  if (window.active) {
    const double r = window.previous.r_m;
    const double slack = std::max(kMinBand_m, kGateSlackFraction * r);
    outer_m = window.radius_high * r + window.max_centre_step_m + slack;
    inner_m = std::max(0.0, window.radius_low * r - window.max_centre_step_m - slack);
  }
  for (const auto& cluster : clusters) {
    ClusterSlice slice;
    slice.begin = static_cast<std::uint32_t>(slice_points_.size());
    for (const Point3f& p : cluster) {
      if (!(std::abs(static_cast<double>(p.z_m) - z_centre_m) <= half)) continue;  // NaN too
      const Point2f q = to_slice(frame, p);
      if (window.active) {
        const double d = distance_to(q, window.previous);
        if (d < inner_m || d > outer_m) continue;
      }
      if (!slice_points_.try_push_back(q)) ++slice_points_dropped_;
    }
    slice.end = static_cast<std::uint32_t>(slice_points_.size());
    (void)cluster_slices_.try_push_back(slice);
  }
}

bool StemReconstructor::wide_enough(std::span<const Point2f> points, const Circle& circle) {
  if (!(config_.min_silhouette_fraction > 0.0) || points.size() < 2) return true;
  // The widest extent of the points over kSilhouetteDirections directions (within cos(pi/16) of
  // the true width), each trimmed by kSilhouetteTrimFraction at both ends (a stray twig point).
  const std::size_t n = points.size();
  const auto lo = static_cast<std::size_t>(kSilhouetteTrimFraction * static_cast<double>(n - 1));
  const std::size_t hi = n - 1 - lo;
  double widest = 0.0;
  for (int k = 0; k < kSilhouetteDirections; ++k) {
    const double angle = std::numbers::pi * k / kSilhouetteDirections;
    const auto ca = static_cast<float>(std::cos(angle));
    const auto sa = static_cast<float>(std::sin(angle));
    projections_.clear();
    for (const Point2f& p : points) (void)projections_.try_push_back(ca * p.x_m + sa * p.y_m);
    float* b = projections_.data();
    std::nth_element(b, b + lo, b + n);
    const float low = b[lo];
    std::nth_element(b + lo, b + hi, b + n);  // everything before lo is <= low already
    widest = std::max(widest, static_cast<double>(b[hi] - low));
  }
  return widest >= config_.min_silhouette_fraction * 2.0 * circle.r_m;
}

StemReconstructor::SliceFit StemReconstructor::fit_slice(const StemSliceFrame& frame,
                                                         const CircleWindow& window,
                                                         CircleFitter& fitter) {
  // Per cluster: the configured robust fitter.
  double weight_sum = 0.0, cx = 0.0, cy = 0.0, r = 0.0;
  for (ClusterSlice& slice : cluster_slices_) {
    const std::uint32_t count = slice.end - slice.begin;
    if (count < kMinSlicePoints) continue;
    const std::span<const Point2f> points(slice_points_.data() + slice.begin, count);
    const CircleFitResult result = fitter.fit(points, window, min_radius_m_, max_radius_m_);
    if (!result.found) continue;
    if (!wide_enough(points, result.circle)) continue;
    if (config_.min_arc_deg > 0.0 && widest_arc_deg(points, result.circle) < config_.min_arc_deg) {
      continue;
    }
    slice.found = true;
    slice.circle = result.circle;
    const double w = static_cast<double>(count);
    weight_sum += w;
    cx += w * result.circle.cx_m;
    cy += w * result.circle.cy_m;
    r += w * result.circle.r_m;
  }
  bool from_previous = false;
  if (!(weight_sum > 0.0)) {
    // The fitter found nothing inside the window (plain least squares is pulled off the stem by
    // branches): trim from the previous slice's circle instead. The final circle must still fall
    // inside the window, so this can only continue a stem, never jump to something else.
    if (!window.active) return {};
    for (ClusterSlice& slice : cluster_slices_) {
      if (slice.end - slice.begin < kMinSlicePoints) continue;
      slice.found = true;
      slice.circle = window.previous;
      weight_sum += 1.0;
    }
    if (!(weight_sum > 0.0)) return {};
    cx = window.previous.cx_m * weight_sum;
    cy = window.previous.cy_m * weight_sum;
    r = window.previous.r_m * weight_sum;
    from_previous = true;
  }
  const Circle reference{cx / weight_sum, cy / weight_sum, r / weight_sum};
  // Hyyppä et al. 2020: translate each cluster's slice so that its circle centre lands on the
  // common one, and merge (compacting in place: the write index never passes the read index).
  std::uint32_t merged = 0;
  for (const ClusterSlice& slice : cluster_slices_) {
    if (!slice.found) continue;
    const auto dx = static_cast<float>(reference.cx_m - slice.circle.cx_m);
    const auto dy = static_cast<float>(reference.cy_m - slice.circle.cy_m);
    for (std::uint32_t i = slice.begin; i < slice.end; ++i) {
      slice_points_[merged++] = Point2f{slice_points_[i].x_m + dx, slice_points_[i].y_m + dy};
    }
  }
  slice_points_.truncate(merged);
  SliceFit fit = trimmed_bullock(reference);
  if (fit.found && (fit.circle.r_m < min_radius_m_ || fit.circle.r_m > max_radius_m_ ||
                    !inside_window(fit.circle, window))) {
    fit.found = false;
  }
  fit.from_previous = fit.found && from_previous;
  fit.circle = to_map(frame, fit.circle);
  fit.z_m = frame.z_m;
  return fit;
}

std::optional<StemAxisSlope> StemReconstructor::slope_near(std::size_t k, bool below) const {
  std::array<StemCircle, kAxisCircles> near{};
  std::size_t n = 0;
  if (below) {
    for (std::size_t i = k; i-- > 0 && n < kAxisCircles;) {
      if (fits_[i].found) near[n++] = {fits_[i].circle.cx_m, fits_[i].circle.cy_m, fits_[i].z_m, 0};
    }
  } else {
    for (std::size_t i = k + 1; i < fits_.size() && n < kAxisCircles; ++i) {
      if (fits_[i].found) near[n++] = {fits_[i].circle.cx_m, fits_[i].circle.cy_m, fits_[i].z_m, 0};
    }
  }
  return least_squares_slope(std::span<const StemCircle>(near.data(), n), max_lean_tan_);
}

bool StemReconstructor::same_stem(const SliceFit& a, const SliceFit& b) const {
  // Centres within the steepest admissible lean (plus one window step), radii within
  // kSameStemRadiusRatio.
  const double reach = max_lean_tan_ * std::abs(a.z_m - b.z_m) + config_.max_centre_step_m;
  if (std::hypot(a.circle.cx_m - b.circle.cx_m, a.circle.cy_m - b.circle.cy_m) > reach) {
    return false;
  }
  const double ratio = a.circle.r_m / b.circle.r_m;
  return ratio <= kSameStemRadiusRatio && ratio >= 1.0 / kSameStemRadiusRatio;
}

std::optional<StemAxisSlope> StemReconstructor::initial_slope(std::size_t anchor,
                                                              std::size_t highest_tried) const {
  std::array<StemCircle, kInitialCandidates + kAxisCircles> same{};
  std::size_t n = 0;
  for (std::size_t i = 0; i <= highest_tried && i < fits_.size() && n < same.size(); ++i) {
    if (!fits_[i].found || !same_stem(fits_[i], fits_[anchor])) continue;
    const Circle& c = fits_[i].circle;
    same[n++] = {c.cx_m, c.cy_m, fits_[i].z_m, c.r_m};
  }
  return least_squares_slope(std::span<const StemCircle>(same.data(), n), max_lean_tan_);
}

StemReconstructor::SliceFit StemReconstructor::track_slice(
    std::span<const std::span<const Point3f>> clusters, std::size_t k, std::size_t last, double z_m,
    const std::optional<StemAxisSlope>& first_slope, CircleFitter& fitter) {
  // The window follows the axis: its centre is the last circle moved along the slope of the
  // fitted circles on the side already tracked (a leaning stem steps farther per slice than
  // max_centre_step_m).
  const bool going_up = k > last;
  const double dz = z_m - fits_[last].z_m;
  std::optional<StemAxisSlope> known = slope_near(k, going_up);
  if (!known) known = first_slope;
  const StemAxisSlope slope = known.value_or(StemAxisSlope{});
  const Circle predicted = along_axis(fits_[last].circle, slope, dz);
  const auto steps = static_cast<std::uint32_t>(going_up ? k - last : last - k);
  CircleWindow window = window_from(predicted, steps, going_up, config_);
  // Nothing tells the lean yet (one circle): the window reaches the steepest admissible one.
  if (!known) window.max_centre_step_m += max_lean_tan_ * std::abs(dz);
  const StemSliceFrame frame = slice_frame(z_m, predicted.cx_m, predicted.cy_m, slope);
  collect_slice(clusters, frame, window);
  return fit_slice(frame, window, fitter);
}

StemReconstructor::SliceFit StemReconstructor::trimmed_bullock(const Circle& initial) {
  SliceFit fit;
  Circle circle = initial;
  double band = kInitialBandFraction * circle.r_m;
  std::size_t previous_inliers = 0;
  for (int iteration = 0; iteration < kMaxTrimIterations; ++iteration) {
    inliers_.clear();
    for (const Point2f& p : slice_points_) {
      if (std::abs(distance_to(p, circle) - circle.r_m) <= band) (void)inliers_.try_push_back(p);
    }
    if (inliers_.size() < kMinSlicePoints) return {};
    const auto refit = fit_circle_bullock(inliers_.span());
    if (!refit) return {};
    double sum_sq = 0.0;
    for (const Point2f& p : inliers_) {
      const double e = distance_to(p, *refit) - refit->r_m;
      sum_sq += e * e;
    }
    const double rms = std::sqrt(sum_sq / static_cast<double>(inliers_.size()));
    const double moved = std::hypot(refit->cx_m - circle.cx_m, refit->cy_m - circle.cy_m) +
                         std::abs(refit->r_m - circle.r_m);
    circle = *refit;
    fit.sum_sq_residual_m2 = sum_sq;
    fit.inliers = static_cast<std::uint32_t>(inliers_.size());
    band = std::clamp(kBandSigmas * rms, kMinBand_m,
                      std::max(kMinBand_m, kInitialBandFraction * circle.r_m));
    if (moved < 1e-7 && inliers_.size() == previous_inliers) break;
    previous_inliers = inliers_.size();
  }
  // The robust fitter's circle is trusted over the least-squares refinement where they disagree:
  // a partial arc (one side of a stem, or two payloads' walls a few centimetres apart) lets the
  // trimmed fit walk away along the arc's normal, shrinking or growing the circle as it goes.
  const double drift_m = std::hypot(circle.cx_m - initial.cx_m, circle.cy_m - initial.cy_m);
  if (drift_m >
          std::max(config_.refine_max_drift_m, config_.refine_max_drift_fraction * initial.r_m) ||
      std::abs(circle.r_m - initial.r_m) >
          config_.refine_max_drift_fraction * initial.r_m + kMinBand_m) {
    circle = initial;
    ++refinements_rejected_;
  }
  fit.found = true;
  fit.circle = circle;
  const double score_band = std::max(kMinBand_m, kScoreBandFraction * circle.r_m);
  std::uint32_t near = 0;
  for (const Point2f& p : slice_points_) {
    if (std::abs(distance_to(p, circle) - circle.r_m) <= score_band) ++near;
  }
  fit.score = slice_points_.empty()
                  ? 0.0
                  : static_cast<double>(near) / static_cast<double>(slice_points_.size());
  return fit;
}

std::uint32_t StemReconstructor::drop_circles_off_axis() {
  const std::size_t n = circles_.size();
  if (n < kMinCirclesForAxis) return 0;
  // The stem axis is nearly straight (lean plus a sweep of centimetres): the line through two
  // circles that most others lie close to. Exhaustive over pairs (a stack has tens of circles).
  const auto tolerance = [this](const StemCircle& c) {
    return std::max(config_.axis_tolerance_min_m, config_.axis_tolerance_fraction * c.r_m);
  };
  const auto off_line = [](const StemCircle& a, const StemCircle& b, const StemCircle& c) {
    const double t = (c.z_m - a.z_m) / (b.z_m - a.z_m);
    const double x = a.x_m + t * (b.x_m - a.x_m), y = a.y_m + t * (b.y_m - a.y_m);
    return std::hypot(c.x_m - x, c.y_m - y);
  };
  std::size_t best_i = 0, best_j = 1, best_count = 0;
  double best_sum = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      if (!(circles_[j].z_m - circles_[i].z_m > 1e-6)) continue;
      std::size_t count = 0;
      double sum = 0.0;
      for (std::size_t k = 0; k < n; ++k) {
        const double d = off_line(circles_[i], circles_[j], circles_[k]);
        if (d <= tolerance(circles_[k])) {
          ++count;
          sum += d;
        }
      }
      if (count > best_count || (count == best_count && sum < best_sum)) {
        best_count = count;
        best_sum = sum;
        best_i = i;
        best_j = j;
      }
    }
  }
  if (best_count < 2) return 0;
  const StemCircle a = circles_[best_i], b = circles_[best_j];
  std::size_t write = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (off_line(a, b, circles_[k]) > tolerance(circles_[k])) continue;
    circles_[write++] = circles_[k];
  }
  circles_.truncate(write);
  return static_cast<std::uint32_t>(n - write);
}

bool StemReconstructor::fit_breast_height_slice(std::span<const std::span<const Point3f>> clusters,
                                                double z_m, CircleFitter& fitter) {
  const auto guide = stem_.centre_at(z_m);
  if (!guide) return false;
  // The nearest circle of the stack gives the radius the window is centred on.
  const StemCircle* nearest = &circles_[0];
  for (const StemCircle& c : circles_) {
    if (std::abs(c.z_m - z_m) < std::abs(nearest->z_m - z_m)) nearest = &c;
  }
  const double gap_m = std::abs(nearest->z_m - z_m);
  const auto steps = static_cast<std::uint32_t>(
      std::max(1.0, std::ceil(gap_m / std::max(1e-3, config_.slice_spacing_m))));
  CircleWindow window;
  window.active = true;
  window.previous = Circle{guide->x_m, guide->y_m, nearest->r_m};
  window.max_centre_step_m = config_.max_centre_step_m * steps;
  // Up or down from the nearest circle: either direction's radius change is admissible.
  window.radius_low = std::pow(config_.radius_window_low, steps);
  window.radius_high = 1.0 / window.radius_low;
  const StemAxisSlope slope =
      slope_nearest(circles_.span(), z_m, max_lean_tan_).value_or(StemAxisSlope{});
  const StemSliceFrame frame = slice_frame(z_m, guide->x_m, guide->y_m, slope);
  collect_slice(clusters, frame, window);
  const SliceFit fit = fit_slice(frame, window, fitter);
  if (!fit.found) return false;
  // The regular slice that overlaps breast height gives way to it (one circle per height).
  const double half = 0.5 * config_.slice_thickness_m;
  std::size_t write = 0;
  for (std::size_t i = 0; i < circles_.size(); ++i) {
    if (std::abs(circles_[i].z_m - z_m) < half) continue;
    circles_[write++] = circles_[i];
  }
  circles_.truncate(write);
  const StemCircle dbh_circle{fit.circle.cx_m, fit.circle.cy_m, z_m, fit.circle.r_m};
  if (!circles_.try_push_back(dbh_circle)) return false;
  breast_height_radius_m_ = fit.circle.r_m;
  std::sort(circles_.begin(), circles_.end(),
            [](const StemCircle& a, const StemCircle& b) { return a.z_m < b.z_m; });
  return true;
}

Status StemReconstructor::reconstruct(std::span<const std::span<const Point3f>> clusters,
                                      const TerrainRef& terrain, CircleFitter& fitter,
                                      const Circle& prior) {
  return to_status(attempt(clusters, terrain, fitter, prior), clusters.size());
}

Status StemReconstructor::reconstruct(std::span<const std::span<const Point3f>> clusters,
                                      const TerrainRef& terrain, CircleFitter& fitter) {
  return to_status(attempt(clusters, terrain, fitter), clusters.size());
}

StemFailure StemReconstructor::attempt(std::span<const std::span<const Point3f>> clusters,
                                       const TerrainRef& terrain, CircleFitter& fitter,
                                       const Circle& prior) {
  prior_ = prior;
  has_prior_ = prior.r_m > 0.0;
  const StemFailure f = attempt(clusters, terrain, fitter);
  has_prior_ = false;
  return f;
}

Status StemReconstructor::to_status(StemFailure failure, std::size_t clusters) {
  switch (failure) {
    case StemFailure::kNone:
      return ok_status();
    case StemFailure::kNoClusters:
      return fail(ErrorCode::kInvalidArgument, "stem: a tree without clusters");
    case StemFailure::kTooManyClusters:
      return fail(ErrorCode::kCapacity, "stem: " + std::to_string(clusters) +
                                            " clusters, capacity " +
                                            std::to_string(capacity_.max_clusters));
    case StemFailure::kNoFinitePoints:
      return fail(ErrorCode::kInvalidArgument, "stem: no finite points");
    case StemFailure::kNoTerrain:
      return fail(ErrorCode::kNotFound, "stem: terrain unknown under the tree");
    case StemFailure::kNoCircle:
      return fail(ErrorCode::kNotFound, "stem: no circle in the lowest slices");
    case StemFailure::kInternal:
      return fail(ErrorCode::kInternal, "stem: circles out of order");
    case StemFailure::kCanopy:
      return canopy_error_ ? *canopy_error_ : fail(ErrorCode::kInternal, "stem: canopy hull");
  }
  return fail(ErrorCode::kInternal, "stem: unknown failure");
}

StemFailure StemReconstructor::attempt(std::span<const std::span<const Point3f>> clusters,
                                       const TerrainRef& terrain, CircleFitter& fitter) {
  traits_ = TreeTraits{};
  stem_.clear();
  curve_.clear();
  circles_.clear();
  fits_.clear();
  canopy_.clear();
  slice_points_dropped_ = 0;
  refinements_rejected_ = 0;
  if (clusters.empty()) return StemFailure::kNoClusters;
  if (clusters.size() > capacity_.max_clusters) return StemFailure::kTooManyClusters;
  // The tree's lowest part locates the terrain under it.
  double min_z = std::numeric_limits<double>::infinity(), max_z = -min_z;
  for (const auto& cluster : clusters) {
    for (const Point3f& p : cluster) {
      if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m)) continue;
      min_z = std::min(min_z, static_cast<double>(p.z_m));
      max_z = std::max(max_z, static_cast<double>(p.z_m));
    }
  }
  if (!std::isfinite(min_z)) return StemFailure::kNoFinitePoints;
  double sx = 0.0, sy = 0.0, sn = 0.0;
  constexpr double kBaseBand_m = 2.0;  // points this close to the lowest one guess the stem's XY
  for (const auto& cluster : clusters) {
    for (const Point3f& p : cluster) {
      if (std::isfinite(p.x_m) && std::isfinite(p.y_m) && p.z_m <= min_z + kBaseBand_m) {
        sx += p.x_m;
        sy += p.y_m;
        sn += 1.0;
      }
    }
  }
  auto ground = terrain.height_at(sx / sn, sy / sn);
  if (!ground && terrain.grid != nullptr) {
    // A tree at the edge of the known terrain (a payload's corner): the nearest known node
    // within kTerrainSearch_m stands in, flagged, rather than losing the tree's DBH.
    ground = nearest_known_height(*terrain.grid, sx / sn, sy / sn, kTerrainSearch_m);
    traits_.terrain_from_nearest = ground.has_value();
  }
  if (!ground) return StemFailure::kNoTerrain;
  const double z_ground = *ground;
  const double span_m = max_z - z_ground - config_.first_slice_height_m;
  const std::size_t slice_count =
      span_m < 0.0 ? 1
                   : std::min(capacity_.max_slices,
                              static_cast<std::size_t>(span_m / config_.slice_spacing_m) + 1);
  (void)fits_.try_resize(slice_count);
  const auto slice_z = [&](std::size_t k) {
    return z_ground + config_.first_slice_height_m +
           static_cast<double>(k) * config_.slice_spacing_m;
  };
  std::size_t highest_tried = 0;  // every slice from 0 up to this one was tried

  // Initialisation: unconstrained fits of the lowest slices until three have a circle (or too
  // many fail in a row); the NMS keeps the best-scoring one, the others are refitted in its
  // window below. All candidates describe one stem, so one survives.
  std::uint32_t candidates = 0, misses = 0;
  std::size_t anchor = slice_count;
  std::size_t k = 0;
  CircleWindow initial_window{};
  if (has_prior_) {
    // Generous: the prior is one payload's axis extrapolation at a time, averaged.
    initial_window.active = true;
    initial_window.previous = prior_;
    initial_window.max_centre_step_m = std::max(config_.prior_min_reach_m, prior_.r_m);
    initial_window.radius_low = config_.prior_radius_low;
    initial_window.radius_high = config_.prior_radius_high;
  }
  for (; k < slice_count && candidates < kInitialCandidates; ++k) {
    // No slope is known yet: the initial slices are horizontal.
    const StemSliceFrame frame = slice_frame(slice_z(k), 0.0, 0.0, StemAxisSlope{});
    collect_slice(clusters, frame, initial_window);
    fits_[k] = fit_slice(frame, initial_window, fitter);
    highest_tried = k;
    if (!fits_[k].found) {
      if (++misses >= static_cast<std::uint32_t>(config_.max_slice_failures)) break;
      continue;
    }
    misses = 0;
    ++candidates;
  }
  // NMS over the candidates: the one that most candidates agree with (the same stem), and among
  // those the best score. By score alone a circle too large for the stem wins where its wider
  // band catches misregistered points (on `deciduous` seed 1 a 27 cm stem was tracked as 45 cm
  // from its 0.3 m slice while the two slices above agreed on 26 cm).
  std::uint32_t best_support = 0;
  for (std::size_t i = 0; i <= highest_tried; ++i) {
    if (!fits_[i].found) continue;
    std::uint32_t support = 0;
    for (std::size_t j = 0; j <= highest_tried; ++j) {
      if (fits_[j].found && same_stem(fits_[i], fits_[j])) ++support;
    }
    if (support > best_support ||
        (support == best_support && fits_[i].score > fits_[anchor].score)) {
      best_support = support;
      anchor = i;
    }
  }
  if (anchor == slice_count) {
    traits_.slices_attempted = static_cast<std::uint32_t>(highest_tried + 1);
    return StemFailure::kNoCircle;
  }
  // The candidates that agree with the anchor give the first estimate of the stem's lean.
  const std::optional<StemAxisSlope> first_slope = initial_slope(anchor, highest_tried);
  for (std::size_t i = 0; i < slice_count; ++i) {
    if (i != anchor) fits_[i] = SliceFit{};
  }

  // Upward from the anchor, each slice inside the window of the last accepted one.
  std::size_t last = anchor;
  std::uint32_t failures = 0;
  for (k = anchor + 1; k < slice_count; ++k) {
    fits_[k] = track_slice(clusters, k, last, slice_z(k), first_slope, fitter);
    highest_tried = std::max(highest_tried, k);
    if (fits_[k].found) {
      last = k;
      failures = 0;
    } else if (++failures >= static_cast<std::uint32_t>(config_.max_slice_failures)) {
      break;
    }
  }
  // Downward from the anchor to the first slice.
  last = anchor;
  for (std::size_t below = anchor; below-- > 0;) {
    fits_[below] = track_slice(clusters, below, last, slice_z(below), first_slope, fitter);
    if (fits_[below].found) last = below;
  }

  double sum_sq = 0.0, inlier_total = 0.0;
  for (std::size_t i = 0; i < slice_count; ++i) {
    if (!fits_[i].found) continue;
    const Circle& c = fits_[i].circle;
    (void)circles_.try_push_back(StemCircle{c.cx_m, c.cy_m, slice_z(i), c.r_m});
    if (fits_[i].from_previous) ++traits_.slices_from_previous;
    sum_sq += fits_[i].sum_sq_residual_m2;
    inlier_total += fits_[i].inliers;
  }
  traits_.circles_off_axis = drop_circles_off_axis();
  if (!stem_.assign(circles_.span())) {
    return StemFailure::kInternal;
  }

  // Where the terrain is unknown under the stem axis, the height found under the tree's base
  // stands in (a constant terrain).
  TerrainRef used = terrain;
  auto base = stem_.base(used);
  if (!base) {
    used = TerrainRef{nullptr, z_ground};
    base = stem_.base(used);
  }
  // Breast height gets a slice of its own, centred exactly at dbh_height_m above the terrain
  // under the axis: the regular slices are placed from the terrain under the tree's lowest
  // points, which may differ by centimetres (a slope, the root flare), and the DBH must neither
  // depend on interpolation between circles a metre apart nor be lost when the stack starts a
  // hair above 1.3 m. The window is the stack's circle there (its axis extended below the
  // stack, with the bottom circle's radius).
  if (fit_breast_height_slice(clusters, base->terrain_z_m + config_.dbh_height_m, fitter)) {
    traits_.dbh_from_own_slice = true;
    if (!stem_.assign(circles_.span())) {
      return StemFailure::kInternal;
    }
    base = stem_.base(used);
    if (!base) {
      used = TerrainRef{nullptr, z_ground};
      base = stem_.base(used);
    }
  }
  traits_.x_m = base->x_m;
  traits_.y_m = base->y_m;
  traits_.terrain_z_m = base->terrain_z_m;
  // The breast-height circle was fitted at dbh_height_m above the terrain under the axis; adding
  // it moves the axis, and so the base, by millimetres, which must not turn a stack that starts
  // at that circle (the slices below it failed) into one without a DBH.
  const auto dbh = traits_.dbh_from_own_slice
                       ? std::optional<double>(2.0 * breast_height_radius_m_)
                       : stem_.diameter_above_terrain(used, config_.dbh_height_m);
  traits_.has_dbh = dbh.has_value();
  traits_.dbh_m = dbh.value_or(0.0);
  traits_.stem_height_m = *stem_.height_above_terrain(used);
  traits_.lean_deg = stem_.lean_deg().value_or(0.0);
  traits_.stem_volume_m3 = stem_.volume_m3();
  traits_.tree_height_m = max_z - base->terrain_z_m;
  traits_.clusters = static_cast<std::uint32_t>(clusters.size());
  traits_.slices_attempted = static_cast<std::uint32_t>(highest_tried + 1);
  traits_.slices_fitted = static_cast<std::uint32_t>(circles_.size());
  traits_.fitted_fraction =
      static_cast<double>(circles_.size()) / static_cast<double>(traits_.slices_attempted);
  traits_.residual_rms_m = inlier_total > 0.0 ? std::sqrt(sum_sq / inlier_total) : 0.0;
  traits_.initial_slice = static_cast<std::uint32_t>(anchor);
  traits_.refinements_rejected = refinements_rejected_;
  for (const StemCircle& c : circles_) {
    (void)curve_.try_push_back(StemCurveRow{c.z_m - base->terrain_z_m, c.x_m, c.y_m, 2.0 * c.r_m});
  }

  // Canopy: high enough above the terrain and far enough from the axis (in stem diameters).
  double diameter = traits_.dbh_m;
  if (!traits_.has_dbh) {
    double r_sum = 0.0;
    for (const StemCircle& c : circles_) r_sum += c.r_m;
    diameter = 2.0 * r_sum / static_cast<double>(circles_.size());
  }
  const double min_axis_distance = config_.canopy_axis_distance_diameters * diameter;
  for (const auto& cluster : clusters) {
    for (const Point3f& p : cluster) {
      if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m)) continue;
      const auto ground_here = used.height_at(p.x_m, p.y_m);
      const double z_terrain = ground_here.value_or(base->terrain_z_m);
      if (!(p.z_m - z_terrain > config_.canopy_min_height_m)) continue;
      // Above (below) the stack the axis is taken vertical through the top (bottom) circle:
      // extending the top frustum's lean through a whole crown would be a guess.
      const double z_axis =
          std::clamp(static_cast<double>(p.z_m), circles_[0].z_m, circles_.back().z_m);
      const StemCircle axis = *stem_.centre_at(z_axis);
      if (!(std::hypot(p.x_m - axis.x_m, p.y_m - axis.y_m) > min_axis_distance)) continue;
      if (!canopy_.add_point({p.x_m - base->x_m, p.y_m - base->y_m, p.z_m - base->terrain_z_m})) {
        ++traits_.canopy_points_dropped;
      }
    }
  }
  auto canopy = canopy_.compute();
  if (!canopy) {
    canopy_error_ = std::move(canopy).error();  // rare: the one failure that allocates
    return StemFailure::kCanopy;
  }
  traits_.canopy = *canopy;
  return StemFailure::kNone;
}

}  // namespace sylva
