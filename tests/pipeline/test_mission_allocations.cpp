// Mission in its steady state allocates nothing of its own: payloads (segmentation, the Tree
// Manager, the global terrain, reconstructions and their stem curves) and pose-graph updates
// (re-posing, realignment, the terrain's rebuild) run in the buffers configure() sized. Embree's
// own allocations (its BVH builds) are counted apart, as the runtime reports them.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "rt/pipeline/mission.hpp"
#include "tests/segmentation/synthetic_payload.hpp"

namespace sylva {
namespace {

constexpr StampNs kS = 1'000'000'000;

/// The synthetic stems and a path circling them at 12 m, so every stem is covered at once.
std::vector<Point3f> circling_path() {
  std::vector<Point3f> path;
  for (int i = 0; i < 76; ++i) {
    const double a = 2.0 * std::numbers::pi * i / 76.0;
    path.push_back(
        {static_cast<float>(12.0 * std::cos(a)), static_cast<float>(12.0 * std::sin(a)), 0.0f});
  }
  return path;
}

/// `pose` moved by (dx, dy): a loop closure's correction.
Pose shifted(const Pose& pose, double dx, double dy) {
  Pose p = pose;
  p.translation_m.x_m += dx;
  p.translation_m.y_m += dy;
  return p;
}

TEST(MissionAllocations, PayloadsAndPoseGraphUpdatesAllocateNothingOfSylvas) {
  ASSERT_TRUE(alloc_guard::hooks_installed());
  const synth::SyntheticPayload scene =
      synth::make_synthetic_payload(synth::SyntheticSceneOptions{});
  const std::vector<Point3f> path = circling_path();
  SylvaConfig config;
  config.method.payload.max_points = static_cast<std::uint32_t>(scene.points_sensor.size());
  config.method.tree_manager.max_cluster_points = 2'000'000;
  config.method.global_terrain.max_cells = 1'000'000;
  config.method.global_terrain.max_local_terrains = 8;
  config.runtime.memory.max_pose_samples = 1000;
  config.runtime.memory.max_keyframes = 64;
  Mission mission;
  ASSERT_TRUE(mission.configure(config));

  // Three registered payloads of the same stems, from slightly different poses, and two
  // pose-graph versions in between that move the earlier ones.
  const Pose p1 = scene.map_from_sensor;
  const Pose p2 = shifted(p1, 0.02, -0.01);
  const Pose p3 = shifted(p1, -0.01, 0.02);
  const std::vector<StampedPose> v1 = {{1 * kS, shifted(p1, 0.03, 0.0)}};
  const std::vector<StampedPose> v2 = {{1 * kS, shifted(p1, 0.01, 0.01)},
                                       {2 * kS, shifted(p2, -0.02, 0.0)}};
  const std::uint64_t embree_before = alloc_guard::this_thread_library_allocations();
  const std::uint64_t allocations = alloc_guard::count_allocations([&] {
    mission.add_registered_payload(1 * kS, p1, scene.points_sensor, path);
    mission.add_pose_graph(1, v1);
    mission.add_registered_payload(2 * kS, p2, scene.points_sensor, path);
    mission.add_pose_graph(2, v2);
    mission.add_registered_payload(3 * kS, p3, scene.points_sensor, path);
    mission.finish();
  });
  const std::uint64_t embree = alloc_guard::this_thread_library_allocations() - embree_before;

  // The run did the work it is meant to prove allocation-free.
  EXPECT_EQ(mission.counters().payloads, 3u);
  EXPECT_EQ(mission.counters().pose_graph_updates, 2u);
  EXPECT_EQ(mission.counters().payload_errors, 0u);
  EXPECT_GE(mission.counters().reconstructions, 10u);
  EXPECT_EQ(mission.terrain().local_count(), 3u);
  std::size_t curves = 0;
  for (const TreeResult& r : mission.results()) curves += r.curve.size() >= 2 ? 1 : 0;
  EXPECT_GE(curves, 10u);
  EXPECT_TRUE(mission.warnings().empty()) << mission.warnings().front();

  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(mission.helper_allocations(), 0u);  // the second lane's segmentation and trees
  EXPECT_GT(embree, 0u);                        // Embree's builds: counted, not hidden
}

}  // namespace
}  // namespace sylva
