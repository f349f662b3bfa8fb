// rt/pipeline/evaluation: fixtures written to a temp folder (truth and result as the simulator and
// `sylva process` write them), checked against figures known by construction; strict CSV errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "rt/pipeline/evaluation.hpp"

namespace sylva::eval {
namespace {

namespace fs = std::filesystem;

struct Tree {
  int id;
  std::string species;
  double x_m, y_m, dbh_m, height_m;
};

// Four true trees; tree 4 is below the default 10 cm DBH threshold.
const std::vector<Tree> kTruth = {{1, "pine", 0.0, 0.0, 0.30, 20.0},
                                  {2, "pine", 6.0, 0.0, 0.25, 18.0},
                                  {3, "beech", 0.0, 6.0, 0.20, 15.0},
                                  {4, "beech", 6.0, 6.0, 0.08, 6.0}};

// The known linear taper of tree `t`: diameter and centre at height h.
double taper_d(const Tree& t, double h) { return t.dbh_m + 0.01 * (1.3 - h); }
double taper_x(const Tree& t, double h) { return t.x_m + 0.02 * h; }
double terrain_z(double x, double y) { return 100.0 + 0.1 * x - 0.05 * y; }

void write(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

/// The fixtures' figures are known in their own frame and over every tree: no alignment, no plot
/// restriction (the CLI tests and RigidXY tests cover both).
EvaluationOptions plain() {
  EvaluationOptions o;
  o.align_to_truth = false;
  o.restrict_to_plot = false;
  return o;
}

class EvaluationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("sylva_eval_" +
             std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "truth");
    fs::create_directories(root_ / "result");
    write_truth();
  }
  void TearDown() override { fs::remove_all(root_); }

  void write_truth() {
    std::ostringstream trees, curve, dtm;
    trees << "tree_id,species,x_m,y_m,z_ground_m,dbh_m,height_m,lean_deg,crown_base_m,extra\n";
    curve.precision(12);
    dtm.precision(12);
    curve << "tree_id,h_m,x_m,y_m,diameter_m\n";
    for (const Tree& t : kTruth) {
      trees << t.id << ',' << t.species << ',' << t.x_m << ',' << t.y_m << ",100," << t.dbh_m << ','
            << t.height_m << ",0,5,ignored\n";
      for (double h = 0.5; h <= 10.0; h += 0.5) {
        curve << t.id << ',' << h << ',' << taper_x(t, h) << ',' << t.y_m << ',' << taper_d(t, h)
              << '\n';
      }
    }
    dtm << "x_m,y_m,z_m\n";
    for (int iy = 0; iy <= 24; ++iy) {
      for (int ix = 0; ix <= 24; ++ix) {
        const double x = -0.5 + 0.25 * ix, y = -0.5 + 0.25 * iy;
        dtm << x << ',' << y << ',' << terrain_z(x, y) << '\n';
      }
    }
    write(root_ / "truth/trees.csv", trees.str());
    write(root_ / "truth/stem_curve.csv", curve.str());
    write(root_ / "truth/dtm.csv", dtm.str());
  }

  // The perfect result, with hooks: `tweak` edits each tree (return false to drop it), `extra`
  // appends rows, `dbh_offset_m` and `curve_d_offset_m` shift the DBH and the curve.
  struct ResultSpec {
    std::function<bool(Tree&)> tweak = [](Tree&) { return true; };
    std::string extra_rows{};
    double dbh_offset_m = 0.0;
    double curve_d_offset_m = 0.0;
    double curve_h_low_m = 0.25;
    double curve_h_high_m = 12.0;
    double terrain_offset_m = 0.0;
    double coverage_deg = 250.0;
    /// Added to the curve's x at height h.
    std::function<double(double)> curve_x_offset_m = [](double) { return 0.0; };
  };

  void write_result(const ResultSpec& spec) {
    std::ostringstream trees, curve, terrain;
    trees.precision(12);
    curve.precision(12);
    terrain.precision(12);
    trees << "tree_id,x_m,y_m,z_m,dbh_m,height_m,stem_height_m,lean_deg,stem_volume_m3,"
             "crown_area_m2,crown_volume_m3,coverage_deg,n_clusters,reconstructed,quality\n";
    curve << "tree_id,h_m,x_m,y_m,diameter_m\n";
    for (Tree t : kTruth) {
      if (!spec.tweak(t)) continue;
      const int rid = 100 + t.id;
      trees << rid << ',' << t.x_m + 0.05 << ',' << t.y_m << ",100," << t.dbh_m + spec.dbh_offset_m
            << ',' << t.height_m << ',' << 0.5 * t.height_m << ",0.5,0.3,10,20,"
            << spec.coverage_deg << ",4,1,0.9\n";
      // Sampled at other heights than the truth (0.25 + k 0.5): interpolation must be exact.
      for (double h = spec.curve_h_low_m; h <= spec.curve_h_high_m + 1e-9; h += 0.5) {
        curve << rid << ',' << h << ',' << taper_x(t, h) + spec.curve_x_offset_m(h) << ',' << t.y_m
              << ',' << taper_d(t, h) + spec.curve_d_offset_m << '\n';
      }
    }
    trees << spec.extra_rows;
    terrain << "x_m,y_m,z_m\n";
    // A coarser 0.5 m grid over x in [-0.5, 2.5] only: bilinear of a plane is exact.
    for (int iy = 0; iy <= 12; ++iy) {
      for (int ix = 0; ix <= 6; ++ix) {
        const double x = -0.5 + 0.5 * ix, y = -0.5 + 0.5 * iy;
        terrain << x << ',' << y << ',' << terrain_z(x, y) + spec.terrain_offset_m << '\n';
      }
    }
    terrain << "3.0,0.0,nan\n";  // an unknown node may be written as NaN
    write(root_ / "result/trees.csv", trees.str());
    write(root_ / "result/stem_curve.csv", curve.str());
    write(root_ / "result/terrain.csv", terrain.str());
  }

  EvaluationReport run(const EvaluationOptions& options = plain()) {
    auto truth = read_truth((root_ / "truth").string());
    EXPECT_TRUE(truth.ok()) << truth.error().describe();
    auto result = read_result((root_ / "result").string());
    EXPECT_TRUE(result.ok()) << result.error().describe();
    auto report = evaluate(*truth, *result, options);
    EXPECT_TRUE(report.ok()) << report.error().describe();
    return *report;
  }

  fs::path root_;
};

TEST_F(EvaluationTest, PerfectResult) {
  write_result({});
  const EvaluationReport r = run();
  EXPECT_EQ(r.true_trees, 4U);
  EXPECT_EQ(r.true_trees_eval, 3U);
  EXPECT_EQ(r.detections, 4U);
  EXPECT_EQ(r.reconstructed, 4U);
  EXPECT_EQ(r.tp, 3U);
  EXPECT_EQ(r.matched_small, 1U);
  EXPECT_EQ(r.fn, 0U);
  EXPECT_EQ(r.fp, 0U);
  EXPECT_DOUBLE_EQ(r.recall, 1.0);
  EXPECT_DOUBLE_EQ(r.precision, 1.0);
  EXPECT_EQ(r.dbh.abs_m.n, 4U);
  EXPECT_NEAR(r.dbh.abs_m.rmse, 0.0, 1e-12);
  EXPECT_NEAR(r.match_distance_m.bias, 0.05, 1e-9);
  ASSERT_TRUE(r.has_curves);
  EXPECT_EQ(r.curve_trees, 4U);
  EXPECT_EQ(r.curve.diameter_m.n, 4U * 20U);  // every truth row 0.5..10 m lies in 0.25..12 m
  EXPECT_NEAR(r.curve.diameter_m.rmse, 0.0, 1e-9);
  EXPECT_NEAR(r.curve.centre_m.rmse, 0.0, 1e-9);
  ASSERT_TRUE(r.has_terrain);
  EXPECT_NEAR(r.terrain_m.rmse, 0.0, 1e-9);
  EXPECT_GT(r.terrain_m.n, 0U);
  EXPECT_EQ(r.height_n, 4U);
  EXPECT_NEAR(r.mean_truth_height_m, (20.0 + 18.0 + 15.0 + 6.0) / 4.0, 1e-12);
  EXPECT_NEAR(r.mean_stem_height_m, r.mean_truth_height_m / 2.0, 1e-9);
  EXPECT_NEAR(r.mean_truth_curve_top_m, 10.0, 1e-9);
}

TEST_F(EvaluationTest, DbhOffsetOfOneCentimetre) {
  write_result({.dbh_offset_m = 0.01});
  const EvaluationReport r = run();
  EXPECT_EQ(r.dbh.abs_m.n, 4U);
  EXPECT_NEAR(r.dbh.abs_m.bias, 0.01, 1e-9);
  EXPECT_NEAR(r.dbh.abs_m.rmse, 0.01, 1e-9);
  EXPECT_NEAR(r.dbh.abs_m.std, 0.0, 1e-9);
  // Relative: 1 cm of 30 cm is 3.33 %.
  ASSERT_EQ(r.dbh_by_species.count("pine"), 1U);
  const DbhStats& pine = r.dbh_by_species.at("pine");
  EXPECT_EQ(pine.abs_m.n, 2U);
  EXPECT_NEAR(pine.rel_pct.bias, (100.0 / 30.0 + 100.0 / 25.0) / 2.0, 1e-6);
  EXPECT_EQ(r.dbh_by_species.at("beech").abs_m.n, 2U);
  // All trees have coverage 250 deg: one bucket, 240-260.
  ASSERT_EQ(r.dbh_by_coverage.size(), 1U);
  EXPECT_EQ(r.dbh_by_coverage.begin()->first, 12);
  EXPECT_NEAR(r.dbh_by_coverage.begin()->second.rmse, 0.01, 1e-9);
}

TEST_F(EvaluationTest, MissingTreeLowersRecall) {
  write_result({.tweak = [](Tree& t) { return t.id != 2; }});
  const EvaluationReport r = run();
  EXPECT_EQ(r.tp, 2U);
  EXPECT_EQ(r.fn, 1U);
  EXPECT_NEAR(r.recall, 2.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.precision, 1.0);
}

TEST_F(EvaluationTest, ExtraDetectionLowersPrecision) {
  write_result({.extra_rows = "999,30,30,100,0.2,10,5,0,0.1,1,1,90,2,1,0.5\n"});
  const EvaluationReport r = run();
  EXPECT_EQ(r.detections, 5U);
  EXPECT_EQ(r.fp, 1U);
  EXPECT_DOUBLE_EQ(r.recall, 1.0);
  EXPECT_NEAR(r.precision, 4.0 / 5.0, 1e-12);
}

TEST_F(EvaluationTest, ADetectionJustBeyondThePlotEdgeStillMatchesItsTree) {
  // The truth's terrain spans [-0.5, 5.5] m. Tree 2's detection lies 0.15 m beyond its edge
  // (within plot_edge_tolerance_m) and counts; tree 3's lies 0.3 m beyond it and does not, nor
  // does tree 4's.
  write_result({.tweak = [](Tree& t) {
    if (t.id == 2) t.x_m = 5.6;  // written 5 cm further, at 5.65
    if (t.id == 3) t.y_m = 5.8;
    return true;
  }});
  EvaluationOptions o = plain();
  o.restrict_to_plot = true;
  const EvaluationReport r = run(o);
  EXPECT_EQ(r.outside_plot, 2U);
  EXPECT_EQ(r.detections, 2U);
  EXPECT_EQ(r.tp, 2U);
  EXPECT_EQ(r.fn, 1U);
  EXPECT_EQ(r.fp, 0U);
  o.plot_edge_tolerance_m = 0.0;
  const EvaluationReport strict = run(o);
  EXPECT_EQ(strict.outside_plot, 3U);
  EXPECT_EQ(strict.tp, 1U);
}

TEST_F(EvaluationTest, FalseDetectionsOnSaplingsAreCountedApart) {
  // Two false detections: one 0.2 m from a sapling of the truth, one 2 m from any.
  write(root_ / "truth/saplings.csv",
        "x_m,y_m,z_ground_m,dbh_m,height_m\n30.2,30,100,0.03,4\n-20,-20,100,0.02,3\n");
  write_result({.extra_rows = "997,30,30,100,0.12,5,3,0,0.1,1,1,90,2,1,0.5\n"
                              "996,-18,-20,100,0.11,5,3,0,0.1,1,1,90,2,1,0.5\n"});
  const EvaluationReport r = run();
  EXPECT_TRUE(r.has_saplings);
  EXPECT_EQ(r.fp, 2U);
  EXPECT_EQ(r.fp_on_sapling, 1U);
  EXPECT_NEAR(r.precision, 4.0 / 6.0, 1e-12);  // still false detections
  EXPECT_NE(to_json(r).find("\"fp_on_sapling\": 1"), std::string::npos);
  EXPECT_NE(to_markdown(r).find("of a sapling of the understorey"), std::string::npos);
}

TEST_F(EvaluationTest, TwoDetectionsNearOneTreeOnlyOneMatched) {
  // A second detection 0.4 m from tree 1 with a wrong DBH: it must be the false positive.
  write_result({.extra_rows = "998,0.4,0,100,0.9,10,5,0,0.1,1,1,90,2,0,0.5\n"});
  const EvaluationReport r = run();
  EXPECT_EQ(r.tp, 3U);
  EXPECT_EQ(r.fp, 1U);
  EXPECT_NEAR(r.dbh.abs_m.rmse, 0.0, 1e-12);
  EXPECT_EQ(r.reconstructed, 4U);
}

TEST_F(EvaluationTest, MinDbhOptionCountsSmallTrees) {
  write_result({});
  const EvaluationReport r = run({.match_radius_m = 1.0,
                                  .min_dbh_m = 0.05,
                                  .align_to_truth = false,
                                  .restrict_to_plot = false});
  EXPECT_EQ(r.true_trees_eval, 4U);
  EXPECT_EQ(r.tp, 4U);
  EXPECT_EQ(r.matched_small, 0U);
}

TEST_F(EvaluationTest, StemCurveOnAKnownTaperWithinTheResultRange) {
  // The result curve covers 1.25..3.25 m only and is 2 cm too thick: truth rows 1.5..3.0 count.
  write_result({.curve_d_offset_m = 0.02, .curve_h_low_m = 1.25, .curve_h_high_m = 3.25});
  const EvaluationReport r = run();
  EXPECT_EQ(r.curve.diameter_m.n, 4U * 4U);
  EXPECT_NEAR(r.curve.diameter_m.rmse, 0.02, 1e-9);
  EXPECT_NEAR(r.curve.diameter_m.bias, 0.02, 1e-9);
  EXPECT_NEAR(r.curve.centre_m.rmse, 0.0, 1e-9);
  ASSERT_EQ(r.curve_by_bin.size(), 3U);  // 1.5 -> [1,2), 2.0 2.5 -> [2,3), 3.0 -> [3,4)
  EXPECT_EQ(r.curve_by_bin.at(2).diameter_m.n, 8U);
  // Every tree has coverage 250 deg: all rows in the 240-260 bucket.
  ASSERT_EQ(r.curve_diameter_by_coverage.count(12), 1U);
  EXPECT_EQ(r.curve_diameter_by_coverage.at(12).n, 16U);
  EXPECT_NEAR(r.curve_diameter_by_coverage.at(12).rmse, 0.02, 1e-9);
}

TEST_F(EvaluationTest, TheShapeCentreErrorTakesOutEachTreesOffset) {
  // Every curve 10 cm east of the truth: the centre is 10 cm off, the stem's course exact.
  write_result({.curve_x_offset_m = [](double) { return 0.10; }});
  EvaluationReport r = run();
  EXPECT_NEAR(r.curve.centre_m.rmse, 0.10, 1e-9);
  EXPECT_NEAR(r.curve.centre_shape_m.rmse, 0.0, 1e-9);
  EXPECT_NEAR(r.curve_by_bin.at(5).centre_shape_m.rmse, 0.0, 1e-9);
  // A lean of 1 cm per metre: truth rows h = 0.5 .. 10 m, their mean offset (at 5.25 m) out, the
  // rest is 1 cm/m times the spread of h: sqrt(0.25 (20^2 - 1) / 12) = 2.883 m -> 2.883 cm; the
  // plain centre error is 1 cm/m times the RMS of h, sqrt(35.875) = 5.990 m.
  write_result({.curve_x_offset_m = [](double h) { return 0.01 * h; }});
  r = run();
  EXPECT_NEAR(r.curve.centre_shape_m.rmse, 0.01 * std::sqrt(0.25 * 399.0 / 12.0), 1e-9);
  EXPECT_NEAR(r.curve.centre_m.rmse, 0.01 * std::sqrt(35.875), 1e-9);
  EXPECT_NE(to_json(r).find("\"centre_shape_m\": {\"n\": 80"), std::string::npos) << to_json(r);
}

TEST_F(EvaluationTest, TerrainOffsetAndCoverage) {
  write_result({.terrain_offset_m = 0.05});
  const EvaluationReport r = run();
  EXPECT_NEAR(r.terrain_m.rmse, 0.05, 1e-9);
  EXPECT_NEAR(r.terrain_m.bias, 0.05, 1e-9);
  EXPECT_NEAR(r.terrain_m.std, 0.0, 1e-9);
  // Truth x in [-0.5, 5.5] step 0.25 (25 columns); result x in [-0.5, 2.5]: truth columns up to
  // x = 2.5 (13 of 25). x = 2.75 is exactly half a result cell beyond, which rounds away.
  EXPECT_EQ(r.terrain_truth_nodes, 625U);
  EXPECT_NEAR(r.terrain_coverage, 13.0 / 25.0, 1e-12);
}

TEST_F(EvaluationTest, ReportsWriteJsonAndMarkdown) {
  write_result({.extra_rows = "997,40,40,100,,,,,,,,,0,0,\n"});
  const EvaluationReport r = run();
  EXPECT_EQ(r.fp, 1U);
  const fs::path prefix = root_ / "metrics.json";
  ASSERT_TRUE(write_report(r, prefix.string()).ok());
  std::ifstream json(root_ / "metrics.json");
  std::stringstream js;
  js << json.rdbuf();
  EXPECT_NE(js.str().find("\"recall\": 1"), std::string::npos) << js.str();
  EXPECT_NE(js.str().find("\"tp\": 3"), std::string::npos);
  EXPECT_NE(js.str().find("\"pine\""), std::string::npos);
  std::ifstream md(root_ / "metrics.md");
  std::stringstream ms;
  ms << md.rdbuf();
  EXPECT_NE(ms.str().find("## DBH error vs coverage angle"), std::string::npos);
  EXPECT_NE(ms.str().find("| 240-260 | 4 |"), std::string::npos) << ms.str();
  EXPECT_NE(to_table(r).find("recall / precision     1.000 / 0.800"), std::string::npos)
      << to_table(r);
}

TEST_F(EvaluationTest, OptionalFilesMayBeAbsent) {
  write_result({});
  fs::remove(root_ / "result/stem_curve.csv");
  fs::remove(root_ / "result/terrain.csv");
  const EvaluationReport r = run();
  EXPECT_FALSE(r.has_curves);
  EXPECT_FALSE(r.has_terrain);
  EXPECT_FALSE(r.has_saplings);  // the fixture's truth has no saplings.csv
  EXPECT_NE(to_json(r).find("\"stem_curve\": null"), std::string::npos);
  EXPECT_NE(to_json(r).find("\"fp_on_sapling\": null"), std::string::npos);
}

// Malformed input: the error names the file, the line and the column.
class MalformedTest : public EvaluationTest {
 protected:
  std::string result_error(const std::string& file, const std::string& text) {
    write_result({});
    write(root_ / "result" / file, text);
    auto r = read_result((root_ / "result").string());
    EXPECT_FALSE(r.ok());
    return r.ok() ? std::string() : r.error().describe();
  }
};

TEST_F(MalformedTest, BadNumber) {
  const std::string e = result_error(
      "trees.csv",
      "tree_id,x_m,y_m,z_m,dbh_m,height_m,stem_height_m,lean_deg,stem_volume_m3,crown_area_m2,"
      "crown_volume_m3,coverage_deg,n_clusters,reconstructed,quality\n"
      "1,0,0,100,0.3,20,10,0,0.1,1,1,200,3,1,0.9\n"
      "2,6,0,100,0.2x,20,10,0,0.1,1,1,200,3,1,0.9\n");
  EXPECT_NE(e.find("parse error"), std::string::npos) << e;
  EXPECT_NE(e.find("trees.csv:3: column 'dbh_m' (field 5): expected a number, found '0.2x'"),
            std::string::npos)
      << e;
}

TEST_F(MalformedTest, MissingColumns) {
  const std::string e = result_error("trees.csv", "tree_id,x_m,y_m,stem_height_m,reconstructed\n");
  EXPECT_NE(e.find("trees.csv:1: missing required column(s): dbh_m, coverage_deg"),
            std::string::npos)
      << e;
}

TEST_F(MalformedTest, EmptyFile) {
  const std::string e = result_error("stem_curve.csv", "");
  EXPECT_NE(e.find("stem_curve.csv: empty file, expected a CSV header"), std::string::npos) << e;
}

TEST_F(MalformedTest, RepeatedHeaderColumn) {
  const std::string e =
      result_error("stem_curve.csv", "tree_id,h_m,x_m,y_m,h_m,diameter_m\n101,1,0,0,1,0.3\n");
  EXPECT_NE(e.find("stem_curve.csv:1: column 'h_m' appears twice in the header"), std::string::npos)
      << e;
}

TEST_F(MalformedTest, ByteOrderMarkIsAccepted) {
  write_result({});
  write(root_ / "result/stem_curve.csv",
        "\xEF\xBB\xBFtree_id,h_m,x_m,y_m,diameter_m\n101,1,0,0,0.3\n");
  auto r = read_result((root_ / "result").string());
  ASSERT_TRUE(r.ok()) << r.error().describe();
  EXPECT_EQ(r->curves.at(101).size(), 1U);
}

TEST_F(MalformedTest, WrongFieldCount) {
  const std::string e =
      result_error("stem_curve.csv", "tree_id,h_m,x_m,y_m,diameter_m\n101,1,0,0,0.3\n101,2,0\n");
  EXPECT_NE(e.find("stem_curve.csv:3: expected 5 fields (as the header), found 3"),
            std::string::npos)
      << e;
}

TEST_F(MalformedTest, BadReconstructedFlagAndDuplicateId) {
  const std::string head =
      "tree_id,x_m,y_m,z_m,dbh_m,height_m,stem_height_m,lean_deg,stem_volume_m3,crown_area_m2,"
      "crown_volume_m3,coverage_deg,n_clusters,reconstructed,quality\n";
  std::string e = result_error("trees.csv", head + "1,0,0,100,0.3,20,10,0,0.1,1,1,200,3,yes,0.9\n");
  EXPECT_NE(e.find("trees.csv:2: column 'reconstructed' (field 14): expected 0 or 1"),
            std::string::npos)
      << e;
  e = result_error("trees.csv", head + "1,0,0,100,0.3,20,10,0,0.1,1,1,200,3,1,0.9\n" +
                                    "1,5,0,100,0.3,20,10,0,0.1,1,1,200,3,1,0.9\n");
  EXPECT_NE(e.find("trees.csv:3: column 'tree_id' (field 1): tree_id 1 appears twice"),
            std::string::npos)
      << e;
}

TEST_F(MalformedTest, TruthEmptyRequiredFieldAndMissingFile) {
  write(root_ / "truth/trees.csv",
        "tree_id,species,x_m,y_m,z_ground_m,dbh_m,height_m,lean_deg,crown_base_m\n"
        "1,pine,0,0,100,,20,0,5\n");
  auto t = read_truth((root_ / "truth").string());
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.error().message.find("trees.csv:2: column 'dbh_m' (field 6): expected a number, "
                                   "found an empty field"),
            std::string::npos)
      << t.error().message;
  auto missing = read_truth((root_ / "nowhere").string());
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kIo);
  EXPECT_NE(missing.error().message.find("nowhere/trees.csv: cannot open"), std::string::npos);
}

TEST_F(MalformedTest, OffGridTerrainNamesTheLine) {
  write_result({});
  write(root_ / "result/terrain.csv", "x_m,y_m,z_m\n0,0,1\n1,0,1\n2,0,1\n3.5,0,1\n");
  auto truth = read_truth((root_ / "truth").string());
  auto result = read_result((root_ / "result").string());
  ASSERT_TRUE(truth.ok() && result.ok());
  auto r = evaluate(*truth, *result, plain());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("terrain.csv:5: node (3.5"), std::string::npos)
      << r.error().message;
}

}  // namespace
}  // namespace sylva::eval
