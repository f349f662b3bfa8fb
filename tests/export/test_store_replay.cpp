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
#include "tests/export/synthetic_store.hpp"

namespace sylva {
namespace {

using test::kSapling;
using test::kTrees;
using test::synthetic_store;
using test::SyntheticTree;

TEST(StoreReplay, RebuildsTreesAndWritesEveryExport) {
  const exports::test::ScratchDir scratch("replay");
  const std::string& dir = scratch.path();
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
  const exports::test::ScratchDir scratch("replay_meta");
  const std::string& dir = scratch.path();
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
  // reconstruct_all: every tree of the database, the sapling too (its 72-point rings fit; it is
  // still below the caliper limit and never exported).
  EXPECT_EQ(reconstructed, 4u);
  const Status missing = ReplayedMission().rebuild_from("/proc/no/such/store", SylvaConfig{});
  EXPECT_FALSE(missing);
}

// A daemon restarted on a store (sylva run --store): the Mission continues the stored mission.
TEST(MissionResume, RestoresTheStoredTreesAndSkipsTheirScans) {
  const exports::test::ScratchDir scratch("resume");
  const std::string& dir = scratch.path();
  const store::StoreContents contents = synthetic_store(dir + "/store");
  SylvaConfig config;
  MissionOptions options;
  options.reconstruct_all_at_end = true;
  Mission mission;
  ASSERT_TRUE(mission.configure(config, options));
  const StampNs bound = 35'000'000'000LL;  // the newest scan the stored payloads hold
  ASSERT_TRUE(mission.resume(contents, bound));
  EXPECT_EQ(mission.resumed_after_ns(), bound);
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

TEST(MissionResume, ABoundOlderThanThePayloadsGivesWayToTheNewestPayload) {
  // A store whose bound lags its payloads (written before the bound committed with its payload):
  // scans are skipped up to the newest payload's centre stamp at least, and sylva run warns.
  const exports::test::ScratchDir scratch("resume_lagging");
  const store::StoreContents contents = synthetic_store(scratch.path() + "/store");
  StampNs newest = 0;
  for (const store::PayloadRecord& p : contents.payloads) newest = std::max(newest, p.stamp_ns);
  ASSERT_GT(newest, 0);
  Mission mission;
  ASSERT_TRUE(mission.configure(SylvaConfig{}));
  ASSERT_TRUE(mission.resume(contents, 0));
  EXPECT_EQ(mission.resumed_after_ns(), newest);
}

TEST(MissionResume, ResumePointReadsTheMetaAndNamesABadValue) {
  const exports::test::ScratchDir scratch("resume_point");
  const std::string& dir = scratch.path();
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
