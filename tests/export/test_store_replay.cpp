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

}  // namespace
}  // namespace sylva
