// NMS over band cylinders and the nearest-axis assignment, with regression tests for the
// published code's defects: no candidate skipped, no tree dropped or merged when every point is
// within reach of an axis, and a tree in a payload corner keeps its points.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "core/segmentation/voronoi_assignment.hpp"

namespace sylva {
namespace {

constexpr std::uint64_t kSeed = 99;

BandCylinder vertical(double x, double y, double r = 0.15) {
  return BandCylinder{{x, y, 0.5}, {x, y, 1.5}, r, 0.0};
}

CylinderCandidate candidate(const BandCylinder& c, double fitness, std::uint32_t band,
                            std::uint32_t id, std::uint32_t points = 100) {
  return CylinderCandidate{c, fitness, points, band, id, id};
}

TEST(Nms, KeepsTheFittestPerNeighbourhoodAndTheLastCandidate) {
  // Tree A seen in three bands (slightly different axes), tree B in one, tree C only as the very
  // last candidate of the last band (the published code never looked at that one).
  std::vector<CylinderCandidate> candidates = {
      candidate(vertical(0.0, 0.0), 3.0, 0, 0), candidate(vertical(0.05, 0.02), 8.0, 1, 1),
      candidate(vertical(-0.04, 0.03), 5.0, 2, 2), candidate(vertical(4.0, 0.0), 2.0, 0, 3),
      candidate(vertical(0.0, 6.0), 1.6, 2, 4)};
  FixedVector<BandCylinder> kept(8);
  std::uint32_t overflow = 0;
  EXPECT_EQ(suppress_non_maxima(candidates, 1.3, 1.0, kept, overflow), 3u);
  EXPECT_EQ(overflow, 0u);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_NEAR(kept[0].bottom_m.x_m, 0.05, 1e-12);  // the fittest of tree A
  EXPECT_NEAR(kept[1].bottom_m.x_m, 4.0, 1e-12);
  EXPECT_NEAR(kept[2].bottom_m.y_m, 6.0, 1e-12);  // the last candidate survives
}

TEST(Nms, LeaningAxesAreComparedAtTheReferenceHeight) {
  // Two axes 1.2 m apart at their bottoms that lean towards each other: at 1.3 m they are 0.4 m
  // apart and the weaker is suppressed; compared at their bottoms both would survive.
  const BandCylinder a{{0.0, 0.0, 0.5}, {0.5, 0.0, 1.5}, 0.15, 26.0};
  const BandCylinder b{{1.2, 0.0, 0.5}, {0.7, 0.0, 1.5}, 0.15, 26.0};
  std::vector<CylinderCandidate> candidates = {candidate(a, 2.0, 0, 0), candidate(b, 3.0, 0, 1)};
  FixedVector<BandCylinder> kept(4);
  std::uint32_t overflow = 0;
  EXPECT_EQ(suppress_non_maxima(candidates, 1.3, 1.0, kept, overflow), 1u);
  EXPECT_NEAR(kept[0].bottom_m.x_m, 1.2, 1e-12);
  // Ties in fitness: more points first, then input order; deterministic.
  std::vector<CylinderCandidate> tied = {candidate(vertical(0, 0), 2.0, 0, 0, 50),
                                         candidate(vertical(0.1, 0), 2.0, 1, 1, 80)};
  kept.clear();
  (void)suppress_non_maxima(tied, 1.3, 1.0, kept, overflow);
  EXPECT_NEAR(kept[0].bottom_m.x_m, 0.1, 1e-12);
  // Capacity: the overflow is counted, not hidden.
  std::vector<CylinderCandidate> many;
  for (std::uint32_t i = 0; i < 6; ++i) many.push_back(candidate(vertical(3.0 * i, 0), 2.0, 0, i));
  FixedVector<BandCylinder> small(4);
  overflow = 0;
  EXPECT_EQ(suppress_non_maxima(many, 1.3, 1.0, small, overflow), 4u);
  EXPECT_EQ(overflow, 2u);
}

/// Stem and crown points of a tree at (x, y): a ring of radius 0.15 m up to 8 m and a crown
/// disc of 2.5 m radius above 5 m, all within 5 m (assignment_max_distance_m) of its axis.
void add_tree(std::vector<Point3f>& points, std::vector<std::int32_t>& truth, double x, double y,
              std::int32_t id, std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * u(rng);
    const bool crown = i % 2 == 1;
    const double d = crown ? 2.5 * std::sqrt(u(rng)) : 0.15;
    const double z = crown ? 5.0 + 3.0 * u(rng) : 8.0 * u(rng);
    points.push_back({static_cast<float>(x + d * std::cos(a)),
                      static_cast<float>(y + d * std::sin(a)), static_cast<float>(z)});
    truth.push_back(id);
  }
}

TEST(VoronoiAssignment, NoTreeDroppedOrMergedWhenEveryPointIsInReach) {
  std::printf("seed %llu\n", static_cast<unsigned long long>(kSeed));
  std::mt19937_64 rng(kSeed);
  std::vector<Point3f> points;
  std::vector<std::int32_t> truth;
  // Six trees 6 m apart in a row (crowns 2.5 m: each point is nearest to its own axis), every
  // point within 5 m of some axis.
  std::vector<BandCylinder> axes;
  for (int t = 0; t < 6; ++t) {
    axes.push_back(vertical(6.0 * t, 0.0));
    add_tree(points, truth, 6.0 * t, 0.0, t, rng, 800);
  }
  std::vector<std::int32_t> labels(points.size(), 77);
  const AssignmentStats stats = assign_to_axes(points, axes, 5.0, labels);
  EXPECT_EQ(stats.assigned, points.size());
  EXPECT_EQ(stats.unassigned, 0u);
  EXPECT_EQ(labels, truth);
  std::vector<int> per_tree(6, 0);
  for (std::int32_t l : labels) ++per_tree[static_cast<std::size_t>(l)];
  for (int t = 0; t < 6; ++t) EXPECT_EQ(per_tree[static_cast<std::size_t>(t)], 800) << t;
}

TEST(VoronoiAssignment, CornerTreeKeepsItsPointsAndFarPointsAreUnassigned) {
  std::mt19937_64 rng(kSeed + 1);
  std::vector<Point3f> all;
  std::vector<std::int32_t> all_truth;
  add_tree(all, all_truth, 0.2, 0.3, 0, rng, 2000);    // at the payload's (0, 0) corner
  add_tree(all, all_truth, 10.0, 10.0, 1, rng, 2000);  // in the middle
  // The payload is the square [0, 20] x [0, 20]: only a quarter of the corner tree is in it.
  std::vector<Point3f> points;
  std::vector<std::int32_t> truth;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i].x_m >= 0 && all[i].y_m >= 0 && all[i].x_m <= 20 && all[i].y_m <= 20) {
      points.push_back(all[i]);
      truth.push_back(all_truth[i]);
    }
  }
  points.push_back({19.5f, 0.5f, 1.0f});  // 13 m from both axes: nobody's
  truth.push_back(-1);
  points.push_back({NAN, 1.0f, 1.0f});
  truth.push_back(-1);
  const std::vector<BandCylinder> axes = {vertical(0.2, 0.3), vertical(10.0, 10.0)};
  std::vector<std::int32_t> labels(points.size());
  AssignmentStats stats;
  ASSERT_TRUE(alloc_guard::hooks_installed());
  EXPECT_EQ(
      alloc_guard::count_allocations([&] { stats = assign_to_axes(points, axes, 5.0, labels); }),
      0u);
  EXPECT_EQ(labels, truth);
  EXPECT_EQ(stats.unassigned, 1u);
  EXPECT_EQ(stats.non_finite, 1u);
  EXPECT_EQ(stats.assigned, points.size() - 2);
  // A size mismatch writes nothing and says so.
  std::vector<std::int32_t> short_labels(3, 5);
  EXPECT_EQ(assign_to_axes(points, axes, 5.0, short_labels).unassigned, points.size());
  EXPECT_EQ(short_labels[0], 5);
}

TEST(VoronoiAssignment, LeaningAxisIsMeasuredAtThePointsHeight) {
  // An axis leaning 1 m per 10 m: a point 0.9 m east of its base at 10 m height belongs to it,
  // not to a vertical axis 1.5 m east of the base.
  const BandCylinder leaning{{0.0, 0.0, 0.5}, {0.1, 0.0, 1.5}, 0.15, 5.7};
  const std::vector<BandCylinder> axes = {leaning, vertical(1.5, 0.0)};
  const std::vector<Point3f> points = {{1.0f, 0.0f, 10.0f}, {1.2f, 0.0f, 0.5f}};
  std::vector<std::int32_t> labels(2);
  (void)assign_to_axes(points, axes, 5.0, labels);
  EXPECT_EQ(labels[0], 0);
  EXPECT_EQ(labels[1], 1);
}

TEST(AxisIndex, FindsTheSameAxisAsVisitingEveryAxis) {
  // Leaning axes on a plot, points from below the ground to above the crowns, some far outside
  // the axes' box, and points exactly between two axes (equal distances: the lower index).
  std::printf("seed %llu\n", static_cast<unsigned long long>(kSeed));
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<BandCylinder> axes;
  for (int a = 0; a < 150; ++a) {
    const double x = 60.0 * u(rng) - 30.0, y = 60.0 * u(rng) - 30.0;
    const double lean = 0.27 * u(rng), heading = 2.0 * std::numbers::pi * u(rng);
    axes.push_back(BandCylinder{
        {x, y, 0.5}, {x + lean * std::cos(heading), y + lean * std::sin(heading), 1.5}, 0.15, 0.0});
  }
  axes.push_back(vertical(40.0, 40.0));  // two axes 2 m apart, points on their bisector
  axes.push_back(vertical(42.0, 40.0));
  std::vector<Point3f> points;
  for (int i = 0; i < 40000; ++i) {
    points.push_back({static_cast<float>(90.0 * u(rng) - 45.0),
                      static_cast<float>(90.0 * u(rng) - 45.0),
                      static_cast<float>(32.0 * u(rng) - 1.0)});
  }
  for (int i = 0; i < 50; ++i)
    points.push_back({41.0f, 40.0f + 0.1f * static_cast<float>(i), 3.0f});
  points.push_back({500.0f, -500.0f, 2.0f});  // far outside: nothing within reach
  float z_low = points[0].z_m, z_high = z_low;
  for (const Point3f& p : points) {
    z_low = std::min(z_low, p.z_m);
    z_high = std::max(z_high, p.z_m);
  }
  AxisIndex index;
  index.configure();
  ASSERT_TRUE(index.build(axes, z_low, z_high));
  for (const double reach : {0.5, 5.0, 100.0}) {
    SCOPED_TRACE(reach);
    std::vector<std::int32_t> visiting(points.size()), indexed(points.size());
    const AssignmentStats a = assign_to_axes(points, axes, reach, visiting);
    const AssignmentStats b = assign_to_axes(points, axes, reach, indexed, &index);
    EXPECT_EQ(a.assigned, b.assigned);
    EXPECT_EQ(a.unassigned, b.unassigned);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < points.size(); ++i) differ += visiting[i] != indexed[i] ? 1 : 0;
    EXPECT_EQ(differ, 0u);
    EXPECT_GT(a.assigned, 0u);
    if (reach >= 5.0) {
      EXPECT_EQ(indexed[points.size() - 51], 150);  // on the bisector: the lower index
      EXPECT_EQ(indexed[points.size() - 1], -1);
    }
  }
  // A point outside the indexed heights is measured against every axis, as without the index.
  const std::vector<Point3f> high = {{0.0f, 0.0f, z_high + 50.0f}};
  std::vector<std::int32_t> l1(1), l2(1);
  (void)assign_to_axes(high, axes, 100.0, l1);
  (void)assign_to_axes(high, axes, 100.0, l2, &index);
  EXPECT_EQ(l1[0], l2[0]);
}

TEST(AxisIndex, TooManyCellsLeaveItUnbuiltAndTheAssignmentUnchanged) {
  // Axes leaning far over a tall height range cover more cells than the index holds.
  std::vector<BandCylinder> axes;
  for (int a = 0; a < 64; ++a) {
    const double x = 4.0 * a;
    axes.push_back(BandCylinder{{x, 0.0, 0.0}, {x + 0.9, 0.9, 1.0}, 0.15, 0.0});
  }
  AxisIndex index;
  index.configure();
  EXPECT_FALSE(index.build(axes, 0.0, 500.0));
  EXPECT_FALSE(index.built());
  const std::vector<Point3f> points = {{1.0f, 0.0f, 0.0f}, {9.0f, 0.5f, 0.5f}};
  std::vector<std::int32_t> a(2), b(2);
  (void)assign_to_axes(points, axes, 5.0, a);
  (void)assign_to_axes(points, axes, 5.0, b, &index);
  EXPECT_EQ(a, b);
}

}  // namespace
}  // namespace sylva
