// Mission's reconstruction budget (MissionDegradation::reconstruction_budget_s): after a payload,
// reconstructions stop once the budget is spent (the tree in hand is finished), the cut is
// counted, and the trees left are reconstructed by the next call (finish(), or one at a time by
// reconstruct_next() in idle time).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <numbers>
#include <vector>

#include "rt/pipeline/mission.hpp"
#include "tests/segmentation/synthetic_payload.hpp"

namespace sylva {
namespace {

/// A static payload of 15 synthetic stems and a sensor path circling them at 12 m (one sample per
/// metre), so every stem is covered after the one payload (>= 10 m away, >= pi of angle).
struct CoveredPayload {
  synth::SyntheticPayload payload = synth::make_synthetic_payload(synth::SyntheticSceneOptions{});
  std::vector<Point3f> path;
  CoveredPayload() {
    for (int i = 0; i < 76; ++i) {
      const double a = 2.0 * std::numbers::pi * i / 76.0;
      path.push_back(
          {static_cast<float>(12.0 * std::cos(a)), static_cast<float>(12.0 * std::sin(a)), 0.0f});
    }
  }
};

/// The configuration that fits the scene's payload and its stored clusters.
SylvaConfig config_for(const CoveredPayload& scene) {
  SylvaConfig config;
  config.method.payload.max_points = static_cast<std::uint32_t>(scene.payload.points_sensor.size());
  config.method.tree_manager.max_cluster_points = 2'000'000;
  return config;
}

void add_scene(Mission& mission, const CoveredPayload& scene) {
  mission.add_registered_payload(1, scene.payload.map_from_sensor, scene.payload.points_sensor,
                                 scene.path);
}

std::uint32_t reconstructed_count(const Mission& mission) {
  std::uint32_t n = 0;
  for (const TreeResult& r : mission.results()) n += r.reconstructed ? 1 : 0;
  return n;
}

TEST(MissionBudget, ReconstructionsStopAtTheBudgetAndTheRestFollow) {
  const CoveredPayload scene;
  SylvaConfig config = config_for(scene);

  // No budget: every covered stem is reconstructed right after the payload.
  Mission unlimited;
  ASSERT_TRUE(unlimited.configure(config));
  add_scene(unlimited, scene);
  ASSERT_EQ(unlimited.timings().size(), 1u);
  const std::uint32_t all = unlimited.timings().back().reconstructions;
  ASSERT_GE(all, 10u) << "the synthetic stems should all be covered";
  EXPECT_EQ(unlimited.counters().reconstruction_budget_cuts, 0u);

  // A budget that the first reconstruction already spends: one tree after the payload, one cut.
  Mission budgeted;
  ASSERT_TRUE(budgeted.configure(config));
  MissionDegradation d;
  d.reconstruction_budget_s = 1e-9;
  budgeted.set_degradation(d);
  add_scene(budgeted, scene);
  EXPECT_EQ(budgeted.timings().back().reconstructions, 1u);
  EXPECT_EQ(budgeted.counters().reconstruction_budget_cuts, 1u);
  EXPECT_EQ(reconstructed_count(budgeted), 1u);
  // The rest at the end, at full quality: the same trees as without the budget.
  budgeted.set_degradation({});
  budgeted.finish();
  unlimited.finish();
  EXPECT_EQ(reconstructed_count(budgeted), reconstructed_count(unlimited));
  ASSERT_EQ(budgeted.results().size(), unlimited.results().size());
  for (std::size_t t = 0; t < unlimited.results().size(); ++t) {
    const TreeResult& a = budgeted.results()[t];
    const TreeResult& b = unlimited.results()[t];
    EXPECT_EQ(a.reconstructed, b.reconstructed) << "tree " << t;
    if (a.traits.has_dbh && b.traits.has_dbh) {
      EXPECT_DOUBLE_EQ(a.traits.dbh_m, b.traits.dbh_m) << "tree " << t;
    }
  }
}

TEST(MissionBudget, APayloadWaitingBehindThePassCutsItShort) {
  const CoveredPayload scene;
  SylvaConfig config = config_for(scene);
  // A budget far beyond the pass: without a waiting payload every covered stem is done.
  MissionDegradation d;
  d.reconstruction_budget_s = 1000.0;
  std::atomic<std::size_t> waiting{0};
  d.yield_while_nonzero = &waiting;
  Mission idle_queue;
  ASSERT_TRUE(idle_queue.configure(config));
  idle_queue.set_degradation(d);
  add_scene(idle_queue, scene);
  const std::uint32_t all = idle_queue.timings().back().reconstructions;
  ASSERT_GE(all, 10u);
  EXPECT_EQ(idle_queue.counters().reconstruction_yields, 0u);
  // A payload waits: one tree, then the pass yields (counted as a cut and as a yield).
  waiting.store(1);
  Mission busy_queue;
  ASSERT_TRUE(busy_queue.configure(config));
  busy_queue.set_degradation(d);
  add_scene(busy_queue, scene);
  EXPECT_EQ(busy_queue.timings().back().reconstructions, 1u);
  EXPECT_EQ(busy_queue.counters().reconstruction_yields, 1u);
  EXPECT_EQ(busy_queue.counters().reconstruction_budget_cuts, 1u);
  // The rest follow at the end: the same trees.
  busy_queue.set_degradation({});
  busy_queue.finish();
  idle_queue.finish();
  EXPECT_EQ(reconstructed_count(busy_queue), reconstructed_count(idle_queue));
}

TEST(MissionBudget, IdleTimeTakesUpWhatTheBudgetLeftOneTreePerLaneAtATime) {
  const CoveredPayload scene;
  SylvaConfig config = config_for(scene);

  Mission unlimited;
  ASSERT_TRUE(unlimited.configure(config));
  add_scene(unlimited, scene);
  const std::uint32_t all = unlimited.timings().back().reconstructions;
  ASSERT_GE(all, 10u);
  EXPECT_FALSE(unlimited.reconstruct_next());  // nothing left

  Mission budgeted;
  ASSERT_TRUE(budgeted.configure(config));
  MissionDegradation d;
  d.reconstruction_budget_s = 1e-9;
  budgeted.set_degradation(d);
  add_scene(budgeted, scene);
  ASSERT_EQ(reconstructed_count(budgeted), 1u);
  // While reconstructions are deferred, idle time does not do them either.
  MissionDegradation deferred = d;
  deferred.defer_reconstructions = true;
  budgeted.set_degradation(deferred);
  EXPECT_FALSE(budgeted.reconstruct_next());
  budgeted.set_degradation(d);
  const std::uint32_t lanes = config.runtime.scheduler.segmentation_threads;
  ASSERT_GE(lanes, 2u);  // the lanes take a tree each
  std::uint32_t idle = 0, calls = 0;
  while (const std::uint32_t n = budgeted.reconstruct_next()) {
    EXPECT_LE(n, lanes);  // one tree per lane and call
    idle += n;
    ++calls;
    EXPECT_EQ(reconstructed_count(budgeted), 1u + idle);
    ASSERT_LE(idle, all);
  }
  EXPECT_LT(calls, idle);  // two at once, not one by one
  EXPECT_EQ(idle, all - 1);
  EXPECT_EQ(budgeted.counters().idle_reconstructions, all - 1);
  // The same trees as without the budget, and nothing left for the end.
  ASSERT_EQ(budgeted.results().size(), unlimited.results().size());
  for (std::size_t t = 0; t < unlimited.results().size(); ++t) {
    const TreeResult& a = budgeted.results()[t];
    const TreeResult& b = unlimited.results()[t];
    EXPECT_EQ(a.reconstructed, b.reconstructed) << "tree " << t;
    if (a.traits.has_dbh && b.traits.has_dbh) {
      EXPECT_DOUBLE_EQ(a.traits.dbh_m, b.traits.dbh_m) << "tree " << t;
    }
    EXPECT_EQ(a.curve.size(), b.curve.size()) << "tree " << t;
  }
  const std::uint64_t before = budgeted.counters().reconstructions;
  budgeted.set_degradation({});
  budgeted.finish();
  EXPECT_EQ(budgeted.counters().reconstructions, before);
}

TEST(MissionBudget, TreesReconstructedOnTwoLanesEqualThoseOnOne) {
  const CoveredPayload scene;
  SylvaConfig config = config_for(scene);
  MissionOptions options;
  options.reconstruct_all_at_end = true;
  config.runtime.scheduler.segmentation_threads = 1;
  Mission one;
  ASSERT_TRUE(one.configure(config, options));
  config.runtime.scheduler.segmentation_threads = 2;
  Mission two;
  ASSERT_TRUE(two.configure(config, options));
  for (Mission* m : {&one, &two}) {
    add_scene(*m, scene);
    m->finish();
  }
  EXPECT_GE(one.counters().reconstructions, 10u);
  EXPECT_EQ(one.counters().reconstructions, two.counters().reconstructions);
  EXPECT_EQ(one.counters().reconstruction_failures, two.counters().reconstruction_failures);
  ASSERT_EQ(one.results().size(), two.results().size());
  for (std::size_t t = 0; t < one.results().size(); ++t) {
    const TreeResult& a = one.results()[t];
    const TreeResult& b = two.results()[t];
    ASSERT_EQ(a.reconstructed, b.reconstructed) << "tree " << t;
    EXPECT_EQ(a.coverage_deg, b.coverage_deg) << "tree " << t;
    if (!a.reconstructed) continue;
    EXPECT_EQ(a.traits.dbh_m, b.traits.dbh_m) << "tree " << t;
    EXPECT_EQ(a.traits.x_m, b.traits.x_m) << "tree " << t;
    EXPECT_EQ(a.traits.tree_height_m, b.traits.tree_height_m) << "tree " << t;
    ASSERT_EQ(a.curve.size(), b.curve.size()) << "tree " << t;
    for (std::size_t i = 0; i < a.curve.size(); ++i) {
      EXPECT_EQ(a.curve[i].diameter_m, b.curve[i].diameter_m) << "tree " << t << " row " << i;
      EXPECT_EQ(a.curve[i].x_m, b.curve[i].x_m) << "tree " << t << " row " << i;
    }
  }
}

}  // namespace
}  // namespace sylva
