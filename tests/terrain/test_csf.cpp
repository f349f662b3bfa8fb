// Csf on synthetic terrain: objects off flat and sloped ground, the nearest-node IHV filling
// against a brute-force oracle, the capacity guards, early stop and allocation freedom.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "core/terrain/csf.hpp"
#include "tests/unit/reversed_task_runner.hpp"

namespace sylva {
namespace {

constexpr std::uint32_t kSeed = 424242;

/// Ground z = slope * x on a 30 m square, plus two 3 m high boxes (roof and walls) and a tree-like
/// column of points; truth 0 ground, 1 object.
void synthetic_scene(double slope, std::uint32_t seed, std::vector<Point3f>& pts,
                     std::vector<std::uint8_t>& truth) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 30.0f);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  const auto ground_z = [&](float x) { return static_cast<float>(slope) * x; };
  for (int i = 0; i < 20000; ++i) {
    const float x = u(rng), y = u(rng);
    const bool in_box =
        (x > 5 && x < 10 && y > 5 && y < 10) || (x > 18 && x < 24 && y > 15 && y < 22);
    if (in_box) continue;  // the roof hides the ground
    pts.push_back({x, y, ground_z(x) + noise(rng)});
    truth.push_back(0);
  }
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (int i = 0; i < 3000; ++i) {
    const bool first = i % 2 == 0;
    const float x0 = first ? 5.0f : 18.0f, y0 = first ? 5.0f : 15.0f;
    const float w = first ? 5.0f : 6.0f, h = first ? 5.0f : 7.0f;
    const float x = x0 + w * unit(rng), y = y0 + h * unit(rng);
    pts.push_back({x, y, ground_z(x0) + 3.0f + noise(rng)});
    truth.push_back(1);
  }
  for (int i = 0; i < 400; ++i) {  // a stem from 1 m to 8 m
    const float a = 6.2832f * unit(rng);
    const float x = 14.0f + 0.2f * std::cos(a), y = 25.0f + 0.2f * std::sin(a);
    pts.push_back({x, y, ground_z(x) + 1.0f + 7.0f * unit(rng)});
    truth.push_back(1);
  }
}

TerrainConfig test_config() {
  TerrainConfig c;
  c.cloth_resolution_m = 0.5;
  c.rigidness = 3;
  c.class_threshold_m = 0.5;
  c.iterations = 500;
  c.slope_smoothing = true;
  c.max_cloth_cells = 100'000;
  return c;
}

double error_rate(std::span<const std::uint8_t> labels, const std::vector<std::uint8_t>& truth) {
  std::size_t wrong = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) wrong += labels[i] != truth[i];
  return static_cast<double>(wrong) / static_cast<double>(truth.size());
}

TEST(Csf, SeparatesObjectsFromFlatGround) {
  std::printf("seed %u\n", kSeed);
  std::vector<Point3f> pts;
  std::vector<std::uint8_t> truth;
  synthetic_scene(0.0, kSeed, pts, truth);
  Csf csf;
  ASSERT_TRUE(csf.configure(pts.size(), test_config()).ok());
  auto result = csf.process(pts);
  ASSERT_TRUE(result.ok()) << result.error().describe();
  const double err = error_rate(result->labels, truth);
  std::printf("flat: error %.4f, iterations %d, converged %d\n", err, result->stats.iterations_run,
              result->stats.converged);
  EXPECT_LT(err, 0.01);
  EXPECT_TRUE(result->stats.converged);
  EXPECT_EQ(result->stats.ground + result->stats.non_ground, pts.size());
  // The cloth follows the ground, also under the roofs.
  const auto h = result->cloth->height_at(7.5, 7.5);
  ASSERT_TRUE(h.has_value());
  EXPECT_NEAR(*h, 0.0, 0.3);
}

TEST(Csf, SeparatesObjectsFromSlopedGround) {
  std::vector<Point3f> pts;
  std::vector<std::uint8_t> truth;
  synthetic_scene(0.3, kSeed + 1, pts, truth);  // 17 degrees
  TerrainConfig config = test_config();
  config.rigidness = 2;
  Csf csf;
  ASSERT_TRUE(csf.configure(pts.size(), config).ok());
  auto result = csf.process(pts);
  ASSERT_TRUE(result.ok()) << result.error().describe();
  const double err = error_rate(result->labels, truth);
  std::printf("slope 0.3: error %.4f, iterations %d, smoothed %llu\n", err,
              result->stats.iterations_run,
              static_cast<unsigned long long>(result->stats.smoothed_particles));
  EXPECT_LT(err, 0.03);
}

TEST(Csf, EmptyNodesTakeTheEuclideanNearestFilledNode) {
  // Sparse random points: most cloth nodes are empty. Oracle: brute-force nearest filled node.
  std::mt19937 rng(kSeed + 2);
  std::uniform_real_distribution<float> u(0.0f, 20.0f);
  std::vector<Point3f> pts;
  for (int i = 0; i < 60; ++i) {
    const float x = u(rng), y = u(rng);
    pts.push_back({x, y, 0.1f * x + 0.05f * y + static_cast<float>(i % 7)});
  }
  TerrainConfig config = test_config();
  config.cloth_resolution_m = 0.5;
  config.iterations = 1;
  Csf csf;
  ASSERT_TRUE(csf.configure(pts.size(), config).ok());
  auto result = csf.process(pts);
  ASSERT_TRUE(result.ok());
  const TerrainGrid& cloth = *result->cloth;
  const std::uint32_t nx = cloth.nx, ny = cloth.ny;
  // Filled nodes and their IHV, from the points directly.
  std::vector<float> own(static_cast<std::size_t>(nx) * ny,
                         std::numeric_limits<float>::quiet_NaN());
  for (const auto& p : pts) {
    const auto ix = std::lround((p.x_m - cloth.origin_x_m) / cloth.resolution_m);
    const auto iy = std::lround((p.y_m - cloth.origin_y_m) / cloth.resolution_m);
    float& h = own[static_cast<std::size_t>(iy) * nx + static_cast<std::size_t>(ix)];
    if (std::isnan(h) || -p.z_m > h) h = -p.z_m;
  }
  const auto ihv = csf.inverted_heights();
  ASSERT_EQ(ihv.size(), own.size());
  std::size_t checked = 0;
  for (std::uint32_t y = 0; y < ny; ++y) {
    for (std::uint32_t x = 0; x < nx; ++x) {
      const std::size_t c = static_cast<std::size_t>(y) * nx + x;
      if (!std::isnan(own[c])) {
        ASSERT_EQ(ihv[c], own[c]);
        continue;
      }
      long best = std::numeric_limits<long>::max();
      for (std::uint32_t y2 = 0; y2 < ny; ++y2) {
        for (std::uint32_t x2 = 0; x2 < nx; ++x2) {
          if (std::isnan(own[static_cast<std::size_t>(y2) * nx + x2])) continue;
          const long dx = static_cast<long>(x2) - x, dy = static_cast<long>(y2) - y;
          best = std::min(best, dx * dx + dy * dy);
        }
      }
      bool matches_a_nearest = false;
      for (std::uint32_t y2 = 0; y2 < ny && !matches_a_nearest; ++y2) {
        for (std::uint32_t x2 = 0; x2 < nx; ++x2) {
          const float h = own[static_cast<std::size_t>(y2) * nx + x2];
          const long dx = static_cast<long>(x2) - x, dy = static_cast<long>(y2) - y;
          if (!std::isnan(h) && dx * dx + dy * dy == best && h == ihv[c]) {
            matches_a_nearest = true;
            break;
          }
        }
      }
      ASSERT_TRUE(matches_a_nearest) << "node " << x << "," << y;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000u);
  EXPECT_EQ(result->stats.filled_cells, checked);
}

TEST(Csf, HoleOnASlopeIsFilledFromItsRimNotFromTheNextRowNeighbour) {
  // A 0.5 slope with no points in a disc of 4 m radius (a pond, an occlusion). Filling from the
  // nearest node keeps every hole node within the rim's height range; the published code's
  // scanline fill takes the node after the hole along the row, up to 8 m * 0.5 = 4 m off.
  std::mt19937 rng(kSeed + 6);
  std::uniform_real_distribution<float> u(0.0f, 30.0f);
  std::vector<Point3f> pts;
  for (int i = 0; i < 30000; ++i) {
    const float x = u(rng), y = u(rng);
    if ((x - 15) * (x - 15) + (y - 15) * (y - 15) < 16.0f) continue;
    pts.push_back({x, y, 0.5f * x});
  }
  TerrainConfig config = test_config();
  config.iterations = 1;
  Csf csf;
  ASSERT_TRUE(csf.configure(pts.size(), config).ok());
  auto result = csf.process(pts);
  ASSERT_TRUE(result.ok());
  const TerrainGrid& cloth = *result->cloth;
  const auto ihv = csf.inverted_heights();
  double worst_m = 0.0, worst_scanline_m = 0.0;
  int hole_nodes = 0;
  for (std::uint32_t iy = 0; iy < cloth.ny; ++iy) {
    for (std::uint32_t ix = 0; ix < cloth.nx; ++ix) {
      const double x = cloth.origin_x_m + ix * cloth.resolution_m;
      const double y = cloth.origin_y_m + iy * cloth.resolution_m;
      if ((x - 15) * (x - 15) + (y - 15) * (y - 15) >= 9.0) continue;  // well inside the hole
      ++hole_nodes;
      const double true_z = 0.5 * x;
      const double filled_z =
          -static_cast<double>(ihv[static_cast<std::size_t>(iy) * cloth.nx + ix]);
      worst_m = std::max(worst_m, std::abs(filled_z - true_z));
      // What a fill from the next filled node along +x would give: the ground at the hole's exit.
      const double x_exit = 15.0 + std::sqrt(16.0 - (y - 15) * (y - 15));
      worst_scanline_m = std::max(worst_scanline_m, 0.5 * (x_exit - x));
    }
  }
  std::printf("hole: %d nodes, worst IHV error %.2f m (scanline fill: %.2f m)\n", hole_nodes,
              worst_m, worst_scanline_m);
  EXPECT_GT(hole_nodes, 100);
  // The nearest rim point of a node at most 4 m inside lies at most 4 m away, 2 m of height on
  // the 0.5 slope; the scanline fill reaches across the whole disc (up to 7 m, 3.5 m of height).
  EXPECT_LT(worst_m, 2.1);
  EXPECT_LT(worst_m, 0.7 * worst_scanline_m);
}

TEST(Csf, GroundSupportMarksMeasuredNodesAndNotAHole) {
  // Flat ground with no points within 4 m of (15, 15) (the blind zone under a sensor): the cloth
  // bridges the hole, so its nodes there carry no ground support; nodes on the sampled ground do.
  std::mt19937 rng(kSeed + 7);
  std::uniform_real_distribution<float> u(0.0f, 30.0f);
  std::vector<Point3f> pts;
  for (int i = 0; i < 40000; ++i) {
    const float x = u(rng), y = u(rng);
    if ((x - 15) * (x - 15) + (y - 15) * (y - 15) < 16.0f) continue;
    pts.push_back({x, y, 0.0f});
  }
  Csf csf;
  ASSERT_TRUE(csf.configure(pts.size(), test_config()).ok());
  auto result = csf.process(pts);
  ASSERT_TRUE(result.ok());
  const TerrainGrid& cloth = *result->cloth;
  ASSERT_EQ(cloth.ground_support.size(), cloth.height_m.size());
  int hole = 0, hole_supported = 0, ground = 0, ground_supported = 0;
  for (std::uint32_t iy = 0; iy < cloth.ny; ++iy) {
    for (std::uint32_t ix = 0; ix < cloth.nx; ++ix) {
      const double x = cloth.origin_x_m + ix * cloth.resolution_m;
      const double y = cloth.origin_y_m + iy * cloth.resolution_m;
      const double d = std::hypot(x - 15.0, y - 15.0);
      if (d < 3.5) {
        ++hole;
        hole_supported += cloth.supported(ix, iy);
      } else if (d > 4.5 && x > 1.0 && x < 29.0 && y > 1.0 && y < 29.0) {
        ++ground;
        ground_supported += cloth.supported(ix, iy);
      }
    }
  }
  EXPECT_GT(hole, 100);
  EXPECT_EQ(hole_supported, 0);
  EXPECT_GT(ground, 2000);
  EXPECT_EQ(ground_supported, ground);  // ~11 points per 0.25 m^2 node: every one is hit
}

TEST(Csf, NonFinitePointsAreNonGroundAndCounted) {
  std::vector<Point3f> pts;
  std::vector<std::uint8_t> truth;
  synthetic_scene(0.0, kSeed + 3, pts, truth);
  pts.insert(pts.begin() + 5, Point3f{std::numeric_limits<float>::quiet_NaN(), 0, 0});
  pts.push_back(Point3f{0, std::numeric_limits<float>::infinity(), 0});
  Csf csf;
  ASSERT_TRUE(csf.configure(pts.size(), test_config()).ok());
  auto result = csf.process(pts);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->stats.non_finite, 2u);
  EXPECT_EQ(result->labels.size(), pts.size());
  EXPECT_EQ(result->labels[5], kLabelNonGround);
  EXPECT_EQ(result->labels.back(), kLabelNonGround);
  EXPECT_EQ(result->labels[4], kLabelGround);  // a ground point, still aligned
  EXPECT_EQ(result->labels[6], kLabelGround);
}

TEST(Csf, TooLargeBoxIsACapacityErrorNamingTheBox) {
  const std::vector<Point3f> pts = {{0, 0, 0}, {1000, 500, 1}};
  Csf csf;
  ASSERT_TRUE(csf.configure(pts.size(), test_config()).ok());
  auto result = csf.process(pts);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.error().code, ErrorCode::kCapacity);
  EXPECT_NE(result.error().message.find("1000 m x 500 m"), std::string::npos)
      << result.error().message;
  EXPECT_NE(result.error().message.find("2005 x 1005 = 2015025 cloth cells"), std::string::npos)
      << result.error().message;
  EXPECT_NE(result.error().message.find("max_cloth_cells = 100000"), std::string::npos);
}

TEST(Csf, TooManyPointsIsACapacityError) {
  const std::vector<Point3f> pts = {{0, 0, 0}, {1, 1, 0}, {2, 2, 0}};
  Csf csf;
  ASSERT_TRUE(csf.configure(2, test_config()).ok());
  auto result = csf.process(pts);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.error().code, ErrorCode::kCapacity);
}

TEST(Csf, RejectsBadParameters) {
  TerrainConfig c = test_config();
  c.rigidness = 4;
  Csf csf;
  EXPECT_FALSE(csf.configure(10, c).ok());
  c = test_config();
  c.cloth_resolution_m = 0.0;
  EXPECT_FALSE(csf.configure(10, c).ok());
}

TEST(Csf, ShouldStopEndsTheSimulationEarly) {
  std::vector<Point3f> pts;
  std::vector<std::uint8_t> truth;
  synthetic_scene(0.0, kSeed + 4, pts, truth);
  Csf csf;
  ASSERT_TRUE(csf.configure(pts.size(), test_config()).ok());
  int polls = 0;
  const CsfShouldStop stop = [&polls] { return ++polls >= 2; };
  auto result = csf.process(pts, stop);
  ASSERT_TRUE(result.ok());
  EXPECT_TRUE(result->stats.stopped_early);
  EXPECT_FALSE(result->stats.converged);
  EXPECT_EQ(result->stats.iterations_run, 2 * Csf::kStopPollIterations);
  EXPECT_EQ(polls, 2);
  EXPECT_EQ(result->labels.size(), pts.size());
}

TEST(Csf, ProcessDoesNotAllocate) {
  ASSERT_TRUE(alloc_guard::hooks_installed());
  std::vector<Point3f> pts;
  std::vector<std::uint8_t> truth;
  synthetic_scene(0.2, kSeed + 5, pts, truth);
  Csf csf;
  ASSERT_TRUE(csf.configure(pts.size(), test_config()).ok());
  int polls = 0;
  const CsfShouldStop stop = [&polls] { return ++polls > 1000; };
  std::uint64_t ground = 0;
  const auto allocations = alloc_guard::count_allocations([&] {
    for (int run = 0; run < 2; ++run) {
      auto result = csf.process(pts, stop);
      if (result.ok()) ground += result->stats.ground;
    }
  });
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(ground, 0u);
}

using ReversedRunner = test_support::ReversedTaskRunner;

TEST(Csf, ChunksOnAnyLaneGiveTheSequentialResult) {
  std::vector<Point3f> pts;
  std::vector<std::uint8_t> truth;
  synthetic_scene(0.3, kSeed + 6, pts, truth);
  pts.insert(pts.begin() + 7, Point3f{std::numeric_limits<float>::quiet_NaN(), 0, 0});
  Csf sequential, lanes;
  ASSERT_TRUE(sequential.configure(pts.size(), test_config()).ok());
  ASSERT_TRUE(lanes.configure(pts.size(), test_config(), 0, 3).ok());
  auto want = sequential.process(pts);
  ASSERT_TRUE(want.ok());
  ReversedRunner runner;
  Result<CsfResult> got = fail(ErrorCode::kInternal, "not run");
  const auto allocations =
      alloc_guard::count_allocations([&] { got = lanes.process(pts, {}, &runner); });
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(runner.tasks, 3u * 12u);  // three passes of 4 chunks per lane
  EXPECT_EQ(got->stats.ground, want->stats.ground);
  EXPECT_EQ(got->stats.non_finite, 1u);
  EXPECT_EQ(got->stats.iterations_run, want->stats.iterations_run);
  EXPECT_TRUE(
      std::equal(got->labels.begin(), got->labels.end(), want->labels.begin(), want->labels.end()));
  const TerrainGrid& a = *got->cloth;
  const TerrainGrid& b = *want->cloth;
  ASSERT_EQ(a.nx, b.nx);
  ASSERT_EQ(a.ny, b.ny);
  EXPECT_EQ(a.origin_x_m, b.origin_x_m);
  EXPECT_EQ(a.height_m, b.height_m);
  EXPECT_EQ(a.ground_support, b.ground_support);
  const auto ia = lanes.inverted_heights(), ib = sequential.inverted_heights();
  ASSERT_EQ(ia.size(), ib.size());
  for (std::size_t c = 0; c < ia.size(); ++c) {
    EXPECT_TRUE(ia[c] == ib[c] || (std::isnan(ia[c]) && std::isnan(ib[c]))) << "node " << c;
  }
  // A runner with more lanes than configured is not used: the passes run in order.
  ReversedRunner unused;
  ASSERT_TRUE(sequential.process(pts, {}, &unused).ok());
  EXPECT_EQ(unused.tasks, 0u);
  EXPECT_FALSE(lanes.configure(pts.size(), test_config(), 0, 0).ok());
}

}  // namespace
}  // namespace sylva
