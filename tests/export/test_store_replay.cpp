// From a tree store to the exports: a store of three payloads seeing three synthetic trees
// (cylindrical stems with a canopy) is rebuilt (ReplayedMission), turned into a Marteloscope
// (build_marteloscope) and written (write_exports): every tree is there once, reconstructed
// with about its DBH, its points carry its id, and every export file exists.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <set>

#include "drivers/store/tree_store.hpp"
#include "rt/pipeline/config_loader.hpp"
#include "rt/pipeline/marteloscope_adapter.hpp"
#include "rt/pipeline/mission.hpp"
#include "rt/pipeline/store_replay.hpp"
#include "tests/export/export_fixture.hpp"

namespace sylva {
namespace {

struct SyntheticTree {
  double x_m, y_m, radius_m;
};
constexpr SyntheticTree kTrees[] = {{0.0, 0.0, 0.15}, {5.0, 1.0, 0.20}, {-3.0, 4.0, 0.12}};
/// A sapling below the caliper limit (reconstruction.min_listed_dbh_m): counted, never exported.
constexpr SyntheticTree kSapling = {9.0, -2.0, 0.025};

store::ClusterRecord cylinder(const SyntheticTree& t, double offset_x_m, int payload) {
  store::ClusterRecord c;
  c.axis_point_sensor = {static_cast<float>(t.x_m - offset_x_m), static_cast<float>(t.y_m), 1.3f};
  c.radius_m = static_cast<float>(t.radius_m);
  c.fitness = 0.9f;
  for (int k = 0; k < 200; ++k) {   // stem: 0 .. 8 m every 4 cm
    for (int a = 0; a < 24; ++a) {  // a full ring, rotated per payload
      const double angle = 2.0 * std::numbers::pi * (a + 0.37 * payload) / 24.0;
      c.points_sensor.push_back(
          {static_cast<float>(t.x_m - offset_x_m + t.radius_m * std::cos(angle)),
           static_cast<float>(t.y_m + t.radius_m * std::sin(angle)), static_cast<float>(0.04 * k)});
    }
  }
  for (int k = 0; k < 300; ++k) {  // canopy: 10 .. 14 m, up to 2 m from the axis
    const double angle = 0.61 * k, r = 0.6 + 1.4 * ((k * 7) % 10) / 10.0;
    c.points_sensor.push_back({static_cast<float>(t.x_m - offset_x_m + r * std::cos(angle)),
                               static_cast<float>(t.y_m + r * std::sin(angle)),
                               static_cast<float>(10.0 + (k % 40) * 0.1)});
  }
  return c;
}

store::StoreContents synthetic_store(const std::string& dir) {
  auto opened = store::TreeStore::open(dir);
  EXPECT_TRUE(opened);
  for (int p = 0; p < 3; ++p) {
    store::PayloadRecord r;
    r.stamp_ns = (p + 1) * 10'000'000'000LL;
    const double sensor_x_m = -4.0 + 4.0 * p;  // the sensor walks along x
    r.map_from_sensor.translation_m = {sensor_x_m, -6.0, 0.0};
    for (int k = -5; k <= 5; ++k) r.path_sensor.push_back({static_cast<float>(k), 0.0f, 1.0f});
    for (const SyntheticTree& t : kTrees) {
      SyntheticTree in_sensor = t;
      in_sensor.y_m = t.y_m + 6.0;
      r.clusters.push_back(cylinder(in_sensor, sensor_x_m, p));
    }
    SyntheticTree sapling = kSapling;
    sapling.y_m += 6.0;
    r.clusters.push_back(cylinder(sapling, sensor_x_m, p));
    r.terrain = {-20.0, -14.0, 0.5, 81, 81, std::vector<float>(81 * 81, 0.0f)};
    EXPECT_TRUE((*opened)->append_payload(r));
  }
  const std::vector<StampedPose> graph = {{10'000'000'000LL, {{-4, -6, 0}, {}}},
                                          {20'000'000'000LL, {{0, -6, 0}, {}}},
                                          {30'000'000'000LL, {{4, -6, 0}, {}}}};
  EXPECT_TRUE((*opened)->append_pose_graph(2, graph));
  auto contents = (*opened)->load();
  EXPECT_TRUE(contents);
  return *contents;
}

TEST(StoreReplay, RebuildsTreesAndWritesEveryExport) {
  const std::string dir = exports::test::fresh_dir("replay");
  const store::StoreContents contents = synthetic_store(dir + "/store");
  ASSERT_EQ(contents.payloads.size(), 3u);
  SylvaConfig config;
  config.drivers.output.crs = "EPSG:25832";
  ReplayedMission mission;
  ASSERT_TRUE(mission.rebuild(contents, config, /*reconstruct_all=*/true));
  EXPECT_EQ(mission.payloads(), 3u);
  const exports::Marteloscope m = build_marteloscope(mission.state(), config, {});
  EXPECT_EQ(mission.trees().alive_tree_count(), 4u);  // the sapling is a tree of the database
  ASSERT_EQ(m.trees.size(), 3u);  // each tree seen three times is one tree; no sapling
  for (const SyntheticTree& t : kTrees) {
    const exports::ExportTree* found = nullptr;
    for (const auto& e : m.trees) {
      if (std::hypot(e.x_m - t.x_m, e.y_m - t.y_m) < 0.3) found = &e;
    }
    ASSERT_NE(found, nullptr) << t.x_m << ", " << t.y_m;
    EXPECT_EQ(found->n_clusters, 3u);
    ASSERT_TRUE(found->reconstructed);
    EXPECT_NEAR(found->dbh_m, 2.0 * t.radius_m, 0.02);
    EXPECT_GE(found->curve.size(), 3u);
    EXPECT_GE(found->crown_outline.size(), 3u);
  }
  EXPECT_EQ(m.stem_meshes.size(), 3u);
  EXPECT_EQ(m.crown_meshes.size(), 3u);
  EXPECT_GE(m.plot_outline.size(), 3u);
  EXPECT_EQ(m.trajectory.size(), 3u);
  // Every point carries the id of a tree of the list, and every tree has points.
  std::set<std::uint32_t> ids, with_points;
  for (const auto& e : m.trees) ids.insert(e.id);
  ASSERT_EQ(m.points.size(), m.point_tree_ids.size());
  for (std::uint32_t id : m.point_tree_ids) {
    EXPECT_TRUE(ids.count(id)) << id;
    with_points.insert(id);
  }
  EXPECT_EQ(with_points, ids);

  std::vector<std::string> written;
  ASSERT_TRUE(write_exports(m, dir + "/out", &written));
  for (const char* name :
       {"trees.csv", "stem_curve.csv", "terrain.csv", "trajectory.csv", "marteloscope.gpkg",
        "stems.ply", "crowns.ply", "terrain.ply", "dtm.tif", "trees.las"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/out/" + name)) << name;
  }
  EXPECT_EQ(written.size(), 10u);
  // Without clouds: no trees.las, and no points in the model.
  const exports::Marteloscope light = build_marteloscope(mission.state(), config, {false});
  EXPECT_TRUE(light.points.empty());
  EXPECT_EQ(light.crown_meshes.size(), 3u);  // the crowns do not need the cloud export
}

TEST(StoreReplay, RebuildFromStoreFolderReadsTheAttributes) {
  const std::string dir = exports::test::fresh_dir("replay_meta");
  synthetic_store(dir + "/store");
  {
    auto s = store::TreeStore::open(dir + "/store");
    ASSERT_TRUE(s);
    ASSERT_TRUE((*s)->set_meta("output_offset_m", "500000 5000000 100"));
    ASSERT_TRUE((*s)->set_meta("reconstruct_all", "1"));
  }
  ReplayedMission mission;
  ASSERT_TRUE(mission.rebuild_from(dir + "/store", SylvaConfig{}));
  EXPECT_EQ(mission.state().output_offset_m.x_m, 500000.0);
  std::size_t reconstructed = 0;
  for (const auto& r : mission.results()) reconstructed += r.reconstructed ? 1 : 0;
  EXPECT_EQ(reconstructed, 3u);
  const Status missing = ReplayedMission().rebuild_from("/proc/no/such/store", SylvaConfig{});
  EXPECT_FALSE(missing);
}

// A daemon restarted on a store (sylva run --store): the Mission continues the stored mission.
TEST(MissionResume, RestoresTheStoredTreesAndSkipsTheirScans) {
  const std::string dir = exports::test::fresh_dir("resume");
  const store::StoreContents contents = synthetic_store(dir + "/store");
  SylvaConfig config;
  MissionOptions options;
  options.reconstruct_all_at_end = true;
  Mission mission;
  ASSERT_TRUE(mission.configure(config, options));
  const StampNs bound = 35'000'000'000LL;  // the newest scan the stored payloads hold
  ASSERT_TRUE(mission.resume(contents, bound));
  EXPECT_EQ(mission.counters().payloads_restored, 3u);
  EXPECT_EQ(mission.trees().alive_tree_count(), 4u);  // three trees and the sapling, each once
  // Scans the store already holds are skipped; a later one goes into the accumulator.
  const LidarPoint point{};
  ScanHeader old_scan;
  old_scan.stamp_ns = bound;
  mission.add_scan(old_scan, std::span<const LidarPoint>(&point, 1));
  EXPECT_EQ(mission.counters().scans_skipped_resumed, 1u);
  ScanHeader new_scan;
  new_scan.stamp_ns = bound + 100'000'000;
  mission.add_scan(new_scan, std::span<const LidarPoint>(&point, 1));
  EXPECT_EQ(mission.counters().scans_skipped_resumed, 1u);
  EXPECT_EQ(mission.counters().scans, 2u);
  mission.finish();
  std::size_t with_dbh = 0;
  for (const TreeRecord& t : mission.trees().trees()) {
    if (!t.alive || t.id >= mission.results().size()) continue;
    const TreeResult& r = mission.results()[t.id];
    if (!r.reconstructed || !r.traits.has_dbh) continue;
    for (const SyntheticTree& truth : kTrees) {
      if (std::hypot(r.traits.x_m - truth.x_m, r.traits.y_m - truth.y_m) < 0.3) {
        EXPECT_NEAR(r.traits.dbh_m, 2.0 * truth.radius_m, 0.02);
        ++with_dbh;
      }
    }
  }
  EXPECT_EQ(with_dbh, 3u);
  // A mission that has started cannot be resumed into.
  const Status again = mission.resume(contents, bound);
  EXPECT_FALSE(again);
}

TEST(MissionResume, ResumePointReadsTheMetaAndNamesABadValue) {
  const std::string dir = exports::test::fresh_dir("resume_point");
  synthetic_store(dir + "/store");
  auto s = store::TreeStore::open(dir + "/store");
  ASSERT_TRUE(s);
  auto fresh = load_resume_point(**s);
  ASSERT_TRUE(fresh);
  EXPECT_EQ(fresh->contents.payloads.size(), 3u);
  EXPECT_EQ(fresh->last_scan_ns, 0);
  EXPECT_FALSE(fresh->finished);
  ASSERT_TRUE((*s)->set_meta("last_scan_ns", "35000000000"));
  ASSERT_TRUE((*s)->set_meta("finished", "1"));
  auto point = load_resume_point(**s);
  ASSERT_TRUE(point);
  EXPECT_EQ(point->last_scan_ns, 35'000'000'000LL);
  EXPECT_TRUE(point->finished);
  ASSERT_TRUE((*s)->set_meta("last_scan_ns", "12x"));
  auto bad = load_resume_point(**s);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("last_scan_ns"), std::string::npos) << bad.error().message;
}

}  // namespace
}  // namespace sylva
