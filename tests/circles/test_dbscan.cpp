// DBSCAN against a brute-force oracle of the documented definition (core/algo/dbscan.hpp), the
// published code's lost-last-cluster defect, bad input, and zero allocations after configure.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <vector>

#include "core/algo/circle_common.hpp"
#include "core/algo/dbscan.hpp"
#include "core/base/alloc_guard.hpp"
#include "tests/unit/reversed_task_runner.hpp"

namespace sylva {
namespace {

/// Brute force: core flags by O(n^2) counts, components by flood fill in index order, borders to
/// the lowest-numbered adjacent cluster.
std::vector<std::int32_t> oracle_dbscan(const std::vector<Point3f>& pts, float eps,
                                        std::size_t min_points, bool planar,
                                        std::size_t* contested_borders) {
  const std::size_t n = pts.size();
  auto finite = [&](std::size_t i) {
    return std::isfinite(pts[i].x_m) && std::isfinite(pts[i].y_m) &&
           (planar || std::isfinite(pts[i].z_m));
  };
  auto near = [&](std::size_t a, std::size_t b) {
    const float dx = pts[a].x_m - pts[b].x_m, dy = pts[a].y_m - pts[b].y_m;
    const float dz = planar ? 0.0f : pts[a].z_m - pts[b].z_m;
    return dx * dx + dy * dy + dz * dz <= eps * eps;
  };
  std::vector<bool> core(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite(i)) continue;
    std::size_t c = 0;
    for (std::size_t j = 0; j < n; ++j) c += (finite(j) && near(i, j)) ? 1 : 0;
    core[i] = c >= min_points;
  }
  std::vector<std::int32_t> component(n, -1);
  std::int32_t next = 0;
  for (std::size_t s = 0; s < n; ++s) {
    if (!core[s] || component[s] >= 0) continue;
    std::vector<std::size_t> frontier = {s};
    component[s] = next;
    while (!frontier.empty()) {
      const std::size_t p = frontier.back();
      frontier.pop_back();
      for (std::size_t q = 0; q < n; ++q) {
        if (core[q] && component[q] < 0 && near(p, q)) {
          component[q] = next;
          frontier.push_back(q);
        }
      }
    }
    ++next;
  }
  std::vector<std::int32_t> labels = component;
  for (std::size_t i = 0; i < n; ++i) {
    if (core[i] || !finite(i)) continue;
    std::int32_t best = -1;
    bool contested = false;
    for (std::size_t j = 0; j < n; ++j) {
      if (!core[j] || !near(i, j)) continue;
      contested = contested || (best >= 0 && component[j] != best);
      if (best < 0 || component[j] < best) best = component[j];
    }
    *contested_borders += contested ? 1u : 0u;
    labels[i] = best;
  }
  return labels;
}

/// Blobs of varied density plus uniform noise: many border points and touching clusters.
std::vector<Point3f> blobs(std::uint64_t seed, std::size_t n) {
  Xoshiro256 rng(seed);
  std::vector<Point3f> pts;
  const std::size_t centres = 8;
  std::vector<Point3f> c(centres);
  for (auto& p : c) {
    p = Point3f{static_cast<float>(rng.uniform01() * 2.0),
                static_cast<float>(rng.uniform01() * 2.0),
                static_cast<float>(rng.uniform01() * 0.5)};
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (rng.uniform01() < 0.25) {
      pts.push_back(Point3f{static_cast<float>(rng.uniform01() * 2.0),
                            static_cast<float>(rng.uniform01() * 2.0),
                            static_cast<float>(rng.uniform01() * 0.5)});
      continue;
    }
    const Point3f& m = c[rng.below(static_cast<std::uint32_t>(centres))];
    const double s = 0.05 + 0.1 * rng.uniform01();
    pts.push_back(Point3f{m.x_m + static_cast<float>((rng.uniform01() - 0.5) * s * 2),
                          m.y_m + static_cast<float>((rng.uniform01() - 0.5) * s * 2),
                          m.z_m + static_cast<float>((rng.uniform01() - 0.5) * s)});
  }
  return pts;
}

TEST(Dbscan, EqualsBruteForceOracleOnRandomData) {
  std::size_t contested = 0;
  for (std::uint64_t seed : {101u, 102u, 103u, 104u, 105u}) {
    for (bool planar : {false, true}) {
      for (std::int32_t min_points : {4, 12}) {
        SCOPED_TRACE(::testing::Message()
                     << "seed " << seed << " planar " << planar << " min_points " << min_points);
        auto pts = blobs(seed, 1500);
        pts[17].y_m = std::numeric_limits<float>::quiet_NaN();
        const float eps = 0.05f;
        Dbscan dbscan(eps, min_points, pts.size(), planar);
        std::vector<std::int32_t> labels(pts.size());
        std::vector<std::uint32_t> sizes(pts.size());
        const auto stats = dbscan.cluster(pts, labels, sizes);
        ASSERT_TRUE(stats) << stats.error().describe();
        const auto want =
            oracle_dbscan(pts, eps, static_cast<std::size_t>(min_points), planar, &contested);
        ASSERT_EQ(labels, want);
        EXPECT_EQ(stats->non_finite_points, 1u);
        EXPECT_EQ(labels[17], Dbscan::kNoise);
        std::vector<std::uint32_t> want_sizes(stats->clusters, 0);
        std::size_t noise = 0;
        for (std::int32_t l : want) {
          if (l < 0) {
            ++noise;
          } else {
            ASSERT_LT(static_cast<std::size_t>(l), want_sizes.size());
            ++want_sizes[static_cast<std::size_t>(l)];
          }
        }
        EXPECT_EQ(stats->noise_points, noise);
        EXPECT_EQ(std::vector<std::uint32_t>(sizes.begin(),
                                             sizes.begin() + static_cast<long>(stats->clusters)),
                  want_sizes);
      }
    }
  }
  // Border points within reach of two clusters occurred, so the tie rule was exercised.
  std::printf("contested border points over all cases: %zu\n", contested);
  EXPECT_GT(contested, 0u);
}

using ReversedRunner = test_support::ReversedTaskRunner;

TEST(Dbscan, CorePointsFoundAsTasksGiveTheSameLabels) {
  for (std::uint64_t seed : {201u, 202u}) {
    SCOPED_TRACE(seed);
    auto pts = blobs(seed, 1500);
    pts[3].x_m = std::numeric_limits<float>::infinity();
    Dbscan dbscan(0.05, 8, pts.size());
    std::vector<std::int32_t> alone(pts.size()), tasked(pts.size());
    std::vector<std::uint32_t> sizes_alone(pts.size()), sizes_tasked(pts.size());
    ASSERT_TRUE(dbscan.cluster(pts, alone, sizes_alone));
    ReversedRunner runner;
    const auto stats = dbscan.cluster(pts, tasked, sizes_tasked, &runner);
    ASSERT_TRUE(stats);
    EXPECT_GT(runner.tasks, 1u);
    EXPECT_GT(stats->clusters, 1u);
    EXPECT_EQ(tasked, alone);
    EXPECT_EQ(sizes_tasked, sizes_alone);
    std::size_t contested = 0;
    EXPECT_EQ(tasked, oracle_dbscan(pts, 0.05f, 8, false, &contested));
  }
}

TEST(Dbscan, BorderPointGoesToTheFirstClusterThatReachesIt) {
  // Two core groups 0.16 apart with one point between them, within eps of one point of each, so
  // not core itself: it must join cluster 0 (the group with the lower indices), wherever it sits in
  // the input.
  std::vector<Point3f> pts;
  for (int i = 0; i < 5; ++i) pts.push_back(Point3f{-0.01f * static_cast<float>(i), 0, 0});
  for (int i = 0; i < 5; ++i) pts.push_back(Point3f{0.16f + 0.01f * static_cast<float>(i), 0, 0});
  pts.insert(pts.begin() + 2, Point3f{0.08f, 0, 0});  // index 2, between the groups
  Dbscan dbscan(0.085, 5, pts.size());
  std::vector<std::int32_t> labels(pts.size());
  std::vector<std::uint32_t> sizes(pts.size());
  const auto stats = dbscan.cluster(pts, labels, sizes);
  ASSERT_TRUE(stats);
  ASSERT_EQ(stats->clusters, 2u);
  EXPECT_EQ(labels[2], 0);
  EXPECT_EQ(sizes[0], 6u);
  EXPECT_EQ(sizes[1], 5u);
}

TEST(Dbscan, LastClusterOfABandIsNotLost) {
  // Regression for the published code, which drops the last cluster of each band: three stems,
  // the last one made of the highest-index points, and also a band with a single cluster.
  for (int stems : {1, 3}) {
    std::vector<Point3f> pts;
    for (int s = 0; s < stems; ++s) {
      for (int i = 0; i < 200; ++i) {
        const double a = 2.0 * 3.14159265 * i / 200.0;
        pts.push_back(Point3f{static_cast<float>(2.0 * s + 0.2 * std::cos(a)),
                              static_cast<float>(0.2 * std::sin(a)),
                              static_cast<float>(0.5 + 0.01 * (i % 7))});
      }
    }
    Dbscan dbscan(SegmentationConfig{}, pts.size());
    std::vector<std::int32_t> labels(pts.size());
    std::vector<std::uint32_t> sizes(pts.size());
    const auto stats = dbscan.cluster(pts, labels, sizes);
    ASSERT_TRUE(stats);
    ASSERT_EQ(stats->clusters, static_cast<std::size_t>(stems)) << stems << " stems";
    EXPECT_EQ(labels.back(), stems - 1);
    EXPECT_EQ(sizes[static_cast<std::size_t>(stems - 1)], 200u);
    EXPECT_EQ(stats->noise_points, 0u);
  }
}

TEST(Dbscan, BadInputIsAnErrorNamingTheField) {
  Dbscan dbscan(0.1, 5, 10);
  std::vector<Point3f> pts(11);
  std::vector<std::int32_t> labels(11);
  std::vector<std::uint32_t> sizes(11);
  const auto too_many = dbscan.cluster(pts, labels, sizes);
  ASSERT_FALSE(too_many);
  EXPECT_EQ(too_many.error().code, ErrorCode::kCapacity);
  EXPECT_NE(too_many.error().message.find("points"), std::string::npos);
  const auto wrong_labels =
      dbscan.cluster(std::span(pts).first(5), std::span(labels).first(4), sizes);
  ASSERT_FALSE(wrong_labels);
  EXPECT_NE(wrong_labels.error().message.find("labels"), std::string::npos);
  // Empty input and a too-small size buffer are fine.
  const auto empty = dbscan.cluster({}, {}, sizes);
  ASSERT_TRUE(empty);
  EXPECT_EQ(empty->clusters, 0u);
  std::vector<Point3f> two_clusters = {{0, 0, 0}, {0, 0, 0}, {1, 1, 1}, {1, 1, 1}};
  Dbscan small(0.1, 2, 4);
  std::vector<std::int32_t> l4(4);
  std::uint32_t one_size[1];
  const auto s = small.cluster(two_clusters, l4, one_size);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->clusters, 2u);
  EXPECT_EQ(s->unsized_clusters, 1u);
  EXPECT_EQ(l4[3], 1);
}

TEST(Dbscan, ClusterAllocatesNothingAfterConfigure) {
  const auto pts = blobs(201, 20000);
  Dbscan dbscan(0.05, 10, pts.size());
  std::vector<std::int32_t> labels(pts.size());
  std::vector<std::uint32_t> sizes(pts.size());
  std::size_t clusters = 0;
  const auto allocations = alloc_guard::count_allocations([&] {
    for (int round = 0; round < 2; ++round) {
      const auto stats = dbscan.cluster(pts, labels, sizes);
      clusters = stats ? stats->clusters : 0;
    }
  });
  ASSERT_TRUE(alloc_guard::hooks_installed());
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(clusters, 0u);
}

}  // namespace
}  // namespace sylva
