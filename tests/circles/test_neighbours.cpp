// The k-d tree wrapper and the hashed grid index against brute force (fixed, printed seeds).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/algo/circle_common.hpp"
#include "core/algo/grid_index.hpp"
#include "core/algo/kdtree.hpp"
#include "core/base/alloc_guard.hpp"

namespace sylva {
namespace {

std::vector<Point3f> random_cloud(std::uint64_t seed, std::size_t n, float extent_m) {
  Xoshiro256 rng(seed);
  std::vector<Point3f> points(n);
  for (auto& p : points) {
    p = Point3f{static_cast<float>(rng.uniform01()) * extent_m,
                static_cast<float>(rng.uniform01()) * extent_m,
                static_cast<float>(rng.uniform01()) * extent_m * 0.25f};
  }
  // A few exact duplicates: ties and zero distances must not confuse either index.
  for (std::size_t i = 0; i + 1 < n; i += 97) points[i + 1] = points[i];
  return points;
}

float dist_sq(const Point3f& a, const Point3f& b) {
  const float dx = a.x_m - b.x_m, dy = a.y_m - b.y_m, dz = a.z_m - b.z_m;
  return dx * dx + dy * dy + dz * dz;
}

TEST(KdTree, RadiusAndKnnMatchBruteForce) {
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    const auto points = random_cloud(seed, 2000, 2.0f);
    const KdTree<Point3f, 3> tree(points);
    std::vector<std::uint32_t> indices(points.size());
    std::vector<float> d2(points.size());
    for (std::size_t q = 0; q < points.size(); q += 37) {
      const float query[3] = {points[q].x_m, points[q].y_m, points[q].z_m};
      const float radius = 0.15f;
      const std::size_t found = tree.radius_search(query, radius, indices, d2);
      std::vector<std::uint32_t> got(indices.begin(), indices.begin() + static_cast<long>(found));
      std::vector<std::uint32_t> want;
      for (std::uint32_t i = 0; i < points.size(); ++i) {
        if (dist_sq(points[i], points[q]) < radius * radius) want.push_back(i);
      }
      std::sort(got.begin(), got.end());
      EXPECT_EQ(got, want) << "query " << q;

      constexpr std::size_t kK = 7;
      std::uint32_t knn[kK];
      float knn_d2[kK];
      ASSERT_EQ(tree.knn_search(query, knn, knn_d2), kK);
      std::vector<float> all(points.size());
      for (std::size_t i = 0; i < points.size(); ++i) all[i] = dist_sq(points[i], points[q]);
      std::sort(all.begin(), all.end());
      for (std::size_t k = 0; k < kK; ++k) EXPECT_FLOAT_EQ(knn_d2[k], all[k]) << "k " << k;
    }
  }
}

TEST(KdTree, QueriesAllocateNothingAndReportTruncation) {
  const auto points = random_cloud(21, 1000, 1.0f);
  const KdTree<Point3f, 3> tree(points);
  std::vector<std::uint32_t> indices(4);
  std::vector<float> d2(4);
  std::uint32_t knn[5];
  float knn_d2[5];
  std::size_t found = 0;
  const float query[3] = {0.5f, 0.5f, 0.1f};
  const auto allocations = alloc_guard::count_allocations([&] {
    found = tree.radius_search(query, 0.3f, indices, d2);
    (void)tree.knn_search(query, knn, knn_d2);
  });
  ASSERT_TRUE(alloc_guard::hooks_installed());
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(found, indices.size());  // more exist than the buffer holds: the count says so
}

TEST(KdTree, TwoDimensionalPoints) {
  std::vector<Point2f> points = {{0, 0}, {1, 0}, {0, 1}, {5, 5}};
  const KdTree<Point2f, 2> tree(points);
  std::uint32_t idx[4];
  const float q[2] = {0.1f, 0.1f};
  EXPECT_EQ(tree.radius_search(q, 1.2f, idx), 3u);
}

TEST(GridIndex, RadiusQueryMatchesBruteForce3dAnd2d) {
  for (std::uint64_t seed : {31u, 32u}) {
    for (bool planar : {false, true}) {
      SCOPED_TRACE(::testing::Message() << "seed " << seed << " planar " << planar);
      auto points = random_cloud(seed, 3000, 3.0f);
      points[5].x_m = std::numeric_limits<float>::quiet_NaN();
      GridIndex grid(points.size());
      ASSERT_TRUE(grid.build(points, 0.1f, planar));
      EXPECT_EQ(grid.non_finite(), 1u);
      for (std::size_t q = 0; q < points.size(); q += 41) {
        if (q == 5) continue;
        std::vector<std::uint32_t> got, want;
        grid.for_each_within(points[q].x_m, points[q].y_m, points[q].z_m, 0.1f,
                             [&](std::uint32_t i, float) { got.push_back(i); });
        for (std::uint32_t i = 0; i < points.size(); ++i) {
          if (i == 5) continue;
          const float dx = points[i].x_m - points[q].x_m, dy = points[i].y_m - points[q].y_m;
          const float dz = planar ? 0.0f : points[i].z_m - points[q].z_m;
          if (dx * dx + dy * dy + dz * dz <= 0.01f) want.push_back(i);
        }
        std::sort(got.begin(), got.end());
        EXPECT_EQ(got, want) << "query " << q;
      }
    }
  }
}

TEST(GridIndex, CountWithinIsTheRadiusCountCappedAtAtMost) {
  // DBSCAN's core test: "at least min_points within eps?". count_within visits the own cell
  // first; its answer must be min(brute-force count, at_most) for every cap, for queries on
  // indexed points (DBSCAN's) and off them, 3-D and planar, dense enough that the cap is reached.
  for (bool planar : {false, true}) {
    SCOPED_TRACE(::testing::Message() << "planar " << planar);
    auto points = random_cloud(41, 4000, 1.0f);
    points[7].y_m = std::numeric_limits<float>::infinity();
    GridIndex grid(points.size());
    ASSERT_TRUE(grid.build(points, 0.1f, planar));
    Xoshiro256 rng(42);
    std::size_t capped = 0;
    for (std::size_t q = 0; q < 400; ++q) {
      Point3f query = points[(q * 13) % points.size()];
      if (q % 2 == 1) {  // off the points, partly outside the occupied cells
        query = Point3f{static_cast<float>(rng.uniform01() * 1.4 - 0.2),
                        static_cast<float>(rng.uniform01() * 1.4 - 0.2),
                        static_cast<float>(rng.uniform01() * 0.5 - 0.1)};
      }
      if (!std::isfinite(query.y_m)) continue;
      std::uint32_t want = 0;
      for (std::uint32_t i = 0; i < points.size(); ++i) {
        if (!std::isfinite(points[i].y_m)) continue;
        const float dx = points[i].x_m - query.x_m, dy = points[i].y_m - query.y_m;
        const float dz = planar ? 0.0f : points[i].z_m - query.z_m;
        if (dx * dx + dy * dy + dz * dz <= 0.01f) ++want;
      }
      for (std::uint32_t at_most : {1u, 5u, 20u, 1000000u}) {
        EXPECT_EQ(grid.count_within(query.x_m, query.y_m, query.z_m, 0.1f, at_most),
                  std::min(want, at_most))
            << "query " << q << " at_most " << at_most;
      }
      capped += want >= 20 ? 1 : 0;
    }
    EXPECT_GT(capped, 50u);  // the cap of 20 was reached often enough to matter
    EXPECT_EQ(grid.count_within(0.5f, 0.5f, 0.1f, 0.1f, 0), 0u);
    EXPECT_EQ(grid.count_within(std::numeric_limits<float>::quiet_NaN(), 0.5f, 0.1f, 0.1f, 5), 0u);
  }
}

TEST(GridIndex, KthNeighbourDistanceMatchesBruteForce) {
  const std::uint64_t seed = 41;
  Xoshiro256 rng(seed);
  std::vector<Point2f> points(500);
  for (auto& p : points) {
    // Clustered and sparse parts, so the ring search must grow far in places.
    const bool dense = rng.uniform01() < 0.7;
    const double s = dense ? 0.1 : 3.0;
    p = Point2f{static_cast<float>(rng.uniform01() * s), static_cast<float>(rng.uniform01() * s)};
  }
  GridIndex grid(points.size());
  ASSERT_TRUE(grid.build(points, 0.02f));
  for (std::size_t k : {1u, 5u, 12u}) {
    for (std::uint32_t q = 0; q < points.size(); q += 7) {
      std::vector<float> d;
      for (std::uint32_t i = 0; i < points.size(); ++i) {
        if (i != q)
          d.push_back(std::hypot(points[i].x_m - points[q].x_m, points[i].y_m - points[q].y_m));
      }
      std::sort(d.begin(), d.end());
      EXPECT_NEAR(grid.kth_neighbour_distance(q, k), d[k - 1], 1e-6f)
          << "seed " << seed << " q " << q << " k " << k;
      EXPECT_NEAR(grid.kth_neighbour_distance(q, k, 0.05f), std::min(d[k - 1], 0.05f), 1e-6f)
          << "capped, q " << q << " k " << k;
    }
  }
  // Bit for bit: the cells the search skips (nearest-first, by their gap) hold nothing it would
  // have taken, so the answer is the float k-th d^2 of a full scan, on a fine grid (rings grow),
  // on a coarse one, and far from the origin (rounding of the cell assignment).
  for (const float offset : {0.0f, 350.0f}) {
    std::vector<Point2f> moved = points;
    for (auto& p : moved) p = {p.x_m + offset, p.y_m - offset};
    for (const float cell : {0.004f, 0.02f, 0.3f}) {
      ASSERT_TRUE(grid.build(moved, cell));
      for (std::size_t k : {1u, 5u, 12u}) {
        for (std::uint32_t q = 0; q < moved.size(); q += 3) {
          std::vector<float> d2;
          for (std::uint32_t i = 0; i < moved.size(); ++i) {
            if (i == q) continue;
            const float dx = moved[i].x_m - moved[q].x_m, dy = moved[i].y_m - moved[q].y_m;
            const float dz = 0.0f;
            d2.push_back(dx * dx + dy * dy + dz * dz);
          }
          std::nth_element(d2.begin(), d2.begin() + static_cast<std::ptrdiff_t>(k - 1), d2.end());
          const float want = std::sqrt(d2[k - 1]);
          ASSERT_EQ(grid.kth_neighbour_distance(q, k), want)
              << "offset " << offset << " cell " << cell << " q " << q << " k " << k;
          ASSERT_EQ(grid.kth_neighbour_distance(q, k, 0.03f), std::min(want, 0.03f))
              << "capped, offset " << offset << " cell " << cell << " q " << q << " k " << k;
        }
      }
    }
  }
  // 3-D: sparse enough that rings grow past 1, where a shell has more cells than the sorted
  // array holds (98 at ring 2) and is visited as met.
  const auto cloud = random_cloud(46, 400, 1.0f);
  GridIndex grid3(cloud.size());
  for (const float cell : {0.02f, 0.1f}) {
    ASSERT_TRUE(grid3.build(cloud, cell, false));
    for (std::size_t k : {1u, 5u}) {
      for (std::uint32_t q = 0; q < cloud.size(); q += 3) {
        std::vector<float> d2;
        for (std::uint32_t i = 0; i < cloud.size(); ++i) {
          if (i == q) continue;
          const float dx = cloud[i].x_m - cloud[q].x_m, dy = cloud[i].y_m - cloud[q].y_m,
                      dz = cloud[i].z_m - cloud[q].z_m;
          d2.push_back(dx * dx + dy * dy + dz * dz);
        }
        std::nth_element(d2.begin(), d2.begin() + static_cast<std::ptrdiff_t>(k - 1), d2.end());
        ASSERT_EQ(grid3.kth_neighbour_distance(q, k), std::sqrt(d2[k - 1]))
            << "3-D, cell " << cell << " q " << q << " k " << k;
      }
    }
  }
  std::vector<Point2f> two = {{0, 0}, {1, 0}};
  ASSERT_TRUE(grid.build(two, 0.5f));
  EXPECT_FLOAT_EQ(grid.kth_neighbour_distance(0, 1), 1.0f);
  EXPECT_TRUE(std::isinf(grid.kth_neighbour_distance(0, 2)));
}

TEST(DensitySampler, DrawsTheIndexAFullSearchOfTheCumulativeWeightsGives) {
  // The guide table only narrows the search: every draw must be std::upper_bound's answer over
  // all cumulative weights for the same random number. Outlines, a dense blob (weights differ by
  // orders of magnitude) and duplicates.
  const std::uint64_t seed = 45;
  Xoshiro256 make(seed);
  std::vector<Point2f> points;
  for (int i = 0; i < 700; ++i) {
    const double a = make.uniform01() * 6.283185307179586;
    points.push_back(
        {static_cast<float>(0.2 * std::cos(a)), static_cast<float>(0.2 * std::sin(a))});
  }
  for (int i = 0; i < 300; ++i) {
    points.push_back({static_cast<float>(0.3 + make.uniform01() * 0.002),
                      static_cast<float>(make.uniform01() * 0.002)});
  }
  for (int i = 0; i < 50; ++i) points.push_back(points[static_cast<std::size_t>(i) * 7]);
  DensitySampler sampler(points.size());
  for (const std::size_t n : {std::size_t{3}, std::size_t{17}, points.size()}) {
    sampler.prepare(std::span<const Point2f>(points.data(), n), 5, false);
    std::vector<double> cumulative(n);
    for (std::size_t i = 0; i < n; ++i) cumulative[i] = sampler.cumulative_weight(i);
    Xoshiro256 drawn(seed + n), reference(seed + n);
    for (int d = 0; d < 20000; ++d) {
      const std::uint32_t got = sampler.draw(drawn);
      const double u = reference.uniform01() * cumulative[n - 1];
      const auto want = static_cast<std::uint32_t>(std::min<std::ptrdiff_t>(
          std::upper_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin(),
          static_cast<std::ptrdiff_t>(n - 1)));
      ASSERT_EQ(got, want) << "seed " << seed << " n " << n << " draw " << d;
    }
  }
}

TEST(GridIndex, BuildAndQueryAllocateNothingAfterConfigure) {
  const auto points = random_cloud(51, 5000, 2.0f);
  GridIndex grid(points.size());
  std::size_t count = 0;
  const auto allocations = alloc_guard::count_allocations([&] {
    ASSERT_TRUE(grid.build(points, 0.1f, false));
    grid.for_each_within(1.0f, 1.0f, 0.2f, 0.1f, [&](std::uint32_t, float) { ++count; });
    (void)grid.kth_neighbour_distance(3, 5);
  });
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(count, 0u);
  EXPECT_FALSE(grid.build(random_cloud(52, 5001, 1.0f), 0.1f, false));  // over capacity
}

}  // namespace
}  // namespace sylva
