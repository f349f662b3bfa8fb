// TerrainGrid: a regular height grid with bilinear look-up, the form of every terrain model
// (a payload's local CSF terrain, the global terrain, the simulator's truth).
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

namespace sylva {

struct TerrainGrid {
  double origin_x_m = 0.0;  ///< x of cell (0, 0)'s node
  double origin_y_m = 0.0;
  double resolution_m = 1.0;  ///< node spacing
  std::uint32_t nx = 0;       ///< nodes along x
  std::uint32_t ny = 0;
  std::vector<float> height_m;  ///< nx * ny node heights, row-major (iy * nx + ix); NaN = unknown
  /// Per node (same layout), 1 where ground points lie within half a node spacing of it, so the
  /// height there was measured, 0 where the model only bridges a gap (occlusion, the sensor's
  /// blind zone under its own path); empty when not known (every node counts as measured).
  std::vector<std::uint8_t> ground_support;

  [[nodiscard]] bool supported(std::uint32_t ix, std::uint32_t iy) const {
    return ground_support.empty() || ground_support[static_cast<std::size_t>(iy) * nx + ix] != 0;
  }

  [[nodiscard]] bool empty() const { return nx == 0 || ny == 0; }
  [[nodiscard]] float node(std::uint32_t ix, std::uint32_t iy) const {
    return height_m[static_cast<std::size_t>(iy) * nx + ix];
  }
  /// Bilinear height at (x, y); nullopt outside the grid or where a corner is unknown.
  [[nodiscard]] std::optional<double> height_at(double x_m, double y_m) const {
    if (empty()) return std::nullopt;
    const double gx = (x_m - origin_x_m) / resolution_m;
    const double gy = (y_m - origin_y_m) / resolution_m;
    if (!(gx >= 0.0) || !(gy >= 0.0) || gx > nx - 1 || gy > ny - 1) return std::nullopt;
    const auto ix = std::min(static_cast<std::uint32_t>(gx), nx > 1 ? nx - 2 : 0u);
    const auto iy = std::min(static_cast<std::uint32_t>(gy), ny > 1 ? ny - 2 : 0u);
    const double fx = nx > 1 ? gx - ix : 0.0, fy = ny > 1 ? gy - iy : 0.0;
    const std::uint32_t ix1 = nx > 1 ? ix + 1 : ix, iy1 = ny > 1 ? iy + 1 : iy;
    const double h00 = node(ix, iy), h10 = node(ix1, iy), h01 = node(ix, iy1), h11 = node(ix1, iy1);
    const double h = (h00 * (1 - fx) + h10 * fx) * (1 - fy) + (h01 * (1 - fx) + h11 * fx) * fy;
    if (!std::isfinite(h)) return std::nullopt;
    return h;
  }
};

}  // namespace sylva
