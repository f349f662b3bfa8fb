// The Hough-space octree against brute force (fixed, printed seeds), degenerate inputs, and zero
// allocations after configure.
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <vector>

#include "core/algo/circle_common.hpp"
#include "core/algo/octree.hpp"
#include "core/base/alloc_guard.hpp"

namespace sylva {
namespace {

// Votes as RHT makes them: a tight cluster (the true circle), a looser one, and scattered votes.
std::vector<Point3f> votes(std::uint64_t seed, std::size_t n) {
  Xoshiro256 rng(seed);
  std::vector<Point3f> v(n);
  for (auto& p : v) {
    const double u = rng.uniform01();
    const double s = u < 0.4 ? 0.01 : (u < 0.6 ? 0.05 : 0.6);
    const double cx = u < 0.4 ? 1.0 : (u < 0.6 ? 1.2 : 1.0);
    p = Point3f{static_cast<float>(cx + (rng.uniform01() - 0.5) * s),
                static_cast<float>(2.0 + (rng.uniform01() - 0.5) * s),
                static_cast<float>(0.2 + (rng.uniform01() - 0.5) * s)};
  }
  return v;
}

std::uint32_t brute_count(const std::vector<Point3f>& v, const Point3f& q, float r) {
  std::uint32_t c = 0;
  for (const auto& p : v) {
    const float dx = p.x_m - q.x_m, dy = p.y_m - q.y_m, dz = p.z_m - q.z_m;
    c += dx * dx + dy * dy + dz * dz <= r * r ? 1u : 0u;
  }
  return c;
}

TEST(Octree, CountsAndDensestSphereMatchBruteForce) {
  for (std::uint64_t seed : {301u, 302u, 303u, 304u}) {
    for (std::size_t n : {1u, 9u, 500u, 3000u}) {
      SCOPED_TRACE(::testing::Message() << "seed " << seed << " n " << n);
      const auto v = votes(seed, n);
      Octree tree(n);
      ASSERT_TRUE(tree.build(v));
      std::vector<std::uint32_t> all(n);
      for (float r : {0.005f, 0.02f, 0.3f}) {
        std::uint32_t best_count = 0, best_index = 0;
        tree.counts_within(r, all);
        for (std::size_t i = 0; i < n; ++i) {
          const std::uint32_t want = brute_count(v, v[i], r);
          ASSERT_EQ(tree.count_within(v[i], r), want) << "point " << i << " r " << r;
          ASSERT_EQ(all[i], want) << "leaf at a time, point " << i << " r " << r;
          if (want > best_count) best_count = want, best_index = static_cast<std::uint32_t>(i);
        }
        const Point3f off{1.01f, 1.99f, 0.21f};
        EXPECT_EQ(tree.count_within(off, r), brute_count(v, off, r));
        const auto densest = tree.densest_sphere(r);
        ASSERT_TRUE(densest.found);
        EXPECT_EQ(densest.count, best_count);
        EXPECT_EQ(densest.index, best_index);
        double sum[3] = {0, 0, 0};
        for (const auto& p : v) {
          const float dx = p.x_m - v[best_index].x_m, dy = p.y_m - v[best_index].y_m,
                      dz = p.z_m - v[best_index].z_m;
          if (dx * dx + dy * dy + dz * dz <= r * r)
            sum[0] += p.x_m, sum[1] += p.y_m, sum[2] += p.z_m;
        }
        EXPECT_NEAR(densest.mean.x_m, sum[0] / best_count, 1e-5);
        EXPECT_NEAR(densest.mean.y_m, sum[1] / best_count, 1e-5);
        EXPECT_NEAR(densest.mean.z_m, sum[2] / best_count, 1e-5);
      }
    }
  }
}

TEST(Octree, CountsOnALatticeAtTheRadiusAreExactNearAndFarFromTheOrigin) {
  // Neighbours exactly one radius apart: whether a pair counts is decided by float rounding, so
  // every shortcut (whole nodes in or out, per point or per leaf) must agree with the plain float
  // test; 300 m out, the rounding of the coordinates themselves is ~3e-5 m. (It also passes with
  // counts_within's coordinate slack removed: this lattice does not reach the case the slack
  // guards, a box test deciding a pair within float rounding of the radius.)
  const float r = 0.02f;
  for (const float offset : {0.0f, 300.0f}) {
    SCOPED_TRACE(::testing::Message() << "offset " << offset);
    std::vector<Point3f> v;
    for (int i = 0; i < 9; ++i) {
      for (int j = 0; j < 9; ++j) {
        for (int k = 0; k < 7; ++k) {
          v.push_back({offset + static_cast<float>(i) * r, offset - static_cast<float>(j) * r,
                       0.3f + static_cast<float>(k) * r});
        }
      }
    }
    Octree tree(v.size());
    ASSERT_TRUE(tree.build(v));
    std::vector<std::uint32_t> all(v.size());
    tree.counts_within(r, all);
    std::uint32_t best_count = 0, best_index = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::uint32_t want = brute_count(v, v[i], r);
      ASSERT_EQ(all[i], want) << "leaf at a time, point " << i;
      ASSERT_EQ(tree.count_within(v[i], r), want) << "point by point, point " << i;
      if (want > best_count) best_count = want, best_index = static_cast<std::uint32_t>(i);
    }
    const auto densest = tree.densest_sphere(r);
    EXPECT_EQ(densest.count, best_count);
    EXPECT_EQ(densest.index, best_index);
  }
}

TEST(Octree, IdenticalPointsStopAtTheDepthLimit) {
  const std::vector<Point3f> same(1000, Point3f{0.3f, 0.3f, 0.1f});
  Octree tree(same.size());
  ASSERT_TRUE(tree.build(same));
  EXPECT_LE(tree.node_count(), same.size() * 17 + 1);
  EXPECT_EQ(tree.count_within(same[0], 0.0f), 1000u);
  EXPECT_EQ(tree.densest_sphere(0.01f).count, 1000u);
}

TEST(Octree, RejectsOverCapacityEmptyAndNonFinite) {
  Octree tree(4);
  EXPECT_FALSE(tree.build(std::vector<Point3f>(5)));
  EXPECT_FALSE(tree.build({}));
  EXPECT_FALSE(tree.densest_sphere(1.0f).found);
  std::vector<Point3f> bad(3);
  bad[1].z_m = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(tree.build(bad));
  EXPECT_EQ(tree.count_within(Point3f{}, 1.0f), 0u);
}

TEST(Octree, BuildAndQueriesAllocateNothingAfterConfigure) {
  const auto v = votes(401, 500);
  Octree tree(v.size());
  Octree::DensestSphere densest;
  const auto allocations = alloc_guard::count_allocations([&] {
    for (int round = 0; round < 3; ++round) {
      ASSERT_TRUE(tree.build(v));
      densest = tree.densest_sphere(0.02f);
    }
  });
  ASSERT_TRUE(alloc_guard::hooks_installed());
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(densest.found);
}

}  // namespace
}  // namespace sylva
