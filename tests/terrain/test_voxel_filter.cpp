// VoxelFilter against a brute-force std::map oracle, its drop counters and its allocation freedom.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <tuple>
#include <vector>

#include "core/algo/voxel_filter.hpp"
#include "core/base/alloc_guard.hpp"

namespace sylva {
namespace {

constexpr std::uint32_t kSeed = 20240601;

std::vector<Point3f> random_points(std::size_t n, float half_extent_m, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-half_extent_m, half_extent_m);
  std::vector<Point3f> pts(n);
  for (auto& p : pts) p = {u(rng), u(rng), u(rng)};
  return pts;
}

struct Sum {
  double x = 0, y = 0, z = 0;
  int n = 0;
};

TEST(VoxelFilter, MatchesMapOracleOnRandomScans) {
  std::printf("seed %u\n", kSeed);
  const double size = 0.37;
  const Point3d origin{1.5, -2.25, 0.125};
  auto pts = random_points(20000, 5.0f, kSeed);
  VoxelFilter filter;
  ASSERT_TRUE(filter.configure(pts.size(), size, origin).ok());
  for (std::size_t begin = 0; begin < pts.size(); begin += 3333) {  // scan by scan
    const std::size_t n = std::min<std::size_t>(3333, pts.size() - begin);
    filter.add(std::span<const Point3f>(pts.data() + begin, n));
  }
  FixedVector<Point3f> out(pts.size());
  auto stats = filter.finish(out);
  ASSERT_TRUE(stats.ok());

  std::map<std::tuple<long, long, long>, Sum> oracle;
  const double inv = 1.0 / size;
  for (const auto& p : pts) {
    auto key = std::make_tuple(static_cast<long>(std::floor((p.x_m - origin.x_m) * inv)),
                               static_cast<long>(std::floor((p.y_m - origin.y_m) * inv)),
                               static_cast<long>(std::floor((p.z_m - origin.z_m) * inv)));
    auto& s = oracle[key];
    s.x += p.x_m;
    s.y += p.y_m;
    s.z += p.z_m;
    ++s.n;
  }
  EXPECT_EQ(stats->added, pts.size());
  EXPECT_EQ(stats->accepted, pts.size());
  EXPECT_EQ(stats->kept, oracle.size());
  ASSERT_EQ(out.size(), oracle.size());
  // Each output point is the centroid of exactly one oracle voxel (its own voxel).
  std::size_t matched = 0;
  for (const auto& c : out) {
    auto key = std::make_tuple(static_cast<long>(std::floor((c.x_m - origin.x_m) * inv)),
                               static_cast<long>(std::floor((c.y_m - origin.y_m) * inv)),
                               static_cast<long>(std::floor((c.z_m - origin.z_m) * inv)));
    auto it = oracle.find(key);
    ASSERT_NE(it, oracle.end());
    EXPECT_NEAR(c.x_m, it->second.x / it->second.n, 1e-5);
    EXPECT_NEAR(c.y_m, it->second.y / it->second.n, 1e-5);
    EXPECT_NEAR(c.z_m, it->second.z / it->second.n, 1e-5);
    ++matched;
  }
  EXPECT_EQ(matched, oracle.size());
}

TEST(VoxelFilter, CountsNonFiniteOutOfRangeAndCapacityDrops) {
  VoxelFilter filter;
  ASSERT_TRUE(filter.configure(4, 1.0).ok());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const float far = 2.0e6f;  // beyond 2^20 voxels of 1 m
  const std::vector<Point3f> pts = {{0.1f, 0.1f, 0.1f}, {nan, 0, 0},       {0, inf, 0},
                                    {far, 0, 0},        {0, -far, 0},      {0.2f, 0.2f, 0.2f},
                                    {5, 5, 5},          {7, 7, 7},         {9, 9, 9},
                                    {5.5f, 5.5f, 5.5f}, {0.3f, 0.3f, 0.3f}};
  filter.add(pts);
  FixedVector<Point3f> out(8);
  auto stats = filter.finish(out);
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->added, 11u);
  EXPECT_EQ(stats->dropped_non_finite, 2u);
  EXPECT_EQ(stats->dropped_out_of_range, 2u);
  // Four points fill the buffer of four. Folded, {0.1..} and {0.2..} share one entry, and the one
  // entry left free is too little for a run and the scratch of its merge: {9,9,9} and the points
  // after it are dropped, even those whose voxel is already held.
  EXPECT_EQ(stats->dropped_capacity, 3u);
  EXPECT_EQ(stats->accepted, 4u);
  EXPECT_EQ(stats->kept, 3u);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_NEAR(out[0].x_m, 0.15f, 1e-6f);  // key order: z-major, so the voxel at the origin first
  // The filter is empty again for the next payload.
  EXPECT_EQ(filter.stats().added, 0u);
}

TEST(VoxelFilter, APayloadOfMorePointsThanTheCapacityFitsWhileItsVoxelsDo) {
  // 40 000 points in 1000 voxels of 0.5 m, fed in scans of 700, into room for 2000 entries: each
  // scan is folded as it arrives, so every point is kept and every centroid is exact.
  std::mt19937 rng(kSeed + 4);
  std::uniform_int_distribution<int> voxel(0, 999);
  std::uniform_real_distribution<float> within(0.01f, 0.49f);
  std::vector<Point3f> pts(40000);
  std::map<int, Sum> oracle;
  for (auto& p : pts) {
    const int v = voxel(rng);
    p = {static_cast<float>(v % 10) * 0.5f + within(rng),
         static_cast<float>((v / 10) % 10) * 0.5f + within(rng),
         static_cast<float>(v / 100) * 0.5f + within(rng)};
    Sum& s = oracle[v];
    s.x += p.x_m;
    s.y += p.y_m;
    s.z += p.z_m;
    ++s.n;
  }
  VoxelFilter filter;
  ASSERT_TRUE(filter.configure(2000, 0.5).ok());
  for (std::size_t begin = 0; begin < pts.size(); begin += 700) {
    filter.add(std::span<const Point3f>(pts.data() + begin,
                                        std::min<std::size_t>(700, pts.size() - begin)));
  }
  FixedVector<Point3f> out(2000);
  auto stats = filter.finish(out);
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->dropped_capacity, 0u);
  EXPECT_EQ(stats->accepted, pts.size());
  ASSERT_EQ(out.size(), oracle.size());
  for (const Point3f& c : out) {
    const int v = static_cast<int>(c.x_m / 0.5f) + 10 * static_cast<int>(c.y_m / 0.5f) +
                  100 * static_cast<int>(c.z_m / 0.5f);
    const auto it = oracle.find(v);
    ASSERT_NE(it, oracle.end());
    EXPECT_NEAR(c.x_m, it->second.x / it->second.n, 1e-5);
    EXPECT_NEAR(c.y_m, it->second.y / it->second.n, 1e-5);
    EXPECT_NEAR(c.z_m, it->second.z / it->second.n, 1e-5);
  }
}

TEST(VoxelFilter, KeyRangeEdgesAreNotWrapped) {
  VoxelFilter filter;
  ASSERT_TRUE(filter.configure(4, 1.0).ok());
  std::uint64_t a = 0, b = 0;
  EXPECT_TRUE(filter.key_of({-1048576.0f, 0, 0}, a));   // -2^20: the lowest voxel
  EXPECT_FALSE(filter.key_of({-1048577.0f, 0, 0}, b));  // one below
  EXPECT_TRUE(filter.key_of({1048575.5f, 0, 0}, b));    // 2^20 - 1: the highest
  EXPECT_FALSE(filter.key_of({1048576.0f, 0, 0}, b));
  EXPECT_NE(a, b);
}

TEST(VoxelFilter, AnOutputTooSmallGetsAnEvenThinningAndCountsTheRest) {
  VoxelFilter filter;
  ASSERT_TRUE(filter.configure(10, 1.0).ok());
  const std::vector<Point3f> pts = {{0, 0, 0}, {2, 0, 0}, {4, 0, 0}, {6, 0, 0}};
  filter.add(pts);
  FixedVector<Point3f> out(2);
  auto stats = filter.finish(out);
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->thinned_voxels, 2u);
  EXPECT_EQ(stats->kept, 2u);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_FLOAT_EQ(out[0].x_m, 2.0f);  // every other voxel: the second and the fourth
  EXPECT_FLOAT_EQ(out[1].x_m, 6.0f);
  EXPECT_EQ(filter.runs(), 0u);  // and the filter is empty for the next payload
}

// The centroids of `pts` fed in `chunk`-point scans, in output order.
std::vector<Point3f> voxelise(const std::vector<Point3f>& pts, std::size_t chunk, double size,
                              std::size_t max_runs = VoxelFilter::kDefaultMaxRuns) {
  VoxelFilter filter;
  EXPECT_TRUE(filter.configure(pts.size(), size, {0.25, -0.5, 0.125}, max_runs).ok());
  for (std::size_t begin = 0; begin < pts.size(); begin += chunk) {
    filter.add(std::span<const Point3f>(pts.data() + begin, std::min(chunk, pts.size() - begin)));
  }
  FixedVector<Point3f> out(pts.size());
  auto stats = filter.finish(out);
  EXPECT_TRUE(stats.ok());
  EXPECT_EQ(filter.runs(), 0u);
  return {out.begin(), out.end()};
}

void expect_same_cloud(const std::vector<Point3f>& a, const std::vector<Point3f>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {  // same voxels in the same (key) order
    EXPECT_NEAR(a[i].x_m, b[i].x_m, 1e-6) << i;
    EXPECT_NEAR(a[i].y_m, b[i].y_m, 1e-6) << i;
    EXPECT_NEAR(a[i].z_m, b[i].z_m, 1e-6) << i;
  }
}

TEST(VoxelFilter, MergingScanRunsEqualsSortingThePayloadOnce) {
  // Dense enough that most voxels hold points of several scans (the case the merge must get right).
  auto pts = random_points(60000, 0.6f, kSeed + 2);
  const auto once = voxelise(pts, pts.size(), 0.05);  // one run: the whole payload sorted at once
  ASSERT_GT(once.size(), 1000u);
  ASSERT_LT(once.size(), pts.size() / 4);
  for (const std::size_t chunk : {1u, 7u, 1000u, 4099u}) {
    SCOPED_TRACE(chunk);
    expect_same_cloud(voxelise(pts, chunk, 0.05, 1u << 16), once);
  }
  // More scans than runs: the tail joins the last run and is sorted at finish().
  expect_same_cloud(voxelise(pts, 1000, 0.05, 3), once);
  expect_same_cloud(voxelise(pts, 1000, 0.05, 1), once);
}

TEST(VoxelFilter, ATooSmallOutputKeepsEvenlySpacedVoxelsOfTheFullResult) {
  auto pts = random_points(5000, 1.0f, kSeed + 3);
  const auto expected = voxelise(pts, 500, 0.1);
  VoxelFilter filter;
  ASSERT_TRUE(filter.configure(pts.size(), 0.1, {0.25, -0.5, 0.125}).ok());
  for (std::size_t begin = 0; begin < pts.size(); begin += 500) {
    filter.add(std::span<const Point3f>(pts.data() + begin, 500));
  }
  const std::size_t cap = expected.size() / 3;
  FixedVector<Point3f> out(cap);
  auto stats = filter.finish(out);
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->kept, cap);
  EXPECT_EQ(stats->thinned_voxels, expected.size() - cap);
  ASSERT_EQ(out.size(), cap);
  // Voxel j of the full result is kept when floor(j * cap / total) advances.
  std::size_t k = 0;
  for (std::size_t j = 0; j < expected.size(); ++j) {
    if ((j * cap) / expected.size() == ((j + 1) * cap) / expected.size()) continue;
    ASSERT_LT(k, out.size());
    EXPECT_NEAR(out[k].x_m, expected[j].x_m, 1e-6) << j;
    EXPECT_NEAR(out[k].z_m, expected[j].z_m, 1e-6) << j;
    ++k;
  }
  EXPECT_EQ(k, cap);
}

TEST(VoxelFilter, RejectsBadConfiguration) {
  VoxelFilter filter;
  EXPECT_FALSE(filter.configure(10, 0.0).ok());
  EXPECT_FALSE(filter.configure(10, std::numeric_limits<double>::quiet_NaN()).ok());
  EXPECT_FALSE(filter.configure(0, 0.1).ok());
  EXPECT_FALSE(filter.configure(10, 0.1, {}, 0).ok());
}

TEST(VoxelFilter, AddAndFinishDoNotAllocate) {
  ASSERT_TRUE(alloc_guard::hooks_installed());
  auto pts = random_points(50000, 20.0f, kSeed + 1);
  VoxelFilter filter;
  ASSERT_TRUE(filter.configure(pts.size(), 0.05).ok());
  FixedVector<Point3f> out(pts.size());
  std::uint64_t kept = 0;
  const auto allocations = alloc_guard::count_allocations([&] {
    for (int payload = 0; payload < 2; ++payload) {
      filter.add(std::span<const Point3f>(pts.data(), pts.size() / 2));
      filter.add(std::span<const Point3f>(pts.data() + pts.size() / 2, pts.size() / 2));
      auto stats = filter.finish(out);
      if (stats.ok()) kept += stats->kept;
    }
  });
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(kept, 0u);
}

}  // namespace
}  // namespace sylva
