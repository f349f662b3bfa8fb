// Mission's pose view: the map pose between SLAM keyframes is the keyframes' correction
// (T_map_odom) interpolated and applied to the odometry, not the keyframe poses interpolated.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "core/geometry/pose_math.hpp"
#include "core/mapping/pose_graph_view.hpp"
#include "rt/pipeline/mission.hpp"

namespace sylva {
namespace {

constexpr StampNs kMs = 1'000'000;

double yaw_of(const Pose& p) {
  const Eigen::Matrix3d r = to_isometry(p).rotation();
  return std::atan2(r(1, 0), r(0, 0));
}

/// The true walk: 1 m/s along x, a 90-degree left turn in 1.5 s (smooth yaw rate, up to
/// 94 deg/s), then 1 m/s along y. Sensor 1.8 m above the ground.
Pose truth_at(double t_s) {
  constexpr double kTurnStart = 5.0, kTurn = 1.5;
  const double u = std::clamp((t_s - kTurnStart) / kTurn, 0.0, 1.0);
  const double yaw =
      0.5 * std::numbers::pi * (u - std::sin(2 * std::numbers::pi * u) / (2 * std::numbers::pi));
  // Position: integrate the unit-speed heading numerically (fine steps).
  double x = 0.0, y = 0.0;
  constexpr double kStep = 1e-3;
  for (double s = 0.0; s < t_s; s += kStep) {
    const double us = std::clamp((s - kTurnStart) / kTurn, 0.0, 1.0);
    const double ys = 0.5 * std::numbers::pi *
                      (us - std::sin(2 * std::numbers::pi * us) / (2 * std::numbers::pi));
    x += kStep * std::cos(ys);
    y += kStep * std::sin(ys);
  }
  return Pose{{x, y, 1.8}, {std::cos(yaw / 2), 0.0, 0.0, std::sin(yaw / 2)}};
}

TEST(MissionPoses, PosesBetweenKeyframesFollowTheOdometryThroughATurn) {
  SylvaConfig config;
  config.method.payload.max_points = 10'000;
  config.method.tree_manager.max_clusters = 100;
  Mission mission;
  ASSERT_TRUE(mission.configure(config));
  // The odometry frame is off the map frame by a correction C (drift): odometry = C^-1 * truth.
  const Eigen::Isometry3d c =
      to_isometry(Pose{{1.0, -0.5, 0.1}, {std::cos(0.02), 0.0, 0.0, std::sin(0.02)}});
  std::vector<StampedPose> keyframes;
  double next_keyframe_s = 0.0;
  for (int i = 0; i <= 120; ++i) {  // 12 s at 10 Hz
    const double t = 0.1 * i;
    const Pose truth = truth_at(t);
    const StampNs stamp = static_cast<StampNs>(i) * 100 * kMs;
    mission.add_odometry({stamp, from_isometry(c.inverse() * to_isometry(truth))});
    if (t + 1e-9 >= next_keyframe_s) {  // a keyframe per metre (1 s at 1 m/s)
      keyframes.push_back({stamp, truth});
      next_keyframe_s += 1.0;
    }
  }
  mission.add_pose_graph(1, keyframes);
  const PoseGraphView keyframes_only(1, keyframes);
  double worst_yaw_deg = 0.0, worst_m = 0.0, worst_keyframes_only_deg = 0.0;
  for (double t = 4.55; t < 7.0; t += 0.1) {
    const StampNs stamp = static_cast<StampNs>(std::llround(t * 1e3)) * kMs;
    const Pose truth = truth_at(static_cast<double>(stamp) * 1e-9);
    const auto view = mission.poses().pose_at(stamp);
    ASSERT_TRUE(view.has_value());
    const auto wrap = [](double a) { return std::remainder(a, 2 * std::numbers::pi); };
    worst_yaw_deg = std::max(
        worst_yaw_deg, std::abs(wrap(yaw_of(*view) - yaw_of(truth))) * 180 / std::numbers::pi);
    worst_m = std::max(
        worst_m, (to_isometry(*view).translation() - to_isometry(truth).translation()).norm());
    worst_keyframes_only_deg =
        std::max(worst_keyframes_only_deg,
                 std::abs(wrap(yaw_of(*keyframes_only.pose_at(stamp)) - yaw_of(truth))) * 180 /
                     std::numbers::pi);
  }
  std::printf("turn: worst yaw error %.2f deg, position %.3f m (keyframes alone: %.1f deg)\n",
              worst_yaw_deg, worst_m, worst_keyframes_only_deg);
  EXPECT_GT(worst_keyframes_only_deg, 5.0);  // what interpolating the keyframes gave
  EXPECT_LT(worst_yaw_deg, 0.5);             // linear interpolation of 10 Hz odometry
  EXPECT_LT(worst_m, 0.01);
}

}  // namespace
}  // namespace sylva
