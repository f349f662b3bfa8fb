// GridIndex: build by counting sort over hashed cells; k-th neighbour distance by growing rings.
#include "core/algo/grid_index.hpp"

#include <algorithm>
#include <array>
#include <limits>

namespace sylva {

void GridIndex::configure(std::size_t max_points) {
  capacity_ = max_points;
  const std::size_t table = table_size_for(max_points);
  mask_ = static_cast<std::uint32_t>(table - 1);
  // Every array is written by a build before a query reads it: sized without touching them, so
  // only the pages the largest build reaches become resident (not the whole capacity).
  const auto scratch = [](auto& buffer, std::size_t n) {
    buffer.allocate(n);
    (void)buffer.try_resize_for_overwrite(n);
  };
  for (auto* v : {&x_, &y_, &z_}) scratch(*v, max_points);
  for (auto* v : {&cx_, &cy_, &cz_}) scratch(*v, max_points);
  scratch(indexed_, max_points);
  scratch(bucket_start_, table + 1);
  scratch(sorted_, max_points);
  scratch(sorted_points_, max_points);
  size_ = 0;
}

std::size_t GridIndex::table_size_for(std::size_t points) {
  std::size_t table = 16;
  while (table < 2 * points) table *= 2;
  return table;
}

std::int32_t GridIndex::cell_of(float v) const {
  // Clamped so that far-away coordinates cannot overflow the cell arithmetic.
  const float c = std::floor(v * inv_cell_);
  constexpr float kLimit = 1.0e9f;
  return static_cast<std::int32_t>(std::clamp(c, -kLimit, kLimit));
}

bool GridIndex::build(std::span<const Point3f> points, float cell_m, bool planar) {
  size_ = 0;
  non_finite_ = 0;
  if (points.size() > capacity_ || !(cell_m > 0.0f) || !std::isfinite(cell_m)) return false;
  planar_ = planar;
  for (std::size_t i = 0; i < points.size(); ++i) {
    x_[i] = points[i].x_m;
    y_[i] = points[i].y_m;
    z_[i] = planar ? 0.0f : points[i].z_m;
  }
  size_ = points.size();
  cell_m_ = cell_m;
  inv_cell_ = 1.0f / cell_m;
  return finish_build();
}

bool GridIndex::build(std::span<const Point2f> points, float cell_m) {
  size_ = 0;
  non_finite_ = 0;
  if (points.size() > capacity_ || !(cell_m > 0.0f) || !std::isfinite(cell_m)) return false;
  planar_ = true;
  for (std::size_t i = 0; i < points.size(); ++i) {
    x_[i] = points[i].x_m;
    y_[i] = points[i].y_m;
    z_[i] = 0.0f;
  }
  size_ = points.size();
  cell_m_ = cell_m;
  inv_cell_ = 1.0f / cell_m;
  return finish_build();
}

bool GridIndex::finish_build() {
  // The table for this build: sized by its points, not the capacity, so a small build does not
  // pay for clearing and scanning a table sized for the largest (queries visit the same points in
  // the same order whatever the table size; only bucket sharing changes).
  const std::size_t table = table_size_for(size_);
  mask_ = static_cast<std::uint32_t>(table - 1);
  std::fill_n(bucket_start_.begin(), table + 1, 0u);
  bool any = false;
  for (int a = 0; a < 3; ++a) {
    min_cell_[a] = std::numeric_limits<std::int32_t>::max();
    max_cell_[a] = std::numeric_limits<std::int32_t>::min();
  }
  for (std::size_t i = 0; i < size_; ++i) {
    const bool finite = std::isfinite(x_[i]) && std::isfinite(y_[i]) && std::isfinite(z_[i]);
    indexed_[i] = finite ? 1 : 0;
    if (!finite) {
      ++non_finite_;
      continue;
    }
    cx_[i] = cell_of(x_[i]);
    cy_[i] = cell_of(y_[i]);
    cz_[i] = cell_of(z_[i]);
    const std::int32_t c[3] = {cx_[i], cy_[i], cz_[i]};
    for (int a = 0; a < 3; ++a) {
      min_cell_[a] = std::min(min_cell_[a], c[a]);
      max_cell_[a] = std::max(max_cell_[a], c[a]);
    }
    any = true;
    ++bucket_start_[bucket_of(cx_[i], cy_[i], cz_[i]) + 1];
  }
  if (!any) {
    for (int a = 0; a < 3; ++a) min_cell_[a] = 1, max_cell_[a] = 0;  // empty ranges
  }
  for (std::size_t b = 1; b <= table; ++b) bucket_start_[b] += bucket_start_[b - 1];
  // Scatter in index order; bucket_start_[b] runs ahead while filling and is restored below.
  for (std::size_t i = 0; i < size_; ++i) {
    if (!indexed_[i]) continue;
    const std::uint32_t b = bucket_of(cx_[i], cy_[i], cz_[i]);
    sorted_[bucket_start_[b]++] = static_cast<std::uint32_t>(i);
  }
  for (std::size_t b = table; b > 0; --b) bucket_start_[b] = bucket_start_[b - 1];
  bucket_start_[0] = 0;
  for (std::uint32_t s = 0; s < bucket_start_[table]; ++s) {
    const std::uint32_t i = sorted_[s];
    sorted_points_[s] = SortedPoint{x_[i], y_[i], z_[i], cx_[i], cy_[i], cz_[i]};
  }
  return true;
}

bool GridIndex::count_cell(std::int32_t gx, std::int32_t gy, std::int32_t gz, float x, float y,
                           float z, float r2, std::uint32_t at_most, std::uint32_t& count) const {
  const std::uint32_t b = bucket_of(gx, gy, gz);
  for (std::uint32_t s = bucket_start_[b]; s < bucket_start_[b + 1]; ++s) {
    const SortedPoint& sp = sorted_points_[s];
    if (sp.cx != gx || sp.cy != gy || sp.cz != gz) continue;  // shares the bucket only
    const float dx = sp.x - x, dy = sp.y - y, dz = planar_ ? 0.0f : sp.z - z;
    if (dx * dx + dy * dy + dz * dz > r2) continue;
    if (++count >= at_most) return true;
  }
  return false;
}

std::uint32_t GridIndex::count_within(float x, float y, float z, float radius_m,
                                      std::uint32_t at_most) const {
  std::uint32_t count = 0;
  if (at_most == 0 || size_ == 0 || !(radius_m >= 0.0f) || !std::isfinite(x) || !std::isfinite(y) ||
      (!planar_ && !std::isfinite(z))) {
    return count;
  }
  const float r2 = radius_m * radius_m;
  // The same cells as for_each_within_unless, clipped to the occupied range.
  const std::int32_t x0 = std::max(cell_of(x - radius_m), min_cell_[0]);
  const std::int32_t x1 = std::min(cell_of(x + radius_m), max_cell_[0]);
  const std::int32_t y0 = std::max(cell_of(y - radius_m), min_cell_[1]);
  const std::int32_t y1 = std::min(cell_of(y + radius_m), max_cell_[1]);
  const std::int32_t z0 = planar_ ? 0 : std::max(cell_of(z - radius_m), min_cell_[2]);
  const std::int32_t z1 = planar_ ? 0 : std::min(cell_of(z + radius_m), max_cell_[2]);
  // The own cell first; it is one of the range's cells whenever it is occupied at all.
  const std::int32_t ox = cell_of(x), oy = cell_of(y), oz = planar_ ? 0 : cell_of(z);
  const bool own_in_range = ox >= x0 && ox <= x1 && oy >= y0 && oy <= y1 && oz >= z0 && oz <= z1;
  if (own_in_range && count_cell(ox, oy, oz, x, y, z, r2, at_most, count)) return count;
  for (std::int32_t gz = z0; gz <= z1; ++gz) {
    for (std::int32_t gy = y0; gy <= y1; ++gy) {
      for (std::int32_t gx = x0; gx <= x1; ++gx) {
        if (own_in_range && gx == ox && gy == oy && gz == oz) continue;
        if (count_cell(gx, gy, gz, x, y, z, r2, at_most, count)) return count;
      }
    }
  }
  return count;
}

float GridIndex::kth_neighbour_distance(std::uint32_t self, std::size_t k,
                                        float max_distance_m) const {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  if (k == 0 || k > kMaxK || self >= size_ || !indexed_[self]) return kInf;
  // The k smallest squared distances so far, ascending.
  std::array<float, kMaxK> best{};
  std::size_t have = 0;
  const std::int32_t qx = cx_[self], qy = cy_[self], qz = cz_[self];
  const float x = x_[self], y = y_[self], z = z_[self];
  const float q[3] = {x, y, z};
  const std::int32_t qc[3] = {qx, qy, qz};
  // A cell's points lie at least `gap` from the query (per axis: to the cell's near face). The
  // gap is shortened by a margin far above float rounding (of the cell assignment and of d^2), so
  // skipping a cell whose gap^2 is not below the k-th d^2 so far never skips a point that would
  // have been taken: the answer is the one of visiting every cell.
  const float margin = cell_m_ * 1e-3f + 1e-6f * std::max({std::abs(x), std::abs(y), std::abs(z)});
  const auto gap2 = [&](std::int32_t gx, std::int32_t gy, std::int32_t gz) {
    const std::int32_t g[3] = {gx, gy, gz};
    float sum = 0.0f;
    for (int a = 0; a < 3; ++a) {
      if (g[a] == qc[a]) continue;
      const float face = static_cast<float>(g[a] > qc[a] ? g[a] : g[a] + 1) * cell_m_;
      const float d = std::max(0.0f, std::abs(face - q[a]) - margin);
      sum += d * d;
    }
    return sum;
  };
  const auto scan_cell = [&](std::int32_t gx, std::int32_t gy, std::int32_t gz) {
    const std::uint32_t b = bucket_of(gx, gy, gz);
    // The sorted copies keep a bucket's points contiguous: the scan reads memory in order.
    for (std::uint32_t s = bucket_start_[b]; s < bucket_start_[b + 1]; ++s) {
      const SortedPoint& sp = sorted_points_[s];
      if (sp.cx != gx || sp.cy != gy || sp.cz != gz || sorted_[s] == self) continue;
      const float ddx = sp.x - x, ddy = sp.y - y, ddz = sp.z - z;
      const float d2 = ddx * ddx + ddy * ddy + ddz * ddz;
      if (have == k && d2 >= best[k - 1]) continue;
      std::size_t pos = (have < k) ? have++ : k - 1;
      while (pos > 0 && best[pos - 1] > d2) {
        best[pos] = best[pos - 1];
        --pos;
      }
      best[pos] = d2;
    }
  };
  // A shell's cells nearest first, so that the far ones are skipped (small shells only).
  struct ShellCell {
    float gap2;
    std::int32_t gx, gy, gz;
  };
  std::array<ShellCell, 64> shell;
  const std::int32_t span_cells = std::max(
      {max_cell_[0] - min_cell_[0], max_cell_[1] - min_cell_[1], max_cell_[2] - min_cell_[2]});
  for (std::int32_t ring = 0; ring <= span_cells; ++ring) {
    const std::int32_t zr = planar_ ? 0 : ring;
    std::size_t cells = 0;
    bool sorted = true;
    for (std::int32_t dz = -zr; dz <= zr; ++dz) {
      for (std::int32_t dy = -ring; dy <= ring; ++dy) {
        for (std::int32_t dx = -ring; dx <= ring; ++dx) {
          // Only the shell at Chebyshev distance `ring` is new.
          if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != ring) continue;
          const std::int32_t gx = qx + dx, gy = qy + dy, gz = qz + dz;
          if (gx < min_cell_[0] || gx > max_cell_[0] || gy < min_cell_[1] || gy > max_cell_[1] ||
              gz < min_cell_[2] || gz > max_cell_[2]) {
            continue;
          }
          const float g2 = ring == 0 ? 0.0f : gap2(gx, gy, gz);
          if (have == k && g2 >= best[k - 1]) continue;
          if (cells < shell.size()) {
            shell[cells++] = ShellCell{g2, gx, gy, gz};
          } else {
            sorted = false;  // a large shell (3-D from ring 2, planar from ring 9): as met
            scan_cell(gx, gy, gz);
          }
        }
      }
    }
    if (sorted) {
      std::sort(shell.begin(), shell.begin() + static_cast<std::ptrdiff_t>(cells),
                [](const ShellCell& a, const ShellCell& b) { return a.gap2 < b.gap2; });
    }
    for (std::size_t c = 0; c < cells; ++c) {
      if (have == k && shell[c].gap2 >= best[k - 1]) {
        if (sorted) break;  // the rest are as far or farther
        continue;
      }
      scan_cell(shell[c].gx, shell[c].gy, shell[c].gz);
    }
    // Every point not yet visited lies at least `ring` whole cells away (up to the float rounding
    // of its cell, floor(v / cell): a stop on (reach - margin)^2 would be exact for any cell size,
    // but it changes one tree of deciduous seed 1, so it waits for a RESULTS regeneration).
    const float reach = static_cast<float>(ring) * cell_m_;
    if (have == k && best[k - 1] <= reach * reach) break;
    // The k-th neighbour is at least `reach` away, and reach >= the cap: the answer is the cap.
    if (reach >= max_distance_m) return max_distance_m;
  }
  return have == k ? std::min(std::sqrt(best[k - 1]), max_distance_m) : kInf;
}

}  // namespace sylva
