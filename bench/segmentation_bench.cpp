// PayloadSegmenter::process() on a synthetic ~2 M-point payload (40 m square, 40 stems, 20
// bushes, canopy; tests/segmentation/synthetic_payload.hpp), and its stages run alone on the same
// data: CSF, DBSCAN of the three bands, band-cylinder fits of the band clusters, and the
// nearest-axis assignment. The core has no clock, so stage times come from here. Allocations per
// process() call are the counter "allocs_per_call".
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <memory>
#include <vector>

#include "core/algo/circle_fitters.hpp"
#include "core/algo/dbscan.hpp"
#include "core/base/alloc_guard.hpp"
#include "core/geometry/pose_math.hpp"
#include "core/segmentation/band_cylinder.hpp"
#include "core/segmentation/payload_segmenter.hpp"
#include "core/segmentation/voronoi_assignment.hpp"
#include "core/terrain/csf.hpp"
#include "tests/segmentation/synthetic_payload.hpp"

namespace sylva {
namespace {

/// The payload, its gravity-aligned copy, the normalised non-ground points and the band points.
struct Fixture {
  synth::SyntheticPayload payload;
  std::vector<Point3f> gravity_aligned_points;
  std::vector<Point3f> normalised;
  std::vector<Point3f> bands[3];
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture out;
    synth::SyntheticSceneOptions o;
    o.seed = 21;
    o.half_extent_m = 20.0;
    o.stems = 40;
    o.bushes = 20;
    out.payload = synth::make_synthetic_payload(o);
    std::printf("segmentation bench payload: seed %llu, %zu points\n",
                static_cast<unsigned long long>(o.seed), out.payload.points_sensor.size());
    const Pose& pose = out.payload.map_from_sensor;
    const Eigen::Matrix3f r =
        (to_isometry(gravity_aligned(pose)).rotation().transpose() * to_isometry(pose).rotation())
            .cast<float>();
    for (const Point3f& p : out.payload.points_sensor) {
      const Eigen::Vector3f g = r * Eigen::Vector3f(p.x_m, p.y_m, p.z_m);
      out.gravity_aligned_points.push_back({g.x(), g.y(), g.z()});
    }
    Csf csf;
    if (!csf.configure(out.gravity_aligned_points.size(), TerrainConfig{}).ok()) return out;
    Result<CsfResult> c = csf.process(out.gravity_aligned_points);
    if (!c.ok()) return out;
    const SegmentationConfig seg;
    for (std::size_t i = 0; i < out.gravity_aligned_points.size(); ++i) {
      const Point3f& p = out.gravity_aligned_points[i];
      if (c.value().labels[i] == kLabelGround) continue;
      const auto h = c.value().cloth->height_at(p.x_m, p.y_m);
      if (!h) continue;
      const Point3f q{p.x_m, p.y_m, static_cast<float>(p.z_m - *h)};
      out.normalised.push_back(q);
      for (std::size_t b = 0; b < 3; ++b) {
        if (q.z_m >= seg.band_low_m[b] && q.z_m <= seg.band_high_m[b]) out.bands[b].push_back(q);
      }
    }
    return out;
  }();
  return f;
}

// Arg: the capacity the segmenter is configured for; 0 = the payload's size. The mission
// configures payload.max_points (6 M), so buffers sized by the capacity show at 6'000'000.
void BM_PayloadSegmenterProcess(benchmark::State& state) {
  const Fixture& f = fixture();
  const auto& pts = f.payload.points_sensor;
  PayloadSegmenter seg;
  const auto capacity = static_cast<std::size_t>(state.range(0));
  if (!seg.configure(MethodConfig{}, capacity == 0 ? pts.size() : capacity).ok()) {
    state.SkipWithError("configure failed");
  }
  std::uint64_t allocations = 0, calls = 0, axes = 0;
  for (auto _ : state) {
    allocations += alloc_guard::count_allocations([&] {
      Result<SegmentationStats> r = seg.process(pts, f.payload.map_from_sensor);
      axes = r.ok() ? r.value().kept_axes : 0;
    });
    ++calls;
  }
  state.counters["points"] = static_cast<double>(pts.size());
  state.counters["axes"] = static_cast<double>(axes);
  state.counters["allocs_per_call"] =
      static_cast<double>(allocations) / static_cast<double>(std::max<std::uint64_t>(1, calls));
}
BENCHMARK(BM_PayloadSegmenterProcess)
    ->Arg(0)
    ->Arg(6'000'000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_StageCsf(benchmark::State& state) {
  const Fixture& f = fixture();
  Csf csf;
  if (!csf.configure(f.gravity_aligned_points.size(), TerrainConfig{}).ok()) {
    state.SkipWithError("configure failed");
  }
  for (auto _ : state) {
    Result<CsfResult> r = csf.process(f.gravity_aligned_points);
    benchmark::DoNotOptimize(r);
  }
  state.counters["points"] = static_cast<double>(f.gravity_aligned_points.size());
}
BENCHMARK(BM_StageCsf)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StageDbscanBands(benchmark::State& state) {
  const Fixture& f = fixture();
  const std::size_t n = f.normalised.size();
  Dbscan dbscan(SegmentationConfig{}, n);
  std::vector<std::int32_t> labels(n);
  std::vector<std::uint32_t> sizes(n);
  std::size_t band_points = 0;
  for (const auto& band : f.bands) band_points += band.size();
  for (auto _ : state) {
    for (const auto& band : f.bands) {
      Result<DbscanStats> r =
          dbscan.cluster(band, std::span<std::int32_t>(labels.data(), band.size()),
                         std::span<std::uint32_t>(sizes.data(), band.size()));
      benchmark::DoNotOptimize(r);
    }
  }
  state.counters["band_points"] = static_cast<double>(band_points);
}
BENCHMARK(BM_StageDbscanBands)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StageCylinderFits(benchmark::State& state) {
  const Fixture& f = fixture();
  const SegmentationConfig config;
  // The clusters, gathered once: every DBSCAN cluster of min_cluster_points or more.
  std::vector<std::vector<Point3f>> clusters;
  for (const auto& band : f.bands) {
    Dbscan dbscan(config, band.size());
    std::vector<std::int32_t> labels(band.size());
    std::vector<std::uint32_t> sizes(band.size());
    Result<DbscanStats> r = dbscan.cluster(band, labels, sizes);
    if (!r.ok()) continue;
    std::vector<std::vector<Point3f>> by_label(r.value().clusters);
    for (std::size_t i = 0; i < band.size(); ++i) {
      if (labels[i] >= 0) by_label[static_cast<std::size_t>(labels[i])].push_back(band[i]);
    }
    for (auto& c : by_label) {
      if (c.size() >= static_cast<std::size_t>(config.min_cluster_points)) {
        clusters.push_back(std::move(c));
      }
    }
  }
  BandCylinderFitter fitter(config, PayloadSegmenter::kMaxSlicePoints);
  const std::unique_ptr<CircleFitter> circle =
      make_circle_fitter(CircleFitterKind::kRht, RhtConfig{}, PayloadSegmenter::kMaxSlicePoints);
  std::uint64_t ok = 0;
  for (auto _ : state) {
    ok = 0;
    for (const auto& c : clusters) {
      circle->reseed(RhtConfig{}.seed);
      ok += fitter.fit(c, *circle).ok() ? 1 : 0;
    }
  }
  state.counters["clusters"] = static_cast<double>(clusters.size());
  state.counters["cylinders"] = static_cast<double>(ok);
}
BENCHMARK(BM_StageCylinderFits)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StageAssignment(benchmark::State& state) {
  const Fixture& f = fixture();
  PayloadSegmenter seg;
  if (!seg.configure(MethodConfig{}, f.payload.points_sensor.size()).ok() ||
      !seg.process(f.payload.points_sensor, f.payload.map_from_sensor).ok()) {
    state.SkipWithError("segmentation failed");
  }
  const std::vector<BandCylinder> axes(seg.axes().begin(), seg.axes().end());
  std::vector<std::int32_t> labels(f.normalised.size());
  // Arg 1: with the AxisIndex (rings of cells around each point), as process() runs it; 0:
  // every point visits every axis.
  AxisIndex index;
  index.configure();
  float z_low = 0.0f, z_high = 0.0f;
  for (const Point3f& p : f.normalised) {
    z_low = std::min(z_low, p.z_m);
    z_high = std::max(z_high, p.z_m);
  }
  const bool indexed = state.range(0) == 1 && index.build(axes, z_low, z_high);
  for (auto _ : state) {
    AssignmentStats s = assign_to_axes(f.normalised, axes, 5.0, labels, indexed ? &index : nullptr);
    benchmark::DoNotOptimize(s);
  }
  state.counters["points"] = static_cast<double>(f.normalised.size());
  state.counters["axes"] = static_cast<double>(axes.size());
  state.counters["indexed"] = indexed ? 1.0 : 0.0;
}
BENCHMARK(BM_StageAssignment)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace sylva
