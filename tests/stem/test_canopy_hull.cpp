// Convex hulls against analytic shapes (cube, sphere), a brute-force validity oracle on random
// clouds, and degenerate inputs (few, coplanar, collinear, duplicated points).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "core/stem/canopy_hull.hpp"

namespace sylva {
namespace {

constexpr std::uint64_t kSeed = 20241013;

std::vector<Point3d> fibonacci_sphere(std::size_t n, double radius, const Point3d& centre) {
  std::vector<Point3d> out;
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    const double rho = std::sqrt(1.0 - z * z), phi = golden * static_cast<double>(i);
    out.push_back({centre.x_m + radius * rho * std::cos(phi),
                   centre.y_m + radius * rho * std::sin(phi), centre.z_m + radius * z});
  }
  return out;
}

/// Every point on or inside every face; every directed edge has its reverse (closed surface).
void expect_valid_hull(const ConvexHull3& hull, std::span<const Point3d> points) {
  ASSERT_FALSE(hull.degenerate());
  for (const HullFace& f : hull.faces()) {
    for (const Point3d& p : points) {
      ASSERT_LE(f.nx * p.x_m + f.ny * p.y_m + f.nz * p.z_m - f.offset, 1e-7);
    }
  }
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  for (const HullFace& f : hull.faces()) {
    ++edges[{f.a, f.b}];
    ++edges[{f.b, f.c}];
    ++edges[{f.c, f.a}];
  }
  for (const auto& [edge, count] : edges) {
    EXPECT_EQ(count, 1);
    EXPECT_EQ(edges.count({edge.second, edge.first}), 1u);
  }
}

TEST(ConvexHull3, UnitCubeWithInteriorAndDuplicatePoints) {
  std::vector<Point3d> points;
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::printf("seed %llu\n", static_cast<unsigned long long>(kSeed));
  for (int i = 0; i < 500; ++i) points.push_back({u(rng), u(rng), u(rng)});
  for (int rep = 0; rep < 3; ++rep) {
    for (int c = 0; c < 8; ++c)
      points.push_back({double(c & 1), double((c >> 1) & 1), double(c >> 2)});
  }
  // Points on the faces (coplanar with hull faces) must not break the hull.
  for (int i = 0; i < 50; ++i) points.push_back({u(rng), u(rng), 1.0});
  ConvexHull3 hull(points.size());
  ASSERT_TRUE(hull.compute(points).ok());
  EXPECT_NEAR(hull.volume_m3(), 1.0, 1e-9);
  EXPECT_EQ(hull.vertex_count(), 8u);
  expect_valid_hull(hull, points);
}

TEST(ConvexHull3, SphereSamplesApproachTheBallVolume) {
  const double r = 2.5;
  const auto points = fibonacci_sphere(2000, r, {10.0, -4.0, 7.0});
  ConvexHull3 hull(points.size());
  ASSERT_TRUE(hull.compute(points).ok());
  const double ball = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  EXPECT_LT(hull.volume_m3(), ball);
  EXPECT_NEAR(hull.volume_m3() / ball, 1.0, 0.01);
  EXPECT_EQ(hull.vertex_count(), points.size());
  expect_valid_hull(hull, points);
  std::vector<Point3d> s(points.size()), c(2 * points.size() + 1);
  const double area = projected_hull_area_m2(points, s, c);
  EXPECT_NEAR(area / (std::numbers::pi * r * r), 1.0, 0.01);
}

TEST(ConvexHull3, RandomCloudsAgainstOracle) {
  std::mt19937_64 rng(kSeed + 1);
  std::normal_distribution<double> g(0.0, 3.0);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<Point3d> points;
    for (int i = 0; i < 300; ++i) points.push_back({g(rng), g(rng), 0.3 * g(rng)});
    ConvexHull3 hull(points.size());
    ASSERT_TRUE(hull.compute(points).ok());
    expect_valid_hull(hull, points);
    EXPECT_GT(hull.volume_m3(), 0.0);
  }
}

TEST(ConvexHull3, ThePrefilterLeavesTheHullAsItIs) {
  // A crown-like cloud: a dense ellipsoid, mostly interior, with a rough surface and outliers.
  std::mt19937_64 rng(kSeed + 2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Point3d> points;
  while (points.size() < 20'000) {
    const double x = u(rng), y = u(rng), z = u(rng);
    const double r2 = x * x + y * y + z * z;
    if (r2 > 1.0) continue;
    const double s = r2 > 0.8 ? 1.0 + 0.05 * u(rng) : 1.0;  // a shell of +-5 % roughness
    points.push_back({3.0 * s * x + 1.0, 2.0 * s * y - 4.0, 2.5 * s * z + 9.0});
  }
  for (int i = 0; i < 20; ++i) points.push_back({6.0 * u(rng), 6.0 * u(rng), 9.0 + 5.0 * u(rng)});
  ConvexHull3 reference(points.size()), filtered(points.size());
  ASSERT_TRUE(reference.compute(points, false).ok());
  ASSERT_TRUE(filtered.compute(points).ok());
  EXPECT_EQ(reference.points().size(), points.size());
  EXPECT_LT(filtered.points().size(), points.size() / 4) << "the prefilter left out too little";
  EXPECT_EQ(filtered.vertex_count(), reference.vertex_count());
  EXPECT_NEAR(filtered.volume_m3(), reference.volume_m3(), 1e-9 * reference.volume_m3());
  expect_valid_hull(filtered, points);
  // The projected area against gift wrapping over every point (no prefilter, no sorting).
  std::size_t start = 0;
  for (std::size_t i = 1; i < points.size(); ++i) {
    if (points[i].x_m < points[start].x_m) start = i;
  }
  double twice_area = 0.0;
  std::size_t current = start;
  do {
    std::size_t next = (current + 1) % points.size();
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Point3d &o = points[current], &a = points[next], &b = points[i];
      if ((a.x_m - o.x_m) * (b.y_m - o.y_m) - (a.y_m - o.y_m) * (b.x_m - o.x_m) < 0.0) next = i;
    }
    twice_area += points[current].x_m * points[next].y_m - points[next].x_m * points[current].y_m;
    current = next;
  } while (current != start);
  std::vector<Point3d> sorted(points.size()), chain(2 * points.size() + 1);
  EXPECT_NEAR(projected_hull_area_m2(points, sorted, chain), 0.5 * std::abs(twice_area),
              1e-9 * std::abs(twice_area));
  std::printf("prefilter kept %zu of %zu points; %zu vertices, volume %.6f m^3\n",
              filtered.points().size(), points.size(), filtered.vertex_count(),
              filtered.volume_m3());
}

TEST(ConvexHull3, DegenerateInputs) {
  ConvexHull3 hull(100);
  const std::vector<Point3d> three = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  ASSERT_TRUE(hull.compute(three).ok());
  EXPECT_TRUE(hull.degenerate());
  EXPECT_EQ(hull.volume_m3(), 0.0);
  std::vector<Point3d> plane, line, same;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) plane.push_back({double(i), double(j), 2.0});
    line.push_back({double(i), 2.0 * i, -double(i)});
    same.push_back({1.0, 1.0, 1.0});
  }
  for (const auto* cloud : {&plane, &line, &same}) {
    ASSERT_TRUE(hull.compute(*cloud).ok());
    EXPECT_TRUE(hull.degenerate());
    EXPECT_EQ(hull.volume_m3(), 0.0);
  }
  std::vector<Point3d> s(plane.size()), c(2 * plane.size() + 1);
  EXPECT_NEAR(projected_hull_area_m2(plane, s, c), 16.0, 1e-12);
  EXPECT_EQ(projected_hull_area_m2(line, s, c), 0.0);
  const std::vector<Point3d> too_many(101);
  EXPECT_EQ(hull.compute(too_many).error().code, ErrorCode::kCapacity);
}

TEST(CanopyHull, MeasuresWithoutAllocating) {
  const auto sphere = fibonacci_sphere(500, 3.0, {0.0, 0.0, 12.0});
  CanopyHull canopy(1000);
  ASSERT_TRUE(alloc_guard::hooks_installed());
  Result<CanopyMetrics> metrics = CanopyMetrics{};
  const auto allocations = alloc_guard::count_allocations([&] {
    canopy.clear();
    for (const Point3d& p : sphere) (void)canopy.add_point(p);
    metrics = canopy.compute();
  });
  EXPECT_EQ(allocations, 0u);
  ASSERT_TRUE(metrics.ok());
  EXPECT_EQ(metrics->canopy_points, 500u);
  EXPECT_FALSE(metrics->degenerate);
  EXPECT_NEAR(metrics->hull_volume_m3 / (4.0 / 3.0 * std::numbers::pi * 27.0), 1.0, 0.03);
  EXPECT_NEAR(metrics->projected_area_m2 / (std::numbers::pi * 9.0), 1.0, 0.03);
}

}  // namespace
}  // namespace sylva
