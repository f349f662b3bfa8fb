// Bullock's least-squares circle fit (R. Bullock, "Least-squares circle fit", 2006).
#include <cmath>

#include "core/algo/circle_fit.hpp"

namespace sylva {

std::optional<Circle> fit_circle_bullock(std::span<const Point2f> points) {
  const std::size_t n = points.size();
  if (n < 3) return std::nullopt;
  double mx = 0.0, my = 0.0;
  for (const Point2f& p : points) {
    mx += p.x_m;
    my += p.y_m;
  }
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
  // Sums of the centred coordinates u, v.
  double suu = 0, svv = 0, suv = 0, suuu = 0, svvv = 0, suvv = 0, svuu = 0;
  for (const Point2f& p : points) {
    const double u = p.x_m - mx, v = p.y_m - my;
    suu += u * u;
    svv += v * v;
    suv += u * v;
    suuu += u * u * u;
    svvv += v * v * v;
    suvv += u * v * v;
    svuu += v * u * u;
  }
  // Suu uc + Suv vc = (Suuu + Suvv) / 2 ; Suv uc + Svv vc = (Svvv + Svuu) / 2
  const double det = suu * svv - suv * suv;
  const double scale = (suu + svv) * (suu + svv);
  if (!(std::abs(det) > 1e-12 * scale) || scale == 0.0) return std::nullopt;
  const double b1 = 0.5 * (suuu + suvv), b2 = 0.5 * (svvv + svuu);
  const double uc = (b1 * svv - b2 * suv) / det;
  const double vc = (suu * b2 - suv * b1) / det;
  const double r2 = uc * uc + vc * vc + (suu + svv) / static_cast<double>(n);
  return Circle{uc + mx, vc + my, std::sqrt(r2)};
}

std::optional<Circle> fit_circle_bullock_fixed_radius(std::span<const Point2f> points,
                                                      double radius_m, const Circle& initial) {
  if (points.size() < 2 || !(radius_m > 0.0)) return std::nullopt;
  double cx = initial.cx_m, cy = initial.cy_m;
  // Gauss-Newton on f_i = |p_i - c| - r; J_i = -(p_i - c)/|p_i - c|.
  for (int iteration = 0; iteration < 50; ++iteration) {
    double jtj00 = 0, jtj01 = 0, jtj11 = 0, jtf0 = 0, jtf1 = 0;
    for (const Point2f& p : points) {
      const double dx = p.x_m - cx, dy = p.y_m - cy;
      const double d = radial_distance(dx, dy);
      if (d < 1e-12) continue;
      const double jx = -dx / d, jy = -dy / d, f = d - radius_m;
      jtj00 += jx * jx;
      jtj01 += jx * jy;
      jtj11 += jy * jy;
      jtf0 += jx * f;
      jtf1 += jy * f;
    }
    const double det = jtj00 * jtj11 - jtj01 * jtj01;
    if (!(std::abs(det) > 1e-18)) return std::nullopt;
    const double sx = -(jtf0 * jtj11 - jtf1 * jtj01) / det;
    const double sy = -(jtj00 * jtf1 - jtj01 * jtf0) / det;
    cx += sx;
    cy += sy;
    if (!std::isfinite(cx) || !std::isfinite(cy)) return std::nullopt;
    if (std::hypot(sx, sy) < 1e-9) break;
  }
  return Circle{cx, cy, radius_m};
}

CircleFitResult BullockFitter::fit(std::span<const Point2f> points, const CircleWindow& window,
                                   double min_radius_m, double max_radius_m) {
  CircleFitResult result;
  const auto circle = fit_circle_bullock(points);
  if (!circle || circle->r_m < min_radius_m || circle->r_m > max_radius_m) return result;
  if (window.active) {
    const double step =
        std::hypot(circle->cx_m - window.previous.cx_m, circle->cy_m - window.previous.cy_m);
    if (step > window.max_centre_step_m || circle->r_m < window.radius_low * window.previous.r_m ||
        circle->r_m > window.radius_high * window.previous.r_m) {
      return result;
    }
  }
  result.found = true;
  result.circle = *circle;
  result.support = static_cast<std::uint32_t>(points.size());
  return result;
}

}  // namespace sylva
