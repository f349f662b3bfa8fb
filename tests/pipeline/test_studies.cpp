// The study machinery (rt/pipeline/studies.hpp) with a fake runner standing in for `sylva
// simulate` and `sylva process`: pooling, reuse of simulations, failures naming their log, and
// the tables and plots with their flags against the targets.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "rt/pipeline/studies.hpp"
#include "tests/export/export_fixture.hpp"

namespace sylva::study {
namespace {

namespace fs = std::filesystem;
using exports::test::ScratchDir;

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void put(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << text;
}

std::string arg_after(const std::vector<std::string>& args, const std::string& flag) {
  for (std::size_t i = 0; i + 1 < args.size(); ++i) {
    if (args[i] == flag) return args[i + 1];
  }
  return {};
}

// Four true trees; the fake process finds all of them with a DBH off by `dbh_error_m` (RANSAC
// variants twice that) and misses nothing.
struct FakeRunner {
  int simulations = 0;
  int processes = 0;
  int fail_process = -1;  // the index of the process call that fails
  double dbh_error_m = 0.0;
  std::vector<std::vector<std::string>> calls;

  int operator()(const std::vector<std::string>& args, const std::string& log) {
    calls.push_back(args);
    put(log, "fake log\n");
    if (args.at(0) == "simulate") {
      ++simulations;
      const std::string out = arg_after(args, "--out");
      put(out + "/recording.mcap", "not a recording");
      std::string trees = "tree_id,species,x_m,y_m,dbh_m,height_m\n";
      std::string curve = "tree_id,h_m,x_m,y_m,diameter_m\n";
      for (int i = 0; i < 4; ++i) {
        trees += std::to_string(i) + ",picea_abies," + std::to_string(5 * i) + ",0,0.3,20\n";
        for (int h = 0; h < 5; ++h)
          curve += std::to_string(i) + "," + std::to_string(h) + "," + std::to_string(5 * i) +
                   ",0,0.3\n";
      }
      put(out + "/truth/trees.csv", trees);
      put(out + "/truth/stem_curve.csv", curve);
      put(out + "/truth/dtm.csv", "x_m,y_m,z_m\n0,0,0\n1,0,0\n0,1,0\n1,1,0\n");
      return 0;
    }
    if (processes++ == fail_process) return 3;
    const std::string out = arg_after(args, "--out");
    const bool ransac = arg_after(args, "--config").find("ransac") != std::string::npos;
    const double e = ransac ? 2.0 * dbh_error_m : dbh_error_m;
    std::string trees =
        "tree_id,x_m,y_m,z_m,dbh_m,height_m,stem_height_m,lean_deg,stem_volume_m3,crown_area_m2,"
        "crown_volume_m3,coverage_deg,n_clusters,reconstructed,quality\n";
    std::string curve = "tree_id,h_m,x_m,y_m,diameter_m\n";
    for (int i = 0; i < 4; ++i) {
      trees += std::to_string(i) + "," + std::to_string(5 * i) + ",0.01,0," +
               std::to_string(0.3 + e) + ",20,4,0,0,0,0," + std::to_string(90 * i + 10) +
               ",3,1,1\n";
      for (int h = 0; h < 5; ++h)
        curve += std::to_string(i) + "," + std::to_string(h) + "," + std::to_string(5 * i) +
                 ",0.02," + std::to_string(0.3 + e) + "\n";
    }
    put(out + "/trees.csv", trees);
    put(out + "/stem_curve.csv", curve);
    put(out + "/terrain.csv", "x_m,y_m,z_m\n0,0,0.01\n1,0,0.01\n0,1,0.01\n1,1,0.01\n");
    put(out + "/timings.json",
        "{\"payloads\": [{\"reconstruction_ms\": 10.0, \"reconstructions\": 2}, "
        "{\"reconstruction_ms\": 6.0, \"reconstructions\": 2}]}\n");
    return 0;
  }
};

RunFn as_run(FakeRunner& fake) {
  return [&fake](const std::vector<std::string>& a, const std::string& l) { return fake(a, l); };
}

// The study writes into `dir`, removed after the test (kept if it failed).
StudyOptions options_in(const ScratchDir& dir) {
  StudyOptions o;
  o.scenarios = {"conifer", "mixed"};
  o.seeds = {1, 2};
  o.out_dir = dir.path();
  // The fake runs are laid out in the truth's own frame, with a token terrain: the alignment and
  // the plot restriction of sylva eval are tested in tests/eval.
  o.evaluation.align_to_truth = false;
  o.evaluation.restrict_to_plot = false;
  return o;
}

const StudyProgressFn kQuiet = [](const std::string&) {};

TEST(Studies, PoolEqualsTheStatisticsOfTheUnion) {
  const std::vector<double> a = {0.1, -0.3, 0.2};
  const std::vector<double> b = {0.5, 0.4};
  std::vector<double> all = a;
  all.insert(all.end(), b.begin(), b.end());
  const eval::ErrorStats p = pool({eval::error_stats(a), eval::error_stats(b), {}});
  const eval::ErrorStats u = eval::error_stats(all);
  EXPECT_EQ(p.n, 5U);
  EXPECT_NEAR(p.rmse, u.rmse, 1e-12);
  EXPECT_NEAR(p.bias, u.bias, 1e-12);
  EXPECT_NEAR(p.std, u.std, 1e-12);
  EXPECT_TRUE(std::isnan(pool({}).rmse));
}

TEST(Studies, GridSimulatesOnceAndReusesMatchingSimulations) {
  FakeRunner fake;
  const ScratchDir dir("test_studies_reuse");
  StudyOptions o = options_in(dir);
  auto runs = run_grid("accuracy", o, {{"default", "default", {}, ""}}, as_run(fake), kQuiet);
  ASSERT_TRUE(runs) << runs.error().describe();
  EXPECT_EQ(runs->size(), 4U);
  EXPECT_EQ(fake.simulations, 4);
  EXPECT_EQ(fake.processes, 4);
  EXPECT_EQ(arg_after(fake.calls[0], "--seed"), "1");
  // Same folder again: only processing.
  auto again = run_grid("accuracy", o, {{"default", "default", {}, ""}}, as_run(fake), kQuiet);
  ASSERT_TRUE(again);
  EXPECT_EQ(fake.simulations, 4);
  EXPECT_EQ(fake.processes, 8);
  // Resuming: results made with the same arguments are kept.
  o.reuse_runs = true;
  ASSERT_TRUE(run_grid("accuracy", o, {{"default", "default", {}, ""}}, as_run(fake), kQuiet));
  EXPECT_EQ(fake.processes, 8);
  ASSERT_TRUE(
      run_grid("accuracy", o, {{"other", "other", {"--no-realign"}, ""}}, as_run(fake), kQuiet));
  EXPECT_EQ(fake.processes, 12);
  o.reuse_runs = false;
  // A different walk duration is a different simulation.
  o.duration_s = 30.0;
  ASSERT_TRUE(run_grid("accuracy", o, {{"default", "default", {}, ""}}, as_run(fake), kQuiet));
  EXPECT_EQ(fake.simulations, 8);
  EXPECT_EQ(arg_after(fake.calls.back(), "--out").empty(), false);
}

TEST(Studies, AFailedProcessNamesTheRunAndItsLog) {
  FakeRunner fake;
  fake.fail_process = 1;
  const ScratchDir dir("test_studies_fail");
  StudyOptions o = options_in(dir);
  auto runs = run_grid("accuracy", o, {{"default", "default", {}, ""}}, as_run(fake), kQuiet);
  ASSERT_FALSE(runs);
  EXPECT_NE(runs.error().message.find("conifer seed 2"), std::string::npos) << runs.error().message;
  EXPECT_NE(runs.error().message.find("status 3"), std::string::npos);
  EXPECT_NE(runs.error().message.find("process.log"), std::string::npos);
}

TEST(Studies, AccuracyTableFlagsTargetsMetAndNotMet) {
  for (const double error_m : {0.002, 0.02}) {
    FakeRunner fake;
    fake.dbh_error_m = error_m;
    const ScratchDir dir("test_studies_accuracy");
    StudyOptions o = options_in(dir);
    auto runs = run_grid("accuracy", o, {{"default", "default", {}, ""}}, as_run(fake), kQuiet);
    ASSERT_TRUE(runs) << runs.error().describe();
    auto md = write_accuracy(*runs, o);
    ASSERT_TRUE(md) << md.error().describe();
    EXPECT_NE(md->find("| DBH RMSE [cm] | " + std::string(error_m < 0.01 ? "0.20" : "2.00")),
              std::string::npos)
        << *md;
    EXPECT_NE(md->find("| conifer (ours) | conifer (paper) |"), std::string::npos);
    EXPECT_NE(md->find("| 1.18 |"), std::string::npos);  // the paper's conifer DBH RMSE
    const std::string dbh_flag = error_m < 0.01 ? "| 0.20 cm | met |" : "| 2.00 cm | **not met** |";
    EXPECT_NE(md->find("| DBH RMSE (mean of plots) | <= 1.0 cm " + dbh_flag), std::string::npos)
        << *md;
    EXPECT_NE(md->find("| recall (worst plot) | >= 99 % | 100.0 % | met |"), std::string::npos);
    EXPECT_EQ(slurp(o.out_dir + "/accuracy.md"), *md);
    const std::string json = slurp(o.out_dir + "/accuracy.json");
    EXPECT_NE(json.find("\"targets\""), std::string::npos);
    EXPECT_NE(json.find("\"conifer\": {\"runs\": 2"), std::string::npos) << json;
    const std::string svg = slurp(o.out_dir + "/accuracy_dbh.svg");
    EXPECT_NE(svg.find("<svg"), std::string::npos);
    EXPECT_NE(svg.find("conifer (8 trees)"), std::string::npos);
  }
}

TEST(Studies, FitterStudyWritesOneConfigPerFitterAndComparesThem) {
  FakeRunner fake;
  fake.dbh_error_m = 0.01;
  const ScratchDir dir("test_studies_fitters");
  StudyOptions o = options_in(dir);
  auto variants = fitter_variants("", o.out_dir + "/configs");
  ASSERT_TRUE(variants) << variants.error().describe();
  ASSERT_EQ(variants->size(), 4U);
  EXPECT_NE(slurp(o.out_dir + "/configs/config-hough.toml").find("fitter = \"hough\""),
            std::string::npos);
  auto runs = run_grid("fitters", o, *variants, as_run(fake), kQuiet);
  ASSERT_TRUE(runs) << runs.error().describe();
  EXPECT_EQ(runs->size(), 16U);
  auto md = write_fitters(*runs, *variants, o);
  ASSERT_TRUE(md) << md.error().describe();
  // RHT is 1 cm off, both RANSACs 2 cm; 4 ms per reconstruction from the fake timings.
  EXPECT_NE(md->find("| RHT | 1.00 / 1.18 | 1.00 / 2.22 | 1.00 / 1.93 | 100.0 | 4.0 / 191 |"),
            std::string::npos)
      << *md;
  EXPECT_NE(md->find("| RANSAC* | 2.00 / 2.78 |"), std::string::npos) << *md;
}

TEST(Studies, CoverageBucketsPoolOverRuns) {
  FakeRunner fake;
  fake.dbh_error_m = 0.01;
  const ScratchDir dir("test_studies_coverage");
  StudyOptions o = options_in(dir);
  auto runs =
      run_grid("coverage", o, {{"all", "all", {"--reconstruct-all"}, ""}}, as_run(fake), kQuiet);
  ASSERT_TRUE(runs);
  EXPECT_EQ(arg_after(fake.calls.back(), "--recording").empty(), false);
  EXPECT_EQ(fake.calls.back().back(), "--reconstruct-all");
  auto md = write_coverage(*runs, o);
  ASSERT_TRUE(md) << md.error().describe();
  // Coverage 10, 100, 190, 280 degrees: one tree per bucket and run, 4 runs.
  EXPECT_NE(md->find("| 0-20 | 4 | 1.00 | 1.00 | 20 | 1.00 |"), std::string::npos) << *md;
  EXPECT_NE(md->find("| 280-300 | 4 |"), std::string::npos) << *md;
  EXPECT_EQ(md->find("| 20-40 |"), std::string::npos);
  EXPECT_NE(slurp(o.out_dir + "/coverage.svg").find("280-300"), std::string::npos);
}

TEST(Studies, LoopClosureStudyHasThePapersRows) {
  FakeRunner fake;
  const ScratchDir dir("test_studies_loop");
  StudyOptions o = options_in(dir);
  o.scenarios = {"conifer"};
  o.seeds = {1};
  const auto variants = loop_closure_variants();
  // The realigned variant is the accuracy study's default run: resumed, it is computed once.
  ASSERT_TRUE(run_grid("accuracy", o, {{"default", "default", {}, ""}}, as_run(fake), kQuiet));
  o.reuse_runs = true;
  auto runs = run_grid("loop-closure", o, variants, as_run(fake), kQuiet);
  ASSERT_TRUE(runs);
  EXPECT_EQ(fake.processes, 3);
  EXPECT_EQ(fake.calls[2].back(), "--no-realign");
  EXPECT_EQ(fake.calls[3].back(), "--odometry-only");
  auto md = write_loop_closure(*runs, variants, o);
  ASSERT_TRUE(md);
  EXPECT_NE(md->find("| 5.85 | 35.61 | 3.76 |"), std::string::npos) << *md;
  EXPECT_NE(md->find("| 1.18 | 4.65 | 2.82 |"), std::string::npos);
  EXPECT_NE(slurp(o.out_dir + "/loop_closure.svg").find("odometry only"), std::string::npos);
}

}  // namespace
}  // namespace sylva::study
