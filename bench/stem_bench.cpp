// Micro benchmarks of the stem module: single-tree reconstruction on the ITSMe tree (plain Bullock
// fitter), the canopy hull, and the nearest-axis assignment of a payload-sized cloud.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/segmentation/voronoi_assignment.hpp"
#include "core/stem/canopy_hull.hpp"
#include "core/stem/stem_reconstruction.hpp"
#include "rt/pipeline/single_tree_stem.hpp"

namespace sylva {
namespace {

void BM_ReconstructItsmeTree(benchmark::State& state) {
  auto cloud = io::read_point_cloud(std::string(SYLVA_SHARED_DATA) + "/trees/itsme_tree_1.xyz");
  if (!cloud) {
    state.SkipWithError("needs ../shared/data/trees/itsme_tree_1.xyz");
    return;
  }
  const MethodConfig method;
  auto terrain = estimate_constant_terrain_m(cloud->points, kTerrainLowestShare);
  StemCapacity capacity;
  capacity.max_clusters = 1;
  capacity.max_slice_points = cloud->points.size();
  capacity.max_canopy_points = cloud->points.size();
  StemReconstructor reconstructor(method.reconstruction, method.segmentation, capacity);
  BullockFitter fitter;
  const std::span<const Point3f> cluster(cloud->points);
  for (auto _ : state) {
    Status status = reconstructor.reconstruct(std::span(&cluster, 1), {nullptr, *terrain}, fitter);
    benchmark::DoNotOptimize(status);
  }
  state.counters["dbh_m"] = reconstructor.traits().dbh_m;
  state.counters["canopy_points"] = reconstructor.traits().canopy.canopy_points;
}
BENCHMARK(BM_ReconstructItsmeTree)->Unit(benchmark::kMillisecond);

void BM_ConvexHullBall(benchmark::State& state) {
  // Arguments: points, and the prefilter off (0) or on (1); compare the pairs within one run.
  const auto n = static_cast<std::size_t>(state.range(0));
  const bool prefilter = state.range(1) != 0;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Point3d> points;
  for (std::size_t i = 0; i < n; ++i) points.push_back({3 * g(rng), 3 * g(rng), 12 + 2 * g(rng)});
  ConvexHull3 hull(n);
  for (auto _ : state) {
    Status status = hull.compute(points, prefilter);
    benchmark::DoNotOptimize(status);
  }
  state.counters["faces"] = static_cast<double>(hull.faces().size());
  state.counters["points_kept"] = static_cast<double>(hull.points().size());
}
BENCHMARK(BM_ConvexHullBall)
    ->Args({2'000, 0})
    ->Args({2'000, 1})
    ->Args({20'000, 0})
    ->Args({20'000, 1})
    ->Args({200'000, 0})
    ->Args({200'000, 1})
    ->Unit(benchmark::kMillisecond);

void BM_AssignToAxes(benchmark::State& state) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0.0, 40.0);
  std::vector<Point3f> points(1'000'000);
  for (Point3f& p : points) {
    p = {static_cast<float>(u(rng)), static_cast<float>(u(rng)), static_cast<float>(u(rng) / 2)};
  }
  std::vector<BandCylinder> axes;
  for (int i = 0; i < 40; ++i) {
    const double x = u(rng), y = u(rng);
    axes.push_back({{x, y, 0.5}, {x, y, 1.5}, 0.15, 0.0});
  }
  std::vector<std::int32_t> labels(points.size());
  for (auto _ : state) {
    const AssignmentStats stats = assign_to_axes(points, axes, 5.0, labels);
    benchmark::DoNotOptimize(stats);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * points.size()));
}
BENCHMARK(BM_AssignToAxes)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace sylva
