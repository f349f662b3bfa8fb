// The live view's documents (rt/pipeline/live_view.hpp): a mission state rebuilt from a synthetic
// tree store (three trees and a sapling) gives the tree list's trees with their live state, the
// same trees as the exports, the coverage still missing for waiting trees, the DBH of the
// reconstructed ones; the status carries the deadline, drops, degradation and disk warnings; the
// terrain is averaged down; the trajectory thinned; the text is valid enough to be searched.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <regex>
#include <set>

#include "rt/pipeline/live_view.hpp"
#include "rt/pipeline/marteloscope_adapter.hpp"
#include "rt/pipeline/store_replay.hpp"
#include "tests/export/export_fixture.hpp"
#include "tests/export/synthetic_store.hpp"

namespace sylva {
namespace {

std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(LiveView, ReconstructedTreesAreTheExportsTreesWithTheirDbh) {
  const exports::test::ScratchDir scratch("live_view_reco");
  const std::string& dir = scratch.path();
  const store::StoreContents contents = test::synthetic_store(dir + "/store");
  SylvaConfig config;
  ReplayedMission mission;
  ASSERT_TRUE(mission.rebuild(contents, config, /*reconstruct_all=*/true));
  const std::vector<LiveTree> trees = live_trees(mission.state(), config);
  const exports::Marteloscope m = build_marteloscope(mission.state(), config, {false});
  ASSERT_EQ(trees.size(), 3u);  // the sapling is below the caliper limit, as in the exports
  std::set<std::uint32_t> live_ids, export_ids;
  for (const LiveTree& t : trees) live_ids.insert(t.id);
  for (const exports::ExportTree& e : m.trees) export_ids.insert(e.id);
  EXPECT_EQ(live_ids, export_ids);
  for (const test::SyntheticTree& s : test::kTrees) {
    const LiveTree* found = nullptr;
    for (const LiveTree& t : trees) {
      if (std::hypot(t.tree.x_m - s.x_m, t.tree.y_m - s.y_m) < 0.3) found = &t;
    }
    ASSERT_NE(found, nullptr);
    EXPECT_STREQ(found->state, "reconstructed");
    EXPECT_NEAR(found->tree.dbh_m, 2.0 * s.radius_m, 0.02);
    EXPECT_EQ(found->missing_angle_deg, 0.0);
  }
  LiveStatus status;
  status.version = 7;
  const LiveViewDocumentsText d = build_live_view(mission.state(), status, config);
  EXPECT_EQ(occurrences(d.trees_json, "\"state\": \"reconstructed\""), 3u);
  EXPECT_NE(d.trees_json.find("\"version\": 7"), std::string::npos);
  EXPECT_NE(d.status_json.find("\"trees\": {\"total\": 3, \"detected\": 0, \"waiting\": 0, "
                               "\"reconstructed\": 3}"),
            std::string::npos)
      << d.status_json;
  // A DBH of about 30, 40 and 24 cm, three decimals.
  EXPECT_TRUE(std::regex_search(d.trees_json, std::regex("\"dbh_m\": 0\\.(29|30|31)[0-9]")))
      << d.trees_json;
}

TEST(LiveView, WaitingTreesCarryTheCoverageStillMissing) {
  const exports::test::ScratchDir scratch("live_view_wait");
  const std::string& dir = scratch.path();
  const store::StoreContents contents = test::synthetic_store(dir + "/store");
  SylvaConfig config;
  config.method.reconstruction.coverage_distance_m = 500.0;  // never met: nothing reconstructed
  config.method.reconstruction.coverage_angle_rad = 2.0 * std::numbers::pi;
  ReplayedMission mission;
  ASSERT_TRUE(mission.rebuild(contents, config, /*reconstruct_all=*/false));
  const std::vector<LiveTree> waiting = live_trees(mission.state(), config);
  ASSERT_EQ(waiting.size(), 3u);
  for (const LiveTree& t : waiting) {
    EXPECT_STREQ(t.state, "waiting");
    EXPECT_FALSE(t.tree.reconstructed);
    EXPECT_TRUE(std::isnan(t.tree.dbh_m));
    // Missing = required - achieved, for both criteria.
    EXPECT_NEAR(t.missing_angle_deg, 360.0 - t.tree.coverage_deg, 1e-6);
    EXPECT_NEAR(t.missing_distance_m, 500.0 - t.max_sensor_distance_m, 1e-9);
    EXPECT_GT(t.missing_angle_deg, 0.0);
    EXPECT_GT(t.max_sensor_distance_m, 0.0);
  }
  // The same state under criteria it meets: not reconstructed yet, so "detected".
  SylvaConfig met = config;
  met.method.reconstruction.coverage_distance_m = 0.0;
  met.method.reconstruction.coverage_angle_rad = 0.0;
  for (const LiveTree& t : live_trees(mission.state(), met)) {
    EXPECT_STREQ(t.state, "detected");
    EXPECT_EQ(t.missing_angle_deg, 0.0);
  }
  LiveStatus status;
  const LiveViewDocumentsText d = build_live_view(mission.state(), status, config);
  EXPECT_EQ(occurrences(d.trees_json, "\"state\": \"waiting\""), 3u);
  EXPECT_EQ(occurrences(d.trees_json, "\"dbh_m\": null"), 3u);
  EXPECT_NE(d.trees_json.find("\"coverage_angle_deg\": 360.0"), std::string::npos);
}

TEST(LiveView, StatusReportsTheDeadlineDropsDegradationAndDisk) {
  const exports::test::ScratchDir scratch("live_view_status");
  const std::string& dir = scratch.path();
  const store::StoreContents contents = test::synthetic_store(dir + "/store");
  SylvaConfig config;
  ReplayedMission mission;
  ASSERT_TRUE(mission.rebuild(contents, config, true));
  LiveStatus s;
  s.version = 3;
  s.payloads = 12;
  s.have_payload = true;
  s.payload.points = 1234;
  s.payload.segmentation_ms = 800.0;
  s.payload_latency_s = 2.5;
  s.payload_deadline_s = 2.0;
  s.degradation_level = "defer_reconstructions";
  s.deadline_misses = 1;
  s.scans_dropped_ingest = 4;
  s.disk_path = "/data";
  s.disk_free_mb = 100.0;
  s.disk_warning_free_mb = 1000.0;
  s.mission_warnings = {"payload \"7\" held\nfor a pose"};
  const std::string j = build_live_view(mission.state(), s, config).status_json;
  EXPECT_NE(j.find("\"latency_s\": 2.500, \"deadline_s\": 2.000, \"deadline_fraction\": 1.250, "
                   "\"over_deadline\": true"),
            std::string::npos)
      << j;
  EXPECT_NE(j.find("\"points\": 1234"), std::string::npos);
  EXPECT_NE(j.find("\"level\": \"defer_reconstructions\""), std::string::npos);
  EXPECT_NE(j.find("\"scans_ingest\": 4"), std::string::npos);
  EXPECT_NE(j.find("\"low\": true"), std::string::npos);
  EXPECT_NE(j.find("over its 2.0 s deadline"), std::string::npos);
  EXPECT_NE(j.find("degraded: the scheduler is at defer_reconstructions"), std::string::npos);
  EXPECT_NE(j.find("4 scans dropped at ingest"), std::string::npos);
  EXPECT_NE(j.find("disk: 100 MB free in /data"), std::string::npos);
  EXPECT_NE(j.find("\"payload \\\"7\\\" held\\nfor a pose\""), std::string::npos) << j;
  // Nothing wrong: no warnings, and an unknown disk is not low.
  LiveStatus fine;
  fine.have_payload = true;
  fine.payload_latency_s = 0.5;
  fine.payload_deadline_s = 2.0;
  const std::string ok = build_live_view(mission.state(), fine, config).status_json;
  EXPECT_NE(ok.find("\"warnings\": []"), std::string::npos) << ok;
  EXPECT_NE(ok.find("\"free_mb\": null"), std::string::npos);
  EXPECT_NE(ok.find("\"over_deadline\": false"), std::string::npos);
  LiveStatus none;
  EXPECT_NE(build_live_view(mission.state(), none, config).status_json.find("\"payload\": null"),
            std::string::npos);
}

TEST(LiveView, TerrainIsAveragedDownToTheConfiguredCells) {
  TerrainGrid g{10.0, 20.0, 0.5, 81, 40, std::vector<float>(81 * 40, 0.0f), {}};
  for (std::uint32_t iy = 0; iy < g.ny; ++iy) {
    for (std::uint32_t ix = 0; ix < g.nx; ++ix) g.height_m[iy * g.nx + ix] = static_cast<float>(ix);
  }
  for (std::uint32_t iy = 0; iy < 5; ++iy) {  // the first block unknown, the second half unknown
    for (std::uint32_t ix = 0; ix < 5; ++ix) g.height_m[iy * g.nx + ix] = NAN;
    for (std::uint32_t ix = 5; ix < 10; ++ix) {
      if (ix >= 8) g.height_m[iy * g.nx + ix] = NAN;
    }
  }
  const TerrainGrid c = coarse_terrain(g, 20);  // 81 nodes -> blocks of 5 -> 17 x 8
  EXPECT_EQ(c.nx, 17u);
  EXPECT_EQ(c.ny, 8u);
  EXPECT_DOUBLE_EQ(c.resolution_m, 2.5);
  EXPECT_DOUBLE_EQ(c.origin_x_m, 11.0);  // the centre of the first 5-node block
  EXPECT_TRUE(std::isnan(c.node(0, 0)));
  EXPECT_FLOAT_EQ(c.node(1, 0), 6.0f);        // the known 5, 6, 7 of every row
  EXPECT_FLOAT_EQ(c.node(2, 3), 12.0f);       // 10..14
  EXPECT_FLOAT_EQ(c.node(16, 7), 80.0f);      // the last, partial block: node 80 only
  EXPECT_EQ(coarse_terrain(g, 100).nx, 81u);  // already small enough: unchanged
  EXPECT_TRUE(coarse_terrain(TerrainGrid{}, 10).empty());
}

TEST(LiveView, TrajectoryIsThinnedButKeepsTheCurrentPosition) {
  const exports::test::ScratchDir scratch("live_view_path");
  const std::string& dir = scratch.path();
  const store::StoreContents contents = test::synthetic_store(dir + "/store");
  SylvaConfig config;
  ReplayedMission mission;
  ASSERT_TRUE(mission.rebuild(contents, config, true));
  LiveStatus s;
  config.drivers.live_view.trajectory_spacing_m = 5.0;  // keyframes at x = -4, 0, 4
  const std::string j = build_live_view(mission.state(), s, config).trajectory_json;
  EXPECT_NE(j.find("\"keyframes\": 3"), std::string::npos) << j;
  EXPECT_NE(j.find("\"points\": [[-4.00, -6.00, 0.00], [4.00, -6.00, 0.00]]"), std::string::npos)
      << j;
  EXPECT_NE(j.find("\"current\": [4.00, -6.00]"), std::string::npos);
  config.drivers.live_view.trajectory_spacing_m = 0.0;
  EXPECT_EQ(
      occurrences(build_live_view(mission.state(), s, config).trajectory_json, "-6.00, 0.00]"), 3u);
}

}  // namespace
}  // namespace sylva
