// Throughput of the payload's stages before segmentation on synthetic clouds (a 40 m box): the
// voxel filter, the scan registration and the CSF, with the heap allocations of each
// steady-state call reported as the counter "allocs_per_call".
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/algo/voxel_filter.hpp"
#include "core/base/alloc_guard.hpp"
#include "core/mapping/scan_registration.hpp"
#include "core/terrain/csf.hpp"

namespace sylva {
namespace {

constexpr std::uint32_t kSeed = 99;

std::vector<Point3f> random_box(std::size_t n) {
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<float> u(-20.0f, 20.0f);
  std::vector<Point3f> pts(n);
  for (auto& p : pts) p = {u(rng), u(rng), 0.25f * u(rng)};
  return pts;
}

/// Rolling ground in a 40 m square, with 30 stems (0.2 m radius, 10 m tall) and a 4 m box.
std::vector<Point3f> forest(std::size_t n) {
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<float> u(-20.0f, 20.0f), unit(0.0f, 1.0f);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  const auto ground = [](float x, float y) { return 1.5f * std::sin(0.15f * x) + 0.1f * y; };
  std::vector<Point3f> pts;
  pts.reserve(n);
  std::vector<Point3f> stems(30);
  for (auto& s : stems) s = {u(rng), u(rng), 0.0f};
  while (pts.size() < n) {
    const float r = unit(rng);
    if (r < 0.6f) {
      const float x = u(rng), y = u(rng);
      pts.push_back({x, y, ground(x, y) + noise(rng)});
    } else if (r < 0.9f) {
      const Point3f& s = stems[pts.size() % stems.size()];
      const float a = 6.2832f * unit(rng);
      const float x = s.x_m + 0.2f * std::cos(a), y = s.y_m + 0.2f * std::sin(a);
      pts.push_back({x, y, ground(x, y) + 10.0f * unit(rng)});
    } else {
      const float x = 5.0f + 4.0f * unit(rng), y = -10.0f + 4.0f * unit(rng);
      pts.push_back({x, y, ground(5.0f, -10.0f) + 2.5f + noise(rng)});
    }
  }
  return pts;
}

void BM_VoxelFilter(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto pts = random_box(n);
  VoxelFilter filter;
  if (!filter.configure(n, 0.01).ok()) state.SkipWithError("configure failed");
  FixedVector<Point3f> out(n);
  std::uint64_t allocations = 0, calls = 0, kept = 0;
  for (auto _ : state) {
    allocations += alloc_guard::count_allocations([&] {
      // Scan by scan, as the payload accumulator feeds it (100 scans).
      const std::size_t step = n / 100;
      for (std::size_t b = 0; b < n; b += step) {
        filter.add(std::span<const Point3f>(pts.data() + b, std::min(step, n - b)));
      }
      auto stats = filter.finish(out);
      if (stats.ok()) kept = stats->kept;
    });
    ++calls;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(n));
  state.counters["allocs_per_call"] =
      static_cast<double>(allocations) / static_cast<double>(calls ? calls : 1);
  state.counters["kept"] = static_cast<double>(kept);
}
BENCHMARK(BM_VoxelFilter)->Arg(1'000'000)->Arg(5'000'000)->Unit(benchmark::kMillisecond);

// finish() alone: the part of the voxel filter inside the payload's latency window (the scans'
// add() calls, 200 per payload as on a 20 m walk, run with the timer paused).
void BM_VoxelFilterFinish(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto pts = random_box(n);
  VoxelFilter filter;
  // Capacity with 10 % room, as a payload that did not fill its buffer (the merge scratch).
  if (!filter.configure(n + n / 10, 0.01).ok()) state.SkipWithError("configure failed");
  FixedVector<Point3f> out(n);
  std::uint64_t kept = 0, runs = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const std::size_t step = n / 200;
    for (std::size_t b = 0; b < n; b += step) {
      filter.add(std::span<const Point3f>(pts.data() + b, std::min(step, n - b)));
    }
    runs = filter.runs();
    state.ResumeTiming();
    auto stats = filter.finish(out);
    if (stats.ok()) kept = stats->kept;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(n));
  state.counters["kept"] = static_cast<double>(kept);
  state.counters["runs"] = static_cast<double>(runs);
}
BENCHMARK(BM_VoxelFilterFinish)->Arg(5'000'000)->Unit(benchmark::kMillisecond);

// One payload's scan registration: 200 scans 10 cm apart along a 20 m walk through forest(),
// each the points within 14 m of the sensor (up to 103 k) placed with an odometry that drifts
// 1 cm and 0.05 degrees of yaw per scan, registered with the default configuration.
void BM_ScanRegistration(benchmark::State& state) {
  constexpr int kScans = 200;
  const auto world = forest(220'000);
  std::vector<std::vector<Point3f>> scans(kScans);
  std::vector<Eigen::Vector3d> sensors(kScans);
  std::size_t most = 0;
  for (int i = 0; i < kScans; ++i) {
    const Eigen::Vector3d sensor(-10.0 + 0.1 * i, 0.0, 1.5);
    Eigen::Isometry3d drift = Eigen::Isometry3d::Identity();
    drift.linear() =
        Eigen::AngleAxisd(0.05 * i * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    drift.translation() = Eigen::Vector3d(0.0, 0.01 * i, 0.0);
    for (const Point3f& p : world) {
      const Eigen::Vector3d w(p.x_m, p.y_m, p.z_m);
      if ((w - sensor).norm() > 14.0) continue;
      const Eigen::Vector3d placed = drift * w;
      scans[static_cast<std::size_t>(i)].push_back({static_cast<float>(placed.x()),
                                                    static_cast<float>(placed.y()),
                                                    static_cast<float>(placed.z())});
    }
    sensors[static_cast<std::size_t>(i)] = drift * sensor;
    most = std::max(most, scans[static_cast<std::size_t>(i)].size());
  }
  ScanRegistration registration;
  if (!registration.configure(PayloadRegistrationConfig{}, most).ok()) {
    state.SkipWithError("configure failed");
  }
  std::vector<Point3f> work(most);
  std::uint64_t allocations = 0, calls = 0;
  for (auto _ : state) {
    state.PauseTiming();
    registration.reset();
    state.ResumeTiming();
    allocations += alloc_guard::count_allocations([&] {
      for (int i = 0; i < kScans; ++i) {
        const auto& scan = scans[static_cast<std::size_t>(i)];
        std::copy(scan.begin(), scan.end(), work.begin());
        benchmark::DoNotOptimize(registration.register_scan(
            std::span<Point3f>(work.data(), scan.size()), sensors[static_cast<std::size_t>(i)]));
      }
    });
    ++calls;
  }
  const RegistrationStats& stats = registration.stats();
  state.counters["allocs_per_call"] =
      static_cast<double>(allocations) / static_cast<double>(calls ? calls : 1);
  state.counters["points_per_scan"] = static_cast<double>(most);
  state.counters["registered_share"] =
      static_cast<double>(stats.scans_registered) /
      static_cast<double>(std::max<std::uint64_t>(
          1, stats.scans_registered + stats.scans_few_matches + stats.scans_step_too_large));
  state.counters["map_voxels"] = static_cast<double>(registration.map_voxels());
}
BENCHMARK(BM_ScanRegistration)->Unit(benchmark::kMillisecond);

void BM_Csf(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto pts = forest(n);
  TerrainConfig config;  // paper defaults: 0.5 m cloth, rigidness 3, slope smoothing
  Csf csf;
  if (!csf.configure(n, config, 200'000).ok()) state.SkipWithError("configure failed");
  std::uint64_t allocations = 0, calls = 0, ground = 0;
  std::int32_t iterations = 0;
  for (auto _ : state) {
    allocations += alloc_guard::count_allocations([&] {
      auto result = csf.process(pts);
      if (result.ok()) {
        ground = result->stats.ground;
        iterations = result->stats.iterations_run;
      }
    });
    ++calls;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(n));
  state.counters["allocs_per_call"] =
      static_cast<double>(allocations) / static_cast<double>(calls ? calls : 1);
  state.counters["ground_share"] = static_cast<double>(ground) / static_cast<double>(n);
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_Csf)->Arg(1'000'000)->Arg(5'000'000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace sylva
