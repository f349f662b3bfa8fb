// GlobalTerrain: Eq. 2 blending of local terrains by vertical ray casting, and realignment.
#include <gtest/gtest.h>

#include <cmath>

#include "rt/pipeline/global_terrain.hpp"

namespace sylva {
namespace {

constexpr StampNs kS = 1'000'000'000;

/// A local grid around the sensor (origin) whose height follows f(x, y) in the local frame.
template <typename F>
TerrainGrid local_grid(double half_m, double resolution_m, F f) {
  TerrainGrid g;
  g.origin_x_m = -half_m;
  g.origin_y_m = -half_m;
  g.resolution_m = resolution_m;
  g.nx = g.ny = static_cast<std::uint32_t>(std::lround(2 * half_m / resolution_m)) + 1;
  for (std::uint32_t iy = 0; iy < g.ny; ++iy)
    for (std::uint32_t ix = 0; ix < g.nx; ++ix)
      g.height_m.push_back(static_cast<float>(
          f(g.origin_x_m + ix * resolution_m, g.origin_y_m + iy * resolution_m)));
  return g;
}

Pose at(double x, double y, double z, double yaw = 0.0) {
  return Pose{{x, y, z}, {std::cos(yaw / 2), 0.0, 0.0, std::sin(yaw / 2)}};
}

TEST(GlobalTerrain, ReproducesAPlaneSeenByTwoPayloads) {
  // Map-frame terrain z = 0.1 x + 0.05 y; the sensors stand 1.8 m above it.
  auto plane = [](double x, double y) { return 0.1 * x + 0.05 * y; };
  const Pose s1 = at(0, 0, 1.8), s2 = at(6, 2, 0.6 + 1.8, 0.7);
  PoseGraphView poses(1, {{1 * kS, s1}, {2 * kS, s2}});
  GlobalTerrain terrain;
  ASSERT_TRUE(terrain.configure(GlobalTerrainConfig{}, 256 << 20));
  for (const auto& [stamp, pose] : {std::pair{1 * kS, s1}, std::pair{2 * kS, s2}}) {
    const Eigen::Isometry3d map_from_local = to_isometry(pose);
    auto local = local_grid(8.0, 0.5, [&](double lx, double ly) {
      const Eigen::Vector3d m = map_from_local * Eigen::Vector3d(lx, ly, 0.0);
      return plane(m.x(), m.y()) - pose.translation_m.z_m;
    });
    ASSERT_TRUE(terrain.add_local(stamp, std::move(local), poses));
  }
  EXPECT_EQ(terrain.local_count(), 2u);
  int checked = 0;
  for (double x = -4; x <= 10; x += 0.7) {
    for (double y = -4; y <= 6; y += 0.7) {
      const auto h = terrain.height_at(x, y);
      if (!h) continue;
      EXPECT_NEAR(*h, plane(x, y), 2e-3) << x << " " << y;
      ++checked;
    }
  }
  EXPECT_GT(checked, 250);
}

TEST(GlobalTerrain, UnsupportedNodesGiveWayToMeasuredOnes) {
  // The first payload's cloth bridges its blind zone 0.3 m too high (no ground points within 3 m
  // of its sensor); the second payload, 8 m away, measured that ground. Eq. 2 alone would trust
  // the first most right under its sensor; with the support factor the measured height wins.
  const Pose s1 = at(0, 0, 1.8), s2 = at(8, 0, 1.8);
  PoseGraphView poses(1, {{1 * kS, s1}, {2 * kS, s2}});
  const auto blind = [](double lx, double ly) { return std::hypot(lx, ly) < 3.0; };
  for (const double factor : {1.0, 0.01}) {
    GlobalTerrainConfig config;
    config.unsupported_node_weight = factor;
    GlobalTerrain terrain;
    ASSERT_TRUE(terrain.configure(config, 256 << 20));
    TerrainGrid first =
        local_grid(10.0, 0.5, [&](double x, double y) { return blind(x, y) ? -1.5 : -1.8; });
    first.ground_support.resize(first.height_m.size());
    for (std::uint32_t iy = 0; iy < first.ny; ++iy)
      for (std::uint32_t ix = 0; ix < first.nx; ++ix)
        first.ground_support[static_cast<std::size_t>(iy) * first.nx + ix] =
            blind(first.origin_x_m + ix * 0.5, first.origin_y_m + iy * 0.5) ? 0 : 1;
    ASSERT_TRUE(terrain.add_local(1 * kS, std::move(first), poses));
    ASSERT_TRUE(terrain.add_local(
        2 * kS, local_grid(10.0, 0.5, [](double, double) { return -1.8; }), poses));
    const double under_first = *terrain.height_at(0.5, 0.0);
    const double measured = *terrain.height_at(5.0, 0.0);
    EXPECT_NEAR(measured, 0.0, 1e-3);
    if (factor == 1.0) {
      EXPECT_GT(under_first, 0.2);  // w1 = 0.95, w2 = 0.25: mostly the bridged height
    } else {
      EXPECT_NEAR(under_first, 0.0, 0.02);
    }
  }
}

TEST(GlobalTerrain, OverlapIsWeightedTowardsTheNearerSensor) {
  // Two flat local terrains 0.2 m apart in height; between the sensors the blend moves from one
  // to the other (Eq. 2: weight falls linearly with distance from each sensor).
  const Pose s1 = at(0, 0, 1.8), s2 = at(8, 0, 1.8);
  PoseGraphView poses(1, {{1 * kS, s1}, {2 * kS, s2}});
  GlobalTerrain terrain;
  ASSERT_TRUE(terrain.configure(GlobalTerrainConfig{}, 256 << 20));
  ASSERT_TRUE(
      terrain.add_local(1 * kS, local_grid(10.0, 0.5, [](double, double) { return -1.8; }), poses));
  ASSERT_TRUE(
      terrain.add_local(2 * kS, local_grid(10.0, 0.5, [](double, double) { return -1.6; }), poses));
  const double near1 = *terrain.height_at(1.0, 0.0);
  const double middle = *terrain.height_at(4.0, 0.0);
  const double near2 = *terrain.height_at(7.0, 0.0);
  EXPECT_LT(near1, middle);
  EXPECT_LT(middle, near2);
  EXPECT_NEAR(middle, 0.1, 1e-3);  // equal distances, equal weights
  // At x = 1: w1 = 1 - 1/10, w2 = 1 - 7/10 -> (0.9*0 + 0.3*0.2) / 1.2
  EXPECT_NEAR(near1, 0.3 * 0.2 / 1.2, 1e-3);
}

TEST(GlobalTerrain, RebuildFollowsThePoseGraph) {
  const Pose s1 = at(0, 0, 1.8);
  PoseGraphView poses(1, {{1 * kS, s1}});
  GlobalTerrain terrain;
  ASSERT_TRUE(terrain.configure(GlobalTerrainConfig{}, 256 << 20));
  ASSERT_TRUE(
      terrain.add_local(1 * kS, local_grid(5.0, 0.5, [](double, double) { return -1.8; }), poses));
  EXPECT_NEAR(*terrain.height_at(0.0, 0.0), 0.0, 1e-4);
  EXPECT_FALSE(terrain.height_at(12.0, 0.0));
  PoseGraphView moved(2, {{1 * kS, at(10, 0, 2.3)}});  // a loop closure moves the payload
  ASSERT_TRUE(terrain.rebuild(moved));
  EXPECT_NEAR(*terrain.height_at(12.0, 0.0), 0.5, 1e-4);
  EXPECT_FALSE(terrain.height_at(-3.0, 0.0));
}

TEST(GlobalTerrain, UnknownNodesLeaveHoles) {
  PoseGraphView poses(1, {{1 * kS, at(0, 0, 1.8)}});
  GlobalTerrain terrain;
  ASSERT_TRUE(terrain.configure(GlobalTerrainConfig{}, 256 << 20));
  auto g = local_grid(5.0, 0.5, [](double x, double) { return x < 0 ? std::nan("") : -1.8; });
  ASSERT_TRUE(terrain.add_local(1 * kS, std::move(g), poses));
  EXPECT_TRUE(terrain.height_at(2.0, 0.0));
  EXPECT_FALSE(terrain.height_at(-2.0, 0.0));
}

TEST(GlobalTerrain, MissingPoseIsAnError) {
  PoseGraphView poses(1, {{1 * kS, at(0, 0, 1.8)}});
  GlobalTerrain terrain;
  ASSERT_TRUE(terrain.configure(GlobalTerrainConfig{}, 256 << 20));
  const Status s =
      terrain.add_local(9 * kS, local_grid(5.0, 0.5, [](double, double) { return 0.0; }), poses);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(terrain.local_count(), 0u);
}

TEST(GlobalTerrain, CellBudgetIsEnforced) {
  PoseGraphView poses(1, {{1 * kS, at(0, 0, 1.8)}});
  GlobalTerrainConfig config;
  config.max_cells = 100;
  GlobalTerrain terrain;
  ASSERT_TRUE(terrain.configure(config, 256 << 20));
  const Status s =
      terrain.add_local(1 * kS, local_grid(5.0, 0.5, [](double, double) { return 0.0; }), poses);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kCapacity);
}

}  // namespace
}  // namespace sylva
