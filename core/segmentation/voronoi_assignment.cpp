// NMS over band cylinders and nearest-axis point assignment.
#include "core/segmentation/voronoi_assignment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/base/buffer_bytes.hpp"

namespace sylva {

namespace {

/// Squared horizontal distance from p to the axis at p's height.
double axis_distance_sq(const BandCylinder& axis, const Point3f& p) {
  const Point3d c = axis_at_height(axis, p.z_m);
  const double dx = p.x_m - c.x_m, dy = p.y_m - c.y_m;
  return dx * dx + dy * dy;
}

/// The nearest-axis order: the smaller distance, and on a tie the lower index, so that any order
/// of visiting the axes (the index's rings, or all of them in turn) finds the same one.
bool nearer(double d2, std::int32_t index, double best_d2, std::int32_t best_index) {
  return d2 < best_d2 || (d2 == best_d2 && index < best_index);
}

}  // namespace

std::size_t suppress_non_maxima(std::span<CylinderCandidate> candidates, double reference_height_m,
                                double nms_radius_m, FixedVector<BandCylinder>& kept,
                                std::uint32_t& overflow) {
  // A total order (id breaks every tie), so std::sort (in place, no allocation) is deterministic.
  std::sort(candidates.begin(), candidates.end(),
            [](const CylinderCandidate& a, const CylinderCandidate& b) {
              if (a.fitness != b.fitness) return a.fitness > b.fitness;
              if (a.points != b.points) return a.points > b.points;
              return a.id < b.id;
            });
  const std::size_t before = kept.size();
  for (const CylinderCandidate& candidate : candidates) {
    const Point3d here = axis_at_height(candidate.cylinder, reference_height_m);
    bool suppressed = false;
    for (const BandCylinder& k : kept) {
      const Point3d there = axis_at_height(k, reference_height_m);
      if (std::hypot(here.x_m - there.x_m, here.y_m - there.y_m) <= nms_radius_m) {
        suppressed = true;
        break;
      }
    }
    if (suppressed) continue;
    if (!kept.try_push_back(candidate.cylinder)) ++overflow;
  }
  return kept.size() - before;
}

void AxisIndex::configure() {
  cell_start_.assign(kMaxCellsPerSide * kMaxCellsPerSide + 1, 0);
  entries_.assign(kMaxEntries, 0);
  built_ = false;
}

std::uint64_t AxisIndex::buffer_bytes() const noexcept {
  return buffer_bytes_of(cell_start_, entries_);
}

bool AxisIndex::build(std::span<const BandCylinder> axes, double z_low_m, double z_high_m) {
  built_ = false;
  axes_ = axes;
  z_low_m_ = z_low_m;
  z_high_m_ = z_high_m;
  if (axes.empty() || cell_start_.empty() || !(z_low_m <= z_high_m)) return false;
  // Each axis covers the box between its positions at the two heights (a straight line).
  const auto box_of = [&](const BandCylinder& c, double box[4]) {
    const Point3d a = axis_at_height(c, z_low_m), b = axis_at_height(c, z_high_m);
    box[0] = std::min(a.x_m, b.x_m);
    box[1] = std::max(a.x_m, b.x_m);
    box[2] = std::min(a.y_m, b.y_m);
    box[3] = std::max(a.y_m, b.y_m);
  };
  double lo_x = std::numeric_limits<double>::infinity(), hi_x = -lo_x, lo_y = lo_x, hi_y = -lo_x;
  for (const BandCylinder& c : axes) {
    double box[4];
    box_of(c, box);
    lo_x = std::min(lo_x, box[0]);
    hi_x = std::max(hi_x, box[1]);
    lo_y = std::min(lo_y, box[2]);
    hi_y = std::max(hi_y, box[3]);
  }
  if (!std::isfinite(lo_x) || !std::isfinite(hi_x) || !std::isfinite(lo_y) ||
      !std::isfinite(hi_y)) {
    return false;
  }
  const double side = static_cast<double>(kMaxCellsPerSide);
  cell_m_ = std::max({kCellM, (hi_x - lo_x) / (side - 1.0), (hi_y - lo_y) / (side - 1.0)});
  x0_ = lo_x;
  y0_ = lo_y;
  nx_ = std::min<std::int64_t>(static_cast<std::int64_t>((hi_x - lo_x) / cell_m_) + 1,
                               static_cast<std::int64_t>(kMaxCellsPerSide));
  ny_ = std::min<std::int64_t>(static_cast<std::int64_t>((hi_y - lo_y) / cell_m_) + 1,
                               static_cast<std::int64_t>(kMaxCellsPerSide));
  const auto cells = static_cast<std::size_t>(nx_ * ny_);
  const auto cell_range = [&](const double box[4], std::int64_t r[4]) {
    const auto clamp_x = [&](double v) {
      return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((v - x0_) / cell_m_)), 0,
                                      nx_ - 1);
    };
    const auto clamp_y = [&](double v) {
      return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((v - y0_) / cell_m_)), 0,
                                      ny_ - 1);
    };
    r[0] = clamp_x(box[0]);
    r[1] = clamp_x(box[1]);
    r[2] = clamp_y(box[2]);
    r[3] = clamp_y(box[3]);
  };
  // Counting sort of (cell, axis) pairs: counts, starts, then the axes in ascending order.
  std::fill_n(cell_start_.begin(), cells + 1, 0u);
  std::size_t total = 0;
  for (const BandCylinder& c : axes) {
    double box[4];
    std::int64_t r[4];
    box_of(c, box);
    cell_range(box, r);
    total += static_cast<std::size_t>((r[1] - r[0] + 1) * (r[3] - r[2] + 1));
    if (total > entries_.size()) return false;
    for (std::int64_t j = r[2]; j <= r[3]; ++j) {
      for (std::int64_t i = r[0]; i <= r[1]; ++i)
        ++cell_start_[static_cast<std::size_t>(j * nx_ + i) + 1];
    }
  }
  for (std::size_t k = 1; k <= cells; ++k) cell_start_[k] += cell_start_[k - 1];
  for (std::size_t a = 0; a < axes.size(); ++a) {
    double box[4];
    std::int64_t r[4];
    box_of(axes[a], box);
    cell_range(box, r);
    for (std::int64_t j = r[2]; j <= r[3]; ++j) {
      for (std::int64_t i = r[0]; i <= r[1]; ++i) {
        entries_[cell_start_[static_cast<std::size_t>(j * nx_ + i)]++] =
            static_cast<std::uint32_t>(a);
      }
    }
  }
  for (std::size_t k = cells; k > 0; --k) cell_start_[k] = cell_start_[k - 1];
  cell_start_[0] = 0;
  built_ = true;
  return true;
}

std::int32_t AxisIndex::nearest(const Point3f& p, double max_distance_m) const {
  const double max_d2 = max_distance_m * max_distance_m;
  const auto ci = static_cast<std::int64_t>(std::floor((p.x_m - x0_) / cell_m_));
  const auto cj = static_cast<std::int64_t>(std::floor((p.y_m - y0_) / cell_m_));
  double best = std::numeric_limits<double>::infinity();
  std::int32_t best_axis = -1;
  const auto visit = [&](std::int64_t i, std::int64_t j) {
    if (i < 0 || j < 0 || i >= nx_ || j >= ny_) return;
    const auto cell = static_cast<std::size_t>(j * nx_ + i);
    for (std::uint32_t e = cell_start_[cell]; e < cell_start_[cell + 1]; ++e) {
      const std::uint32_t a = entries_[e];
      const double d2 = axis_distance_sq(axes_[a], p);
      const auto index = static_cast<std::int32_t>(a);
      if (nearer(d2, index, best, best_axis)) {
        best = d2;
        best_axis = index;
      }
    }
  };
  for (std::int64_t ring = 0;; ++ring) {
    if (ring == 0) {
      visit(ci, cj);
    } else {
      for (std::int64_t i = ci - ring; i <= ci + ring; ++i) {
        visit(i, cj - ring);
        visit(i, cj + ring);
      }
      for (std::int64_t j = cj - ring + 1; j <= cj + ring - 1; ++j) {
        visit(ci - ring, j);
        visit(ci + ring, j);
      }
    }
    // An axis not visited yet lies, at every height of the range, outside the cells within
    // `ring` of p's: at least ring cells away. (Strict, so that an equal distance of a lower
    // index is still looked for.)
    // (Less a nanometre against the rounding of the positions on a cell's edge.)
    const double reach = std::max(0.0, static_cast<double>(ring) * cell_m_ - 1e-9);
    if (best < reach * reach) break;
    if (reach > max_distance_m) break;  // whatever is left is beyond reach
    // Past the grid on every side: nothing more to visit.
    if (ci - ring < 0 && cj - ring < 0 && ci + ring >= nx_ && cj + ring >= ny_) break;
  }
  return best_axis >= 0 && best <= max_d2 ? best_axis : -1;
}

AssignmentStats assign_to_axes(std::span<const Point3f> points, std::span<const BandCylinder> axes,
                               double max_distance_m, std::span<std::int32_t> labels,
                               const AxisIndex* index) {
  AssignmentStats stats;
  if (labels.size() != points.size()) {
    stats.unassigned = static_cast<std::uint32_t>(points.size());
    return stats;
  }
  const double max_d2 = max_distance_m * max_distance_m;
  const bool indexed = index != nullptr && index->built();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Point3f& p = points[i];
    labels[i] = -1;
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m)) {
      ++stats.non_finite;
      continue;
    }
    if (indexed && p.z_m >= index->z_low_m() && p.z_m <= index->z_high_m()) {
      labels[i] = index->nearest(p, max_distance_m);
      ++(labels[i] >= 0 ? stats.assigned : stats.unassigned);
      continue;
    }
    double best = std::numeric_limits<double>::infinity();
    std::int32_t best_axis = -1;
    for (std::size_t a = 0; a < axes.size(); ++a) {
      const double d2 = axis_distance_sq(axes[a], p);
      const auto axis = static_cast<std::int32_t>(a);
      if (nearer(d2, axis, best, best_axis)) {
        best = d2;
        best_axis = axis;
      }
    }
    if (best_axis >= 0 && best <= max_d2) {
      labels[i] = best_axis;
      ++stats.assigned;
    } else {
      ++stats.unassigned;
    }
  }
  return stats;
}

}  // namespace sylva
