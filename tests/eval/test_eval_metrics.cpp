// core/eval: greedy matching against a naive oracle, error statistics, curve interpolation and
// terrain-grid sampling.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "core/eval/eval_metrics.hpp"

namespace sylva::eval {
namespace {

// The naive greedy: repeatedly take the globally closest free pair within the radius (O(n^3)).
std::vector<long> naive_greedy(const std::vector<PointXY>& det, const std::vector<PointXY>& tru,
                               double radius_m) {
  std::vector<long> out(det.size(), -1);
  std::vector<bool> taken(tru.size(), false);
  while (true) {
    double best = radius_m;
    long bd = -1, bt = -1;
    for (std::size_t d = 0; d < det.size(); ++d) {
      if (out[d] >= 0) continue;
      for (std::size_t t = 0; t < tru.size(); ++t) {
        if (taken[t]) continue;
        const double dist = std::hypot(det[d].x_m - tru[t].x_m, det[d].y_m - tru[t].y_m);
        if (dist < best || (dist == best && bd < 0)) {
          best = dist;
          bd = static_cast<long>(d);
          bt = static_cast<long>(t);
        }
      }
    }
    if (bd < 0) return out;
    out[static_cast<std::size_t>(bd)] = bt;
    taken[static_cast<std::size_t>(bt)] = true;
  }
}

TEST(Matching, EqualsNaiveGreedyOnRandomPlots) {
  const unsigned seed = 20241013;
  std::printf("seed %u\n", seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> pos(0.0, 20.0);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<PointXY> det(30), tru(25);
    for (auto& p : det) p = {pos(rng), pos(rng)};
    for (auto& p : tru) p = {pos(rng), pos(rng)};
    const Matching m = match_nearest_pairs(det, tru, 1.5);
    EXPECT_EQ(m.truth_of_detection, naive_greedy(det, tru, 1.5)) << "trial " << trial;
    for (std::size_t d = 0; d < det.size(); ++d) {
      const long t = m.truth_of_detection[d];
      if (t < 0) continue;
      EXPECT_EQ(m.detection_of_truth[static_cast<std::size_t>(t)], static_cast<long>(d));
      EXPECT_LE(m.distance_m[d], 1.5);
    }
  }
}

TEST(Matching, TwoDetectionsNearOneTreeMatchOnlyTheNearer) {
  const std::vector<PointXY> det = {{0.3, 0.0}, {0.1, 0.0}};
  const std::vector<PointXY> tru = {{0.0, 0.0}};
  const Matching m = match_nearest_pairs(det, tru, 1.0);
  EXPECT_EQ(m.truth_of_detection[0], -1);
  EXPECT_EQ(m.truth_of_detection[1], 0);
  EXPECT_NEAR(m.distance_m[1], 0.1, 1e-12);
  EXPECT_TRUE(std::isnan(m.distance_m[0]));
}

TEST(Matching, NothingBeyondTheRadius) {
  const std::vector<PointXY> det = {{1.01, 0.0}};
  const std::vector<PointXY> tru = {{0.0, 0.0}};
  EXPECT_EQ(match_nearest_pairs(det, tru, 1.0).truth_of_detection[0], -1);
}

TEST(ErrorStats, ConstantOffsetHasZeroStd) {
  const std::vector<double> e = {0.01, 0.01, 0.01};
  const ErrorStats s = error_stats(e);
  EXPECT_EQ(s.n, 3U);
  EXPECT_NEAR(s.rmse, 0.01, 1e-15);
  EXPECT_NEAR(s.bias, 0.01, 1e-15);
  EXPECT_NEAR(s.std, 0.0, 1e-15);
}

TEST(ErrorStats, KnownValuesAndEmpty) {
  const std::vector<double> e = {1.0, -1.0, 3.0, -3.0};
  const ErrorStats s = error_stats(e);
  EXPECT_NEAR(s.rmse, std::sqrt(5.0), 1e-12);
  EXPECT_NEAR(s.bias, 0.0, 1e-12);
  EXPECT_NEAR(s.std, std::sqrt(5.0), 1e-12);
  EXPECT_TRUE(std::isnan(error_stats({}).rmse));
}

TEST(InterpolateCurve, LinearTaperIsExact) {
  std::vector<CurveSample> curve;
  for (int i = 0; i <= 10; ++i) {
    const double h = 0.3 + 0.7 * i;
    curve.push_back({h, 1.0 + 0.02 * h, 2.0 - 0.01 * h, 0.40 - 0.03 * h});
  }
  for (double h = 0.3; h <= 7.3; h += 0.25) {
    auto s = interpolate_curve(curve, h);
    ASSERT_TRUE(s.ok()) << h;
    EXPECT_NEAR(s->diameter_m, 0.40 - 0.03 * h, 1e-12);
    EXPECT_NEAR(s->x_m, 1.0 + 0.02 * h, 1e-12);
    EXPECT_NEAR(s->y_m, 2.0 - 0.01 * h, 1e-12);
  }
  EXPECT_FALSE(interpolate_curve(curve, 0.29).ok());
  EXPECT_FALSE(interpolate_curve(curve, 7.31).ok());
  EXPECT_FALSE(interpolate_curve({}, 1.0).ok());
}

TEST(GridSampler, BilinearOnAPlaneAndNearestAtTheEdge) {
  std::vector<GridNode> nodes;
  for (int iy = 0; iy < 5; ++iy) {
    for (int ix = 0; ix < 8; ++ix) {
      const double x = 10.0 + 0.5 * ix, y = -3.0 + 0.5 * iy;
      nodes.push_back({x, y, 0.2 * x - 0.1 * y + 3.0});
    }
  }
  auto g = GridSampler::build(nodes, nullptr);
  ASSERT_TRUE(g.ok());
  EXPECT_DOUBLE_EQ(g->cell_x_m(), 0.5);
  auto z = g->sample(11.13, -2.21);
  ASSERT_TRUE(z.ok());
  EXPECT_NEAR(*z, 0.2 * 11.13 + 0.1 * 2.21 + 3.0, 1e-9);
  // Beyond the last column by less than half a cell: the nearest node.
  auto edge = g->sample(13.7, -3.0);
  ASSERT_TRUE(edge.ok());
  EXPECT_NEAR(*edge, 0.2 * 13.5 + 0.3 + 3.0, 1e-9);
  EXPECT_FALSE(g->sample(13.8, -3.0).ok());
  EXPECT_FALSE(g->sample(100.0, 100.0).ok());
}

TEST(GridSampler, HoleFallsBackToNearestOrNothing) {
  std::vector<GridNode> nodes;
  for (int iy = 0; iy < 3; ++iy) {
    for (int ix = 0; ix < 3; ++ix) {
      if (ix == 1 && iy == 1) continue;  // a hole in the middle
      nodes.push_back({1.0 * ix, 1.0 * iy, 5.0});
    }
  }
  auto g = GridSampler::build(nodes, nullptr);
  ASSERT_TRUE(g.ok());
  EXPECT_TRUE(g->sample(0.2, 0.2).ok());   // nearest (0, 0)
  EXPECT_FALSE(g->sample(1.0, 1.0).ok());  // the hole itself
}

TEST(GridSampler, OffGridNodeIsAnError) {
  const std::vector<GridNode> nodes = {
      {0.0, 0.0, 1.0}, {1.0, 0.0, 1.0}, {2.0, 0.0, 1.0}, {3.5, 0.0, 1.0}};
  std::size_t bad = 99;
  auto g = GridSampler::build(nodes, &bad);
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(bad, 3U);
  EXPECT_NE(g.error().message.find("not on the regular grid"), std::string::npos);
}

TEST(RigidXY, RecoversAKnownMotionFromNoisyPairs) {
  std::mt19937_64 rng(20261213);
  std::printf("seed 20261213\n");
  std::uniform_real_distribution<double> coord(0.0, 100.0);
  std::normal_distribution<double> noise(0.0, 0.01);
  const RigidXY truth{0.02, 1.5, -0.7};  // 1.15 deg, a SLAM map's typical offset
  std::vector<PointXY> from, to;
  for (int i = 0; i < 200; ++i) {
    const PointXY p{coord(rng), coord(rng)};
    const PointXY q = truth.apply(p);
    from.push_back(p);
    to.push_back({q.x_m + noise(rng), q.y_m + noise(rng)});
  }
  auto fit = fit_rigid_xy(from, to);
  ASSERT_TRUE(fit.ok());
  EXPECT_NEAR(fit->yaw_rad, truth.yaw_rad, 2e-4);
  EXPECT_NEAR(fit->dx_m, truth.dx_m, 5e-3);
  EXPECT_NEAR(fit->dy_m, truth.dy_m, 5e-3);
}

TEST(RigidXY, NeedsTwoIndexAlignedPairs) {
  const std::vector<PointXY> one{{0.0, 0.0}};
  const std::vector<PointXY> two{{0.0, 0.0}, {1.0, 0.0}};
  EXPECT_FALSE(fit_rigid_xy(one, one).ok());
  EXPECT_FALSE(fit_rigid_xy(two, one).ok());
  auto shift = fit_rigid_xy(two, std::vector<PointXY>{{1.0, 2.0}, {2.0, 2.0}});
  ASSERT_TRUE(shift.ok());
  EXPECT_NEAR(shift->yaw_rad, 0.0, 1e-12);
  EXPECT_NEAR(shift->dx_m, 1.0, 1e-12);
  EXPECT_NEAR(shift->dy_m, 2.0, 1e-12);
}

}  // namespace
}  // namespace sylva::eval
