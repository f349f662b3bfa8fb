// Incremental 3-D convex hull, 2-D monotone-chain hull area, and the canopy measurement.
#include "core/stem/canopy_hull.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

namespace sylva {

namespace {

struct Vec3 {
  double x, y, z;
};
Vec3 sub(const Point3d& a, const Point3d& b) {
  return {a.x_m - b.x_m, a.y_m - b.y_m, a.z_m - b.z_m};
}
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
double plane_distance(const HullFace& f, const Point3d& p) {
  return f.nx * p.x_m + f.ny * p.y_m + f.nz * p.z_m - f.offset;
}

/// Directions whose extreme points make the prefilter's polytope (Akl and Toussaint 1978): the
/// axes, the face diagonals and the body diagonals, both ways (26 extremes at most).
constexpr std::array<std::array<double, 3>, 13> kFilterDirections = {{{1, 0, 0},
                                                                      {0, 1, 0},
                                                                      {0, 0, 1},
                                                                      {1, 1, 0},
                                                                      {1, -1, 0},
                                                                      {1, 0, 1},
                                                                      {1, 0, -1},
                                                                      {0, 1, 1},
                                                                      {0, 1, -1},
                                                                      {1, 1, 1},
                                                                      {1, 1, -1},
                                                                      {1, -1, 1},
                                                                      {-1, 1, 1}}};
constexpr std::size_t kFilterPoints = 2 * kFilterDirections.size();
/// Below this many points the prefilter costs more than it saves.
constexpr std::size_t kFilterMinPoints = 64;

bool make_face(std::span<const Point3d> points, std::uint32_t a, std::uint32_t b, std::uint32_t c,
               HullFace& out) {
  const Point3d& pa = points[a];
  const Vec3 n = cross(sub(points[b], pa), sub(points[c], pa));
  const double length = norm(n);
  if (!(length > 0.0)) return false;
  out = HullFace{a, b, c, n.x / length, n.y / length, n.z / length, 0.0};
  out.offset = out.nx * pa.x_m + out.ny * pa.y_m + out.nz * pa.z_m;
  return true;
}

/// The incremental hull of `points` into `faces`; false in `built` when the points are fewer than
/// four or (nearly) coplanar. `eps_m` is set to the scale-relative tolerance.
Status incremental_hull(std::span<const Point3d> points, FixedVector<HullFace>& faces,
                        FixedVector<std::uint8_t>& visible, FixedVector<std::uint32_t>& horizon,
                        double& eps_m, bool& built) {
  faces.clear();
  built = false;
  const auto n = static_cast<std::uint32_t>(points.size());
  if (n < 4) return ok_status();

  // Scale-relative tolerance: points within eps of a face's plane count as on it.
  double lo[3] = {points[0].x_m, points[0].y_m, points[0].z_m};
  double hi[3] = {lo[0], lo[1], lo[2]};
  std::uint32_t lo_i[3] = {0, 0, 0}, hi_i[3] = {0, 0, 0};
  for (std::uint32_t i = 0; i < n; ++i) {
    const double c[3] = {points[i].x_m, points[i].y_m, points[i].z_m};
    for (int k = 0; k < 3; ++k) {
      if (c[k] < lo[k]) lo[k] = c[k], lo_i[k] = i;
      if (c[k] > hi[k]) hi[k] = c[k], hi_i[k] = i;
    }
  }
  int axis = 0;
  for (int k = 1; k < 3; ++k) {
    if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
  }
  const double extent = hi[axis] - lo[axis];
  eps_m = 1e-10 * std::max(extent, 1e-300) +
          1e-12 * std::max({std::abs(lo[0]), std::abs(lo[1]), std::abs(lo[2]), std::abs(hi[0]),
                            std::abs(hi[1]), std::abs(hi[2])});
  const double eps = eps_m;
  if (!(extent > eps)) return ok_status();

  // Initial simplex: the extreme pair on the widest axis, the point farthest from their line,
  // the point farthest from their plane.
  const std::uint32_t i0 = lo_i[axis], i1 = hi_i[axis];
  const Vec3 d01 = sub(points[i1], points[i0]);
  std::uint32_t i2 = i0;
  double best = 0.0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const double dist = norm(cross(d01, sub(points[i], points[i0])));
    if (dist > best) best = dist, i2 = i;
  }
  if (!(best / norm(d01) > eps)) return ok_status();  // collinear
  const Vec3 normal = cross(d01, sub(points[i2], points[i0]));
  const double normal_length = norm(normal);
  std::uint32_t i3 = i0;
  best = 0.0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const double dist = std::abs(dot(normal, sub(points[i], points[i0]))) / normal_length;
    if (dist > best) best = dist, i3 = i;
  }
  if (!(best > eps)) return ok_status();  // coplanar

  // Orient the tetrahedron's faces outward: (i0, i1, i2) faces away from i3.
  const bool flip = dot(normal, sub(points[i3], points[i0])) > 0.0;
  const std::uint32_t a = i0, b = flip ? i2 : i1, c = flip ? i1 : i2;
  const std::uint32_t tetra[4][3] = {{a, b, c}, {a, i3, b}, {b, i3, c}, {c, i3, a}};
  for (const auto& t : tetra) {
    HullFace face;
    if (!make_face(points, t[0], t[1], t[2], face)) return ok_status();
    (void)faces.try_push_back(face);
  }

  for (std::uint32_t p = 0; p < n; ++p) {
    if (p == i0 || p == i1 || p == i2 || p == i3) continue;
    const Point3d& point = points[p];
    visible.clear();
    bool any = false;
    for (const HullFace& f : faces) {
      const bool v = plane_distance(f, point) > eps;
      (void)visible.try_push_back(v ? 1 : 0);
      any = any || v;
    }
    if (!any) continue;  // inside (or on) the current hull
    // Horizon: directed edges (u, v) of visible faces whose reverse (v, u) is on no visible face.
    horizon.clear();
    const std::size_t face_count = faces.size();
    for (std::size_t f = 0; f < face_count; ++f) {
      if (visible[f] == 0) continue;
      const std::uint32_t e[3][2] = {
          {faces[f].a, faces[f].b}, {faces[f].b, faces[f].c}, {faces[f].c, faces[f].a}};
      for (const auto& edge : e) {
        bool shared = false;
        for (std::size_t g = 0; g < face_count && !shared; ++g) {
          if (g == f || visible[g] == 0) continue;
          const HullFace& h = faces[g];
          shared = (h.a == edge[1] && h.b == edge[0]) || (h.b == edge[1] && h.c == edge[0]) ||
                   (h.c == edge[1] && h.a == edge[0]);
        }
        if (!shared) {
          if (!horizon.try_push_back(edge[0]) || !horizon.try_push_back(edge[1])) {
            return fail(ErrorCode::kInternal, "convex hull: horizon buffer overflow");
          }
        }
      }
    }
    // Remove the visible faces (stable compaction), then cone the horizon to the new point.
    std::size_t kept = 0;
    for (std::size_t f = 0; f < face_count; ++f) {
      if (visible[f] == 0) faces[kept++] = faces[f];
    }
    faces.truncate(kept);
    for (std::size_t e = 0; e + 1 < horizon.size(); e += 2) {
      HullFace face;
      if (!make_face(points, horizon[e], horizon[e + 1], p, face)) continue;  // sliver: zero area
      if (!faces.try_push_back(face)) {
        return fail(ErrorCode::kInternal, "convex hull: face buffer overflow");
      }
    }
  }
  built = true;
  return ok_status();
}

}  // namespace

ConvexHull3::ConvexHull3(std::size_t max_points)
    : points_(max_points),
      // A hull of n vertices has at most 2n - 4 faces; insertion removes the visible faces before
      // adding the new ones, so this bound holds throughout.
      faces_(2 * max_points + 8),
      visible_(2 * max_points + 8),
      horizon_(6 * max_points + 24),
      is_used_(max_points),
      filter_points_(kFilterPoints),
      filter_faces_(2 * kFilterPoints + 8),
      filter_visible_(2 * kFilterPoints + 8),
      filter_horizon_(6 * kFilterPoints + 24) {}

void ConvexHull3::prefilter(std::span<const Point3d> points) {
  // The extreme points of kFilterDirections span a polytope inside the hull. A point deeper than
  // the tolerance inside it is inside the hull and no vertex of it, so leaving it out changes
  // nothing but the work: the incremental hull tests each point against every face, and a
  // crown's hundreds of thousands of points are mostly inside.
  std::array<std::uint32_t, kFilterPoints> extreme{};
  for (std::size_t d = 0; d < kFilterDirections.size(); ++d) {
    const auto& u = kFilterDirections[d];
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::uint32_t i = 0; i < points.size(); ++i) {
      const double v = u[0] * points[i].x_m + u[1] * points[i].y_m + u[2] * points[i].z_m;
      if (v < lo) lo = v, extreme[2 * d] = i;
      if (v > hi) hi = v, extreme[2 * d + 1] = i;
    }
  }
  std::sort(extreme.begin(), extreme.end());
  const auto unique_end = std::unique(extreme.begin(), extreme.end());
  filter_points_.clear();
  for (auto it = extreme.begin(); it != unique_end; ++it) {
    (void)filter_points_.try_push_back(points[*it]);
  }
  double filter_eps = 0.0;
  bool built = false;
  const Status s = incremental_hull(filter_points_.span(), filter_faces_, filter_visible_,
                                    filter_horizon_, filter_eps, built);
  if (!s || !built) {  // a flat or tiny cloud: no polytope to cut with
    for (const Point3d& p : points) (void)points_.try_push_back(p);
    return;
  }
  // The whole cloud's tolerance (the extremes on the axes span its bounding box), ten times over:
  // a point that near the polytope's boundary is kept, which costs only work.
  const double depth = 10.0 * filter_eps;
  for (std::uint32_t i = 0; i < points.size(); ++i) {
    const Point3d& p = points[i];
    bool inside = true;
    for (const HullFace& f : filter_faces_) {
      if (plane_distance(f, p) >= -depth) {
        inside = false;
        break;
      }
    }
    if (!inside) (void)points_.try_push_back(p);
  }
}

Status ConvexHull3::compute(std::span<const Point3d> points, bool use_prefilter) {
  points_.clear();
  faces_.clear();
  degenerate_ = true;
  if (points.size() > points_.capacity()) {
    return fail(ErrorCode::kCapacity, "convex hull: " + std::to_string(points.size()) +
                                          " points, capacity " +
                                          std::to_string(points_.capacity()));
  }
  if (use_prefilter && points.size() >= kFilterMinPoints) {
    prefilter(points);
  } else {
    for (const Point3d& p : points) (void)points_.try_push_back(p);
  }
  bool built = false;
  Status s = incremental_hull(points_.span(), faces_, visible_, horizon_, eps_m_, built);
  if (!s) return s;
  degenerate_ = !built;
  return ok_status();
}

double ConvexHull3::volume_m3() const {
  if (degenerate_ || faces_.empty()) return 0.0;
  // Divergence theorem: sum of signed tetrahedra from a reference vertex.
  const Point3d& o = points_[faces_[0].a];
  double six_volume = 0.0;
  for (const HullFace& f : faces_) {
    six_volume += dot(sub(points_[f.a], o), cross(sub(points_[f.b], o), sub(points_[f.c], o)));
  }
  return six_volume / 6.0;
}

std::size_t ConvexHull3::vertex_count() const {
  if (degenerate_) return 0;
  is_used_.clear();
  (void)is_used_.try_resize(points_.size());
  std::fill(is_used_.begin(), is_used_.end(), std::uint8_t{0});
  for (const HullFace& f : faces_) is_used_[f.a] = is_used_[f.b] = is_used_[f.c] = 1;
  return static_cast<std::size_t>(std::count(is_used_.begin(), is_used_.end(), std::uint8_t{1}));
}

/// Copies into `out` the points of `points` that are not strictly inside the octagon of their
/// extremes in eight directions; returns how many. The octagon lies inside the convex hull, so
/// the points left out are interior to it and never on its chain: the hull, and the area summed
/// over it, are exactly those of all points, after sorting far fewer.
std::size_t copy_outside_octagon(std::span<const Point3d> points, std::span<Point3d> out) {
  const std::size_t n = points.size();
  constexpr std::array<std::array<double, 2>, 8> kDirections = {
      {{1, 0}, {1, 1}, {0, 1}, {-1, 1}, {-1, 0}, {-1, -1}, {0, -1}, {1, -1}}};  // counter-clockwise
  std::array<std::size_t, 8> extreme{};
  std::array<double, 8> best{};
  best.fill(-std::numeric_limits<double>::infinity());
  double lo_x = points[0].x_m, hi_x = lo_x, lo_y = points[0].y_m, hi_y = lo_y;
  for (std::size_t i = 0; i < n; ++i) {
    const Point3d& p = points[i];
    lo_x = std::min(lo_x, p.x_m), hi_x = std::max(hi_x, p.x_m);
    lo_y = std::min(lo_y, p.y_m), hi_y = std::max(hi_y, p.y_m);
    for (std::size_t d = 0; d < kDirections.size(); ++d) {
      const double v = kDirections[d][0] * p.x_m + kDirections[d][1] * p.y_m;
      if (v > best[d]) best[d] = v, extreme[d] = i;
    }
  }
  // The octagon's edges, counter-clockwise (the extremes come in the directions' order); a point
  // must be left of each by more than a scale-relative margin to be left out.
  std::array<std::array<double, 4>, 8> edges{};  // x0, y0, dx, dy
  std::size_t edge_count = 0;
  for (std::size_t d = 0; d < kDirections.size(); ++d) {
    const Point3d& a = points[extreme[d]];
    const Point3d& b = points[extreme[(d + 1) % kDirections.size()]];
    if (a.x_m == b.x_m && a.y_m == b.y_m) continue;
    edges[edge_count++] = {a.x_m, a.y_m, b.x_m - a.x_m, b.y_m - a.y_m};
  }
  const double extent = std::max(hi_x - lo_x, hi_y - lo_y);
  const double margin = 1e-9 * extent * extent;
  std::size_t kept = 0;
  for (const Point3d& p : points) {
    bool inside = edge_count >= 3;
    for (std::size_t e = 0; e < edge_count && inside; ++e) {
      const auto& [x0, y0, dx, dy] = edges[e];
      inside = dx * (p.y_m - y0) - dy * (p.x_m - x0) > margin;
    }
    if (!inside) out[kept++] = p;
  }
  return kept;
}

double projected_hull_area_m2(std::span<const Point3d> points, std::span<Point3d> sorted_scratch,
                              std::span<Point3d> chain_scratch) {
  const std::size_t n = points.size();
  if (n < 3 || sorted_scratch.size() < n || chain_scratch.size() < 2 * n + 1) return 0.0;
  const std::size_t kept = copy_outside_octagon(points, sorted_scratch);
  auto sorted = sorted_scratch.first(kept);
  std::sort(sorted.begin(), sorted.end(), [](const Point3d& a, const Point3d& b) {
    return a.x_m < b.x_m || (a.x_m == b.x_m && a.y_m < b.y_m);
  });
  const auto turn = [](const Point3d& o, const Point3d& a, const Point3d& b) {
    return (a.x_m - o.x_m) * (b.y_m - o.y_m) - (a.y_m - o.y_m) * (b.x_m - o.x_m);
  };
  // Andrew's monotone chain: lower hull left to right, upper hull right to left.
  std::size_t k = 0;
  const std::size_t m = sorted.size();
  for (std::size_t i = 0; i < m; ++i) {
    while (k >= 2 && turn(chain_scratch[k - 2], chain_scratch[k - 1], sorted[i]) <= 0.0) --k;
    chain_scratch[k++] = sorted[i];
  }
  const std::size_t lower = k + 1;
  for (std::size_t i = m - 1; i-- > 0;) {
    while (k >= lower && turn(chain_scratch[k - 2], chain_scratch[k - 1], sorted[i]) <= 0.0) --k;
    chain_scratch[k++] = sorted[i];
  }
  // chain[k - 1] == chain[0]; shoelace over the closed polygon.
  double twice_area = 0.0;
  for (std::size_t i = 0; i + 1 < k; ++i) {
    twice_area += chain_scratch[i].x_m * chain_scratch[i + 1].y_m -
                  chain_scratch[i + 1].x_m * chain_scratch[i].y_m;
  }
  return 0.5 * std::abs(twice_area);
}

CanopyHull::CanopyHull(std::size_t max_points)
    : points_(max_points), sorted_(max_points), chain_(2 * max_points + 1), hull_(max_points) {}

Result<CanopyMetrics> CanopyHull::compute() {
  CanopyMetrics metrics;
  metrics.canopy_points = static_cast<std::uint32_t>(points_.size());
  Status status = hull_.compute(points_.span());
  if (!status) return std::move(status).error();
  metrics.degenerate = hull_.degenerate();
  metrics.hull_volume_m3 = hull_.volume_m3();
  metrics.hull_vertices = static_cast<std::uint32_t>(hull_.vertex_count());
  (void)sorted_.try_resize(points_.size());
  (void)chain_.try_resize(chain_.capacity());
  metrics.projected_area_m2 = projected_hull_area_m2(points_.span(), sorted_.span(), chain_.span());
  return metrics;
}

}  // namespace sylva
