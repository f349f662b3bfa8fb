// TreeManager: association, quantised storage, loop-closure realignment and merging, coverage.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "core/geometry/pose_math.hpp"
#include "core/tree/tree_manager.hpp"

namespace sylva {
namespace {

constexpr StampNs kS = 1'000'000'000;

Pose at(double x, double y, double yaw = 0.0) {
  return Pose{{x, y, 0.0}, {std::cos(yaw / 2), 0.0, 0.0, std::sin(yaw / 2)}};
}

/// Points on a vertical stem of radius r at map position (mx, my), expressed in the sensor frame
/// of `sensor_pose` (as a payload would deliver them), facing the sensor.
std::vector<Point3f> stem_points(double mx, double my, double r, const Pose& sensor_pose) {
  const Eigen::Isometry3d map_from_sensor = to_isometry(sensor_pose);
  const Eigen::Isometry3d sensor_from_map = map_from_sensor.inverse();
  std::vector<Point3f> out;
  for (int k = 0; k < 20; ++k) {
    for (int a = 0; a < 36; ++a) {
      const double angle = 2 * std::numbers::pi * a / 36;
      const Eigen::Vector3d p =
          sensor_from_map *
          Eigen::Vector3d(mx + r * std::cos(angle), my + r * std::sin(angle), 0.5 + 0.1 * k);
      out.push_back(
          {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
    }
  }
  return out;
}

ClusterInput cluster_of(StampNs stamp, const std::vector<Point3f>& points, double mx, double my,
                        const Pose& sensor_pose) {
  const Eigen::Vector3d axis = to_isometry(sensor_pose).inverse() * Eigen::Vector3d(mx, my, 1.3);
  ClusterInput c;
  c.payload_stamp_ns = stamp;
  c.points_sensor = points;
  c.axis_point_sensor = {static_cast<float>(axis.x()), static_cast<float>(axis.y()),
                         static_cast<float>(axis.z())};
  c.radius_m = 0.2f;
  return c;
}

TreeManagerCapacity small_capacity() {
  TreeManagerCapacity cap;
  cap.max_trees = 100;
  cap.max_clusters = 1000;
  cap.max_cluster_points = 200'000;
  cap.max_payloads = 100;
  cap.max_path_samples = 10'000;
  return cap;
}

class TreeManagerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(
        manager.configure(TreeManagerConfig{}, ReconstructionConfig{}, 20.0, small_capacity()));
  }
  /// Payloads at 1 s and 2 s from p1 and p2, each with a cluster of each of the three trees.
  void see_the_trees_from(const Pose& p1, const Pose& p2, const PoseGraphView& poses) {
    ASSERT_TRUE(manager.add_payload(1 * kS, {}));
    ASSERT_TRUE(manager.add_payload(2 * kS, {}));
    for (const auto& [stamp, pose] : {std::pair{1 * kS, p1}, std::pair{2 * kS, p2}}) {
      for (const auto& t : trees_xy)
        ASSERT_NO_FATAL_FAILURE(add_stem(stamp, t[0], t[1], pose, poses));
    }
  }
  /// A cluster of the stem at (x, y), radius 0.2 m, seen from `sensor` by the payload at `stamp`.
  void add_stem(StampNs stamp, double x, double y, const Pose& sensor, const PoseGraphView& poses) {
    const auto pts = stem_points(x, y, 0.2, sensor);
    ASSERT_TRUE(manager.add_cluster(cluster_of(stamp, pts, x, y, sensor), poses));
  }
  /// realign(poses, follow_rigid_moves = true) allocates nothing, marks no tree, and follows all
  /// three trees, each kept reconstructed and moved by (dx, dy, dz).
  void expect_all_followed(const PoseGraphView& poses, double dx, double dy, double dz) {
    std::uint32_t changed = 0;
    const std::uint64_t allocations =
        alloc_guard::count_allocations([&] { changed = manager.realign(poses, true); });
    EXPECT_EQ(allocations, 0u);
    EXPECT_EQ(changed, 0u);
    ASSERT_EQ(manager.rigid_moves().size(), 3u);
    for (const TreeManager::RigidMove& m : manager.rigid_moves()) {
      EXPECT_TRUE(manager.tree(m.tree_id)->reconstructed);
      EXPECT_NEAR(m.shift_m.x_m, dx, 1e-6);
      EXPECT_NEAR(m.shift_m.y_m, dy, 1e-6);
      EXPECT_NEAR(m.shift_m.z_m, dz, 1e-6);
    }
  }
  TreeManager manager;
  const double trees_xy[3][2] = {{5.0, 0.0}, {8.0, 3.0}, {6.0, -4.0}};
};

TEST_F(TreeManagerTest, TwoPayloadsOfTheSameTreesMakeThreeTrees) {
  const Pose p1 = at(0, 0), p2 = at(2, 1, 0.3);
  PoseGraphView poses(1, {{1 * kS, p1}, {2 * kS, p2}});
  see_the_trees_from(p1, p2, poses);
  EXPECT_EQ(manager.alive_tree_count(), 3u);
  for (const TreeRecord& t : manager.trees()) {
    EXPECT_EQ(t.cluster_count, 2u);
  }
  EXPECT_NEAR(manager.trees()[1].position_map.x_m, 8.0, 1e-3);
  EXPECT_NEAR(manager.trees()[1].position_map.y_m, 3.0, 1e-3);
}

TEST_F(TreeManagerTest, PayloadCountIsTheDistinctPayloadsOfATreesClusters) {
  const Pose p1 = at(0, 0), p2 = at(2, 1, 0.3);
  PoseGraphView poses(1, {{1 * kS, p1}, {2 * kS, p2}});
  see_the_trees_from(p1, p2, poses);
  EXPECT_EQ(manager.payload_count(), 2u);
  for (const TreeRecord& t : manager.trees()) EXPECT_EQ(t.payload_count, 2u);
  // A second cluster of the first tree from payload 2 adds a cluster, not a payload; a third
  // payload adds one.
  ASSERT_NO_FATAL_FAILURE(add_stem(2 * kS, 5.05, 0.0, p2, poses));
  EXPECT_EQ(manager.tree(0)->cluster_count, 3u);
  EXPECT_EQ(manager.tree(0)->payload_count, 2u);
  ASSERT_TRUE(manager.add_payload(3 * kS, {}));
  PoseGraphView three(1, {{1 * kS, p1}, {2 * kS, p2}, {3 * kS, p1}});
  ASSERT_NO_FATAL_FAILURE(add_stem(3 * kS, 5.0, 0.0, p1, three));
  EXPECT_EQ(manager.tree(0)->payload_count, 3u);
  EXPECT_EQ(manager.tree(1)->payload_count, 2u);
  EXPECT_EQ(manager.payload_count(), 3u);
}

TEST_F(TreeManagerTest, StoredPointsRoundTripWithinHalfAQuantum) {
  const Pose p = at(1, 2, 0.5);
  PoseGraphView poses(1, {{1 * kS, p}});
  ASSERT_TRUE(manager.add_payload(1 * kS, {}));
  const auto pts = stem_points(5, 0, 0.2, p);
  ASSERT_TRUE(manager.add_cluster(cluster_of(1 * kS, pts, 5, 0, p), poses));
  FixedVector<Point3d> out(pts.size());
  ASSERT_TRUE(manager.cluster_points_map(0, poses, out));
  ASSERT_EQ(out.size(), pts.size());
  const Eigen::Isometry3d iso = to_isometry(p);
  double worst = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d truth = iso * Eigen::Vector3d(pts[i].x_m, pts[i].y_m, pts[i].z_m);
    worst = std::max(worst, (truth - Eigen::Vector3d(out[i].x_m, out[i].y_m, out[i].z_m)).norm());
  }
  EXPECT_LT(worst, 0.001);  // 1 mm quantum: at most sqrt(3)/2 mm plus float rounding
  EXPECT_EQ(manager.stats().points_clipped, 0u);
}

TEST_F(TreeManagerTest, LoopClosureRealignsAndMergesDuplicates) {
  // The odometry puts the second payload 1.5 m off; the trees appear twice.
  const Pose truth2 = at(2, 1);
  const Pose drifted2 = at(3.5, 1);
  PoseGraphView odometry(1, {{1 * kS, at(0, 0)}, {2 * kS, drifted2}});
  ASSERT_TRUE(manager.add_payload(1 * kS, {}));
  ASSERT_TRUE(manager.add_payload(2 * kS, {}));
  for (const auto& t : trees_xy) {
    const auto pts = stem_points(t[0], t[1], 0.2, at(0, 0));
    ASSERT_TRUE(manager.add_cluster(cluster_of(1 * kS, pts, t[0], t[1], at(0, 0)), odometry));
  }
  for (const auto& t : trees_xy) {
    // Observed from the true pose, stored in the sensor frame: mapped with the drifted pose, it
    // lands 1.5 m east of the truth.
    const auto pts = stem_points(t[0], t[1], 0.2, truth2);
    ASSERT_TRUE(manager.add_cluster(cluster_of(2 * kS, pts, t[0], t[1], truth2), odometry));
  }
  EXPECT_EQ(manager.alive_tree_count(), 6u);

  PoseGraphView corrected(2, {{1 * kS, at(0, 0)}, {2 * kS, truth2}});
  std::uint64_t allocations = 0;
  std::uint32_t changed = 0;
  allocations = alloc_guard::count_allocations([&] { changed = manager.realign(corrected); });
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(manager.alive_tree_count(), 3u);
  EXPECT_EQ(changed, 3u);
  EXPECT_EQ(manager.stats().merges, 3u);
  for (const TreeRecord& t : manager.trees()) {
    if (!t.alive) continue;
    EXPECT_EQ(t.cluster_count, 2u);
    EXPECT_EQ(t.payload_count, 2u);  // the merged trees' payloads
    bool near_truth = false;
    for (const auto& xy : trees_xy) {
      near_truth =
          near_truth || std::hypot(t.position_map.x_m - xy[0], t.position_map.y_m - xy[1]) < 0.01;
    }
    EXPECT_TRUE(near_truth) << t.position_map.x_m << " " << t.position_map.y_m;
  }
}

TEST_F(TreeManagerTest, ATreeWhoseClustersMoveTogetherIsFollowedNotReconstructed) {
  // Reconstruction without the alignment on the axis: every shift of a cluster reaches the stem.
  ReconstructionConfig unaligned;
  unaligned.align_clusters_on_axis = false;
  ASSERT_TRUE(manager.configure(TreeManagerConfig{}, unaligned, 20.0, small_capacity()));
  // Two payloads see the three trees; all are reconstructed under version 1.
  const Pose p1 = at(0, 0), p2 = at(2, 1, 0.3);
  PoseGraphView poses(1, {{1 * kS, p1}, {2 * kS, p2}});
  see_the_trees_from(p1, p2, poses);
  ASSERT_EQ(manager.alive_tree_count(), 3u);
  for (std::uint32_t t = 0; t < 3; ++t) manager.mark_reconstructed(t, 1);
  const auto moved = [](const Pose& p, double dx, double dy) {
    Pose q = p;
    q.translation_m.x_m += dx;
    q.translation_m.y_m += dy;
    return q;
  };

  // Version 2 moves both payloads by the same 0.3 m: every tree moves rigidly.
  PoseGraphView together(2, {{1 * kS, moved(p1, 0.3, -0.1)}, {2 * kS, moved(p2, 0.3, -0.1)}});
  ASSERT_NO_FATAL_FAILURE(expect_all_followed(together, 0.3, -0.1, 0.0));

  // Version 3 moves the second payload 5 cm relative to the first (beyond the 2 cm of
  // rigid_follow_tolerance_m): its clusters no longer agree with the first payload's, so every
  // tree needs its reconstruction again.
  ASSERT_LT(TreeManagerConfig{}.rigid_follow_tolerance_m, 0.05);
  PoseGraphView apart(3, {{1 * kS, moved(p1, 0.3, -0.1)}, {2 * kS, moved(p2, 0.35, -0.1)}});
  EXPECT_EQ(manager.realign(apart, true), 3u);
  EXPECT_TRUE(manager.rigid_moves().empty());
  for (std::uint32_t t = 0; t < 3; ++t) EXPECT_FALSE(manager.tree(t)->reconstructed);

  // Without follow_rigid_moves a rigid move marks the trees too (what `sylva process` does).
  for (std::uint32_t t = 0; t < 3; ++t) manager.mark_reconstructed(t, 3);
  PoseGraphView again(4, {{1 * kS, moved(p1, 0.5, -0.1)}, {2 * kS, moved(p2, 0.52, -0.1)}});
  EXPECT_EQ(manager.realign(again), 3u);
  EXPECT_TRUE(manager.rigid_moves().empty());

  // A common tilt of 0.5 deg (a roll of both poses about the map origin): the axis points, 1.3 m
  // up, move by about 1 cm and nearly alike, but the stems lean 9 cm more at 10 m, so they are
  // reconstructed, not followed.
  for (std::uint32_t t = 0; t < 3; ++t) manager.mark_reconstructed(t, 4);
  const auto rolled = [](const Pose& p, double roll_rad) {
    const Eigen::Isometry3d r(Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()));
    return from_isometry(r * to_isometry(p));
  };
  const double roll = 0.5 * std::numbers::pi / 180.0;
  PoseGraphView tilted(5, {{1 * kS, rolled(moved(p1, 0.5, -0.1), roll)},
                           {2 * kS, rolled(moved(p2, 0.52, -0.1), roll)}});
  EXPECT_EQ(manager.realign(tilted, true), 3u);
  EXPECT_TRUE(manager.rigid_moves().empty());

  // At most four follows in a row: then the tree is reconstructed (each may err by 2.5 mm).
  for (std::uint32_t t = 0; t < 3; ++t) manager.mark_reconstructed(t, 5);
  std::uint32_t followed = 0;
  for (int k = 1; k <= 5; ++k) {
    PoseGraphView step(static_cast<std::uint64_t>(5 + k),
                       {{1 * kS, rolled(moved(p1, 0.5 + 0.01 * k, -0.1), roll)},
                        {2 * kS, rolled(moved(p2, 0.52 + 0.01 * k, -0.1), roll)}});
    const std::uint32_t changed_now = manager.realign(step, true);
    if (k <= 4) {
      EXPECT_EQ(changed_now, 0u) << "update " << k;
      followed += static_cast<std::uint32_t>(manager.rigid_moves().size());
    } else {
      EXPECT_EQ(changed_now, 3u);
    }
  }
  EXPECT_EQ(followed, 12u);
}

TEST_F(TreeManagerTest, AlignedOnTheAxisOnlyVerticalShiftsAndTiltsOfClustersReachTheStem) {
  // Reconstruction aligns each cluster on its tree's axis point (the default): a cluster's own
  // horizontal shift is taken out before the slices are cut, so clusters that moved apart
  // horizontally still give the same stem, moved by the mean of their shifts.
  ASSERT_TRUE(ReconstructionConfig{}.align_clusters_on_axis);
  const Pose p1 = at(0, 0), p2 = at(2, 1, 0.3);
  PoseGraphView poses(1, {{1 * kS, p1}, {2 * kS, p2}});
  see_the_trees_from(p1, p2, poses);
  ASSERT_EQ(manager.alive_tree_count(), 3u);
  for (std::uint32_t t = 0; t < 3; ++t) manager.mark_reconstructed(t, 1);
  const auto moved = [](const Pose& p, double dx, double dy, double dz) {
    Pose q = p;
    q.translation_m.x_m += dx;
    q.translation_m.y_m += dy;
    q.translation_m.z_m += dz;
    return q;
  };
  const auto mark_all = [&](std::uint64_t version) {
    for (std::uint32_t t = 0; t < 3; ++t) manager.mark_reconstructed(t, version);
  };

  // Version 2 moves the payloads 5 cm apart horizontally (beyond the 2 cm tolerance, which the
  // unaligned test reconstructs): followed, by the mean of the two shifts.
  ASSERT_LT(TreeManagerConfig{}.rigid_follow_tolerance_m, 0.05);
  PoseGraphView apart(
      2, {{1 * kS, moved(p1, 0.30, -0.10, 0.0)}, {2 * kS, moved(p2, 0.35, -0.06, 0.0)}});
  ASSERT_NO_FATAL_FAILURE(expect_all_followed(apart, 0.325, -0.08, 0.0));

  // Version 3 lifts the second payload 5 cm against the first: the slices of its clusters would
  // be cut 5 cm apart, so every tree is reconstructed.
  mark_all(2);
  PoseGraphView lifted(
      3, {{1 * kS, moved(p1, 0.30, -0.10, 0.0)}, {2 * kS, moved(p2, 0.35, -0.06, 0.05)}});
  EXPECT_EQ(manager.realign(lifted, true), 3u);
  EXPECT_TRUE(manager.rigid_moves().empty());
  for (std::uint32_t t = 0; t < 3; ++t) EXPECT_FALSE(manager.tree(t)->reconstructed);

  // Version 4 lifts both alike by 3 cm more: followed, the terrain height raised by 3 cm.
  mark_all(3);
  PoseGraphView both(
      4, {{1 * kS, moved(p1, 0.30, -0.10, 0.03)}, {2 * kS, moved(p2, 0.35, -0.06, 0.08)}});
  ASSERT_NO_FATAL_FAILURE(expect_all_followed(both, 0.0, 0.0, 0.03));

  // A tilt of one payload by 0.5 deg (a roll about the map origin): the stem its clusters give
  // leans 9 cm more at 10 m than the other payload's, so every tree is reconstructed.
  mark_all(4);
  const Eigen::Isometry3d roll(
      Eigen::AngleAxisd(0.5 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitX()));
  PoseGraphView tilted(5,
                       {{1 * kS, moved(p1, 0.30, -0.10, 0.03)},
                        {2 * kS, from_isometry(roll * to_isometry(moved(p2, 0.35, -0.06, 0.08)))}});
  EXPECT_EQ(manager.realign(tilted, true), 3u);
  EXPECT_TRUE(manager.rigid_moves().empty());
}

TEST_F(TreeManagerTest, AYawCorrectionOfAPitchedSensorIsNotATilt) {
  // The scanner is pitched 20 deg nose down (the simulator's mount). A loop closure turns the
  // second payload by 1 deg of yaw about its sensor: a vertical stem stays vertical, so with the
  // clusters aligned on their axis points every tree keeps its result. A lever along the sensor's
  // z (tilted 20 deg) would have swung 10 m * 0.017 * sin 20 deg = 6 cm sideways and called it a
  // tilt.
  const auto pitched = [](double x, double y, double yaw) {
    const Eigen::Isometry3d level = to_isometry(at(x, y, yaw));
    return from_isometry(level * Eigen::Isometry3d(Eigen::AngleAxisd(
                                     20.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitY())));
  };
  const Pose p1 = pitched(0, 0, 0.0), p2 = pitched(2, 1, 0.3);
  PoseGraphView poses(1, {{1 * kS, p1}, {2 * kS, p2}});
  see_the_trees_from(p1, p2, poses);
  ASSERT_EQ(manager.alive_tree_count(), 3u);
  for (std::uint32_t t = 0; t < 3; ++t) manager.mark_reconstructed(t, 1);
  const double one_deg = std::numbers::pi / 180.0;
  PoseGraphView turned(2, {{1 * kS, p1}, {2 * kS, pitched(2, 1, 0.3 + one_deg)}});
  EXPECT_EQ(manager.realign(turned, true), 0u);
  EXPECT_EQ(manager.rigid_moves().size(), 3u);
  // A 1 deg roll of the same payload does tilt its stems (17 cm at 10 m): reconstructed.
  for (std::uint32_t t = 0; t < 3; ++t) manager.mark_reconstructed(t, 2);
  const Eigen::Isometry3d roll(Eigen::AngleAxisd(one_deg, Eigen::Vector3d::UnitX()));
  PoseGraphView rolled(
      3, {{1 * kS, p1}, {2 * kS, from_isometry(to_isometry(pitched(2, 1, 0.3 + one_deg)) * roll)}});
  EXPECT_EQ(manager.realign(rolled, true), 3u);
  EXPECT_TRUE(manager.rigid_moves().empty());
}

TEST_F(TreeManagerTest, FittedStemsThatCoincideMergeUnlessOnePayloadSawBoth) {
  // Payload 2's pose is 0.9 m off: its cluster of the stem at (5, 0) lands beyond the
  // association radius (0.75 m) and the merge distance (0.5 m), a second tree.
  const Pose p1 = at(0, 0), truth2 = at(2, 1), off2 = at(2.9, 1);
  PoseGraphView poses(1, {{1 * kS, p1}, {2 * kS, off2}, {3 * kS, p1}});
  for (StampNs s : {1 * kS, 2 * kS, 3 * kS}) ASSERT_TRUE(manager.add_payload(s, {}));
  ASSERT_NO_FATAL_FAILURE(add_stem(1 * kS, 5, 0, p1, poses));
  ASSERT_NO_FATAL_FAILURE(add_stem(2 * kS, 5, 0, truth2, poses));
  // Payload 3 sees two stems 0.8 m apart, side by side in one cloud.
  ASSERT_NO_FATAL_FAILURE(add_stem(3 * kS, 10, 5, p1, poses));
  ASSERT_NO_FATAL_FAILURE(add_stem(3 * kS, 10.8, 5, p1, poses));
  ASSERT_EQ(manager.alive_tree_count(), 4u);
  EXPECT_FALSE(manager.share_payload(0, 1));
  EXPECT_TRUE(manager.share_payload(2, 3));
  for (std::uint32_t t = 0; t < 4; ++t) manager.mark_reconstructed(t, 1);

  // Fitted where the reconstruction (each slice aligned on its clusters' circles) puts them.
  std::vector<FittedStem> stems{{true, 5.0, 0.0, 0.40},
                                {true, 5.1, 0.0, 0.25},
                                {true, 10.0, 5.0, 0.40},
                                {true, 10.6, 5.0, 0.40}};
  // DBH 25 cm against 40 cm: two stems.
  EXPECT_EQ(manager.merge_coinciding_stems(stems), 0u);
  // 0.8 m apart: beyond the association radius.
  stems[1] = {true, 5.8, 0.0, 0.42};
  EXPECT_EQ(manager.merge_coinciding_stems(stems), 0u);
  // Within 0.1 m and 5 % of DBH: one stem. Trees 2 and 3 agree too, but one payload saw both.
  stems[1] = {true, 5.1, 0.0, 0.42};
  std::uint32_t merged = 0;
  const std::uint64_t allocations =
      alloc_guard::count_allocations([&] { merged = manager.merge_coinciding_stems(stems); });
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(merged, 1u);
  EXPECT_EQ(manager.alive_tree_count(), 3u);
  ASSERT_NE(manager.tree(0), nullptr);
  EXPECT_EQ(manager.tree(1), nullptr);  // the larger id dies
  EXPECT_EQ(manager.tree(0)->cluster_count, 2u);
  EXPECT_FALSE(manager.tree(0)->reconstructed);  // to be fitted again from both clusters
  EXPECT_TRUE(manager.tree(2)->reconstructed);
  EXPECT_EQ(manager.stats().stem_merges, 1u);
  EXPECT_EQ(manager.stats().merges, 1u);
}

TEST_F(TreeManagerTest, StemMergingOffAtZeroTolerance) {
  TreeManagerConfig config;
  config.stem_merge_dbh_tolerance_fraction = 0.0;
  ASSERT_TRUE(manager.configure(config, ReconstructionConfig{}, 20.0, small_capacity()));
  const Pose p1 = at(0, 0), truth2 = at(2, 1), off2 = at(2.9, 1);
  PoseGraphView poses(1, {{1 * kS, p1}, {2 * kS, off2}});
  for (StampNs s : {1 * kS, 2 * kS}) ASSERT_TRUE(manager.add_payload(s, {}));
  ASSERT_NO_FATAL_FAILURE(add_stem(1 * kS, 5, 0, p1, poses));
  ASSERT_NO_FATAL_FAILURE(add_stem(2 * kS, 5, 0, truth2, poses));
  const std::vector<FittedStem> stems{{true, 5.0, 0.0, 0.40}, {true, 5.0, 0.0, 0.40}};
  EXPECT_EQ(manager.merge_coinciding_stems(stems), 0u);
  EXPECT_EQ(manager.alive_tree_count(), 2u);
}

TEST_F(TreeManagerTest, AlignmentShiftPutsEachClustersAxisOnItsTree) {
  // Payload 2 is placed 0.4 m east: its cluster joins the tree (within 0.75 m), whose position
  // is the mean, 0.2 m from each.
  const Pose p1 = at(0, 0), truth2 = at(2, 1), off2 = at(2.4, 1);
  PoseGraphView poses(1, {{1 * kS, p1}, {2 * kS, off2}});
  for (StampNs s : {1 * kS, 2 * kS}) ASSERT_TRUE(manager.add_payload(s, {}));
  ASSERT_NO_FATAL_FAILURE(add_stem(1 * kS, 5, 0, p1, poses));
  ASSERT_NO_FATAL_FAILURE(add_stem(2 * kS, 5, 0, truth2, poses));
  ASSERT_EQ(manager.alive_tree_count(), 1u);
  EXPECT_NEAR(manager.tree(0)->position_map.x_m, 5.2, 1e-3);
  const Point3d s0 = manager.cluster_alignment_shift(0);
  const Point3d s1 = manager.cluster_alignment_shift(1);
  EXPECT_NEAR(s0.x_m, 0.2, 1e-3);
  EXPECT_NEAR(s1.x_m, -0.2, 1e-3);
  EXPECT_NEAR(s0.y_m, 0.0, 1e-3);
  EXPECT_EQ(s0.z_m, 0.0);  // XY only: the terrain sets the heights
  // Shifted, both clusters' points ring the same axis.
  FixedVector<Point3d> out(stem_points(5, 0, 0.2, p1).size());
  for (std::uint32_t c = 0; c < 2; ++c) {
    ASSERT_TRUE(manager.cluster_points_map(c, poses, out, manager.cluster_alignment_shift(c)));
    double sx = 0, sy = 0;
    for (const Point3d& p : out) {
      sx += p.x_m;
      sy += p.y_m;
    }
    EXPECT_NEAR(sx / static_cast<double>(out.size()), 5.2, 2e-3) << "cluster " << c;
    EXPECT_NEAR(sy / static_cast<double>(out.size()), 0.0, 2e-3) << "cluster " << c;
  }
  EXPECT_EQ(manager.cluster_alignment_shift(99).x_m, 0.0);  // unknown index
}

TEST_F(TreeManagerTest, ASaplingBesideAStemDoesNotJoinItsTree) {
  // A 3 cm sapling 0.5 m from a 20 cm stem: within the association radius, but no cluster of
  // that stem. It makes its own tree, and the stem's position stays on the stem.
  const Pose p = at(0, 0);
  PoseGraphView poses(1, {{1 * kS, p}, {2 * kS, p}});
  for (StampNs s : {1 * kS, 2 * kS}) ASSERT_TRUE(manager.add_payload(s, {}));
  const auto stem = stem_points(5, 0, 0.2, p);
  const auto sapling = stem_points(5.5, 0, 0.03, p);
  ASSERT_TRUE(manager.add_cluster(cluster_of(1 * kS, stem, 5, 0, p), poses));
  ClusterInput thin = cluster_of(2 * kS, sapling, 5.5, 0, p);
  thin.radius_m = 0.03f;
  ASSERT_TRUE(manager.add_cluster(thin, poses));
  EXPECT_EQ(manager.alive_tree_count(), 2u);
  EXPECT_NEAR(manager.tree(0)->position_map.x_m, 5.0, 1e-3);
  // A cluster of the stem with a radius within the factor (2.5) joins it.
  ClusterInput again = cluster_of(2 * kS, stem, 5.05, 0, p);
  again.radius_m = 0.12f;
  ASSERT_EQ(*manager.add_cluster(again, poses), 0u);

  // With the gate off (the paper), the sapling joins the stem's tree and pulls its mean axis.
  TreeManagerConfig any;
  any.association_max_radius_ratio = 0.0;
  ASSERT_TRUE(manager.configure(any, ReconstructionConfig{}, 20.0, small_capacity()));
  for (StampNs s : {1 * kS, 2 * kS}) ASSERT_TRUE(manager.add_payload(s, {}));
  ASSERT_TRUE(manager.add_cluster(cluster_of(1 * kS, stem, 5, 0, p), poses));
  ASSERT_TRUE(manager.add_cluster(thin, poses));
  EXPECT_EQ(manager.alive_tree_count(), 1u);
  EXPECT_NEAR(manager.tree(0)->position_map.x_m, 5.25, 1e-3);
}

TEST_F(TreeManagerTest, ALoopClosureDoesNotMergeASaplingIntoTheStemBesideIt) {
  // A 3 cm sapling 0.3 m from a 20 cm stem, seen by a payload whose odometry put it 1.5 m off.
  // Corrected, the two trees lie within merge_distance_m (0.5 m), but their radii disagree by
  // more than association_max_radius_ratio: the same gate as a cluster's, so two trees stay.
  const Pose truth2 = at(2, 1);
  const auto stem = stem_points(5, 0, 0.2, at(0, 0));
  const auto sapling = stem_points(5.3, 0, 0.03, truth2);
  const auto run = [&](const TreeManagerConfig& config) {
    ASSERT_TRUE(manager.configure(config, ReconstructionConfig{}, 20.0, small_capacity()));
    PoseGraphView odometry(1, {{1 * kS, at(0, 0)}, {2 * kS, at(3.5, 1)}});
    for (StampNs s : {1 * kS, 2 * kS}) ASSERT_TRUE(manager.add_payload(s, {}));
    ASSERT_TRUE(manager.add_cluster(cluster_of(1 * kS, stem, 5, 0, at(0, 0)), odometry));
    ClusterInput thin = cluster_of(2 * kS, sapling, 5.3, 0, truth2);
    thin.radius_m = 0.03f;
    ASSERT_TRUE(manager.add_cluster(thin, odometry));
    ASSERT_EQ(manager.alive_tree_count(), 2u);
    (void)manager.realign(PoseGraphView(2, {{1 * kS, at(0, 0)}, {2 * kS, truth2}}));
  };
  ASSERT_NO_FATAL_FAILURE(run(TreeManagerConfig{}));
  EXPECT_EQ(manager.alive_tree_count(), 2u);
  EXPECT_EQ(manager.stats().merges, 0u);
  EXPECT_NEAR(manager.tree(0)->position_map.x_m, 5.0, 1e-3);
  EXPECT_NEAR(manager.tree(1)->position_map.x_m, 5.3, 1e-3);

  // With the gate off (the paper), they merge.
  TreeManagerConfig any;
  any.association_max_radius_ratio = 0.0;
  ASSERT_NO_FATAL_FAILURE(run(any));
  EXPECT_EQ(manager.alive_tree_count(), 1u);
  EXPECT_EQ(manager.stats().merges, 1u);
}

TEST_F(TreeManagerTest, ClusterWithoutPoseIsRejectedAndCounted) {
  PoseGraphView poses(1, {{1 * kS, at(0, 0)}});
  ASSERT_TRUE(manager.add_payload(5 * kS, {}));
  const auto pts = stem_points(5, 0, 0.2, at(0, 0));
  auto r = manager.add_cluster(cluster_of(5 * kS, pts, 5, 0, at(0, 0)), poses);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(manager.stats().clusters_rejected_no_pose, 1u);
  EXPECT_EQ(manager.alive_tree_count(), 0u);
}

TEST_F(TreeManagerTest, CoverageFromAHalfCircleWalk) {
  // The sensor walks a half circle of radius 12 m around a tree at the origin.
  PoseGraphView poses(1, {{1 * kS, at(0, 0)}});
  std::vector<Point3f> path;
  for (int i = 0; i <= 18; ++i) {
    const double a = std::numbers::pi * i / 18;
    path.push_back({static_cast<float>(12 * std::cos(a)), static_cast<float>(12 * std::sin(a)), 0});
  }
  ASSERT_TRUE(manager.add_payload(1 * kS, path));
  const auto pts = stem_points(0, 0, 0.2, at(0, 0));
  auto id = manager.add_cluster(cluster_of(1 * kS, pts, 0, 0, at(0, 0)), poses);
  ASSERT_TRUE(id);
  const Coverage cov = manager.coverage(*id, poses);
  EXPECT_NEAR(cov.angle_rad, std::numbers::pi, 1e-6);
  EXPECT_NEAR(cov.max_sensor_distance_m, 12.0, 1e-3);
  EXPECT_EQ(cov.samples, 19u);
  EXPECT_TRUE(manager.needs_reconstruction(*id, poses));  // 12 m >= 10 m and pi >= pi
  manager.mark_reconstructed(*id, poses.version());
  EXPECT_FALSE(manager.needs_reconstruction(*id, poses));
}

TEST_F(TreeManagerTest, QuarterCircleIsNotEnoughCoverage) {
  PoseGraphView poses(1, {{1 * kS, at(0, 0)}});
  std::vector<Point3f> path;
  for (int i = 0; i <= 9; ++i) {
    const double a = std::numbers::pi / 2 * i / 9;
    path.push_back({static_cast<float>(12 * std::cos(a)), static_cast<float>(12 * std::sin(a)), 0});
  }
  ASSERT_TRUE(manager.add_payload(1 * kS, path));
  const auto pts = stem_points(0, 0, 0.2, at(0, 0));
  auto id = manager.add_cluster(cluster_of(1 * kS, pts, 0, 0, at(0, 0)), poses);
  ASSERT_TRUE(id);
  EXPECT_NEAR(manager.coverage(*id, poses).angle_rad, std::numbers::pi / 2, 1e-6);
  EXPECT_FALSE(manager.needs_reconstruction(*id, poses));
}

TEST_F(TreeManagerTest, AddingClustersAllocatesNothing) {
  const Pose p = at(0, 0);
  PoseGraphView poses(1, {{1 * kS, p}});
  ASSERT_TRUE(manager.add_payload(1 * kS, {}));
  const auto pts = stem_points(5, 0, 0.2, p);
  const ClusterInput c = cluster_of(1 * kS, pts, 5, 0, p);
  const auto allocations = alloc_guard::count_allocations([&] {
    for (int i = 0; i < 50; ++i) (void)manager.add_cluster(c, poses);
  });
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(manager.alive_tree_count(), 1u);
}

TEST_F(TreeManagerTest, CapacityIsReportedNotExceeded) {
  TreeManagerCapacity cap = small_capacity();
  cap.max_cluster_points = 1000;
  ASSERT_TRUE(manager.configure(TreeManagerConfig{}, ReconstructionConfig{}, 20.0, cap));
  PoseGraphView poses(1, {{1 * kS, at(0, 0)}});
  ASSERT_TRUE(manager.add_payload(1 * kS, {}));
  const auto pts = stem_points(5, 0, 0.2, at(0, 0));  // 720 points
  EXPECT_TRUE(manager.add_cluster(cluster_of(1 * kS, pts, 5, 0, at(0, 0)), poses));
  auto second = manager.add_cluster(cluster_of(1 * kS, pts, 5, 0, at(0, 0)), poses);
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, ErrorCode::kCapacity);
  // The message names the keys to raise.
  EXPECT_NE(second.error().message.find("tree_manager.max_clusters"), std::string::npos);
  EXPECT_NE(second.error().message.find("max_cluster_points = 1000"), std::string::npos)
      << second.error().message;
  EXPECT_EQ(manager.stats().clusters_rejected_capacity, 1u);
  EXPECT_EQ(manager.stored_points(), pts.size());
  EXPECT_EQ(manager.point_capacity(), 1000u);
}

}  // namespace
}  // namespace sylva
