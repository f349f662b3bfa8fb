// PayloadSegmenter on a synthetic payload with truth (every stem once, axis at 1.3 m, radius,
// bushes, point assignment), determinism, zero allocations in process(), and the degenerate
// payloads: empty, all ground, NaNs, an early CSF stop, capacity and configuration errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "core/geometry/pose_math.hpp"
#include "core/segmentation/payload_segmenter.hpp"
#include "core/terrain/csf.hpp"
#include "tests/segmentation/synthetic_payload.hpp"
#include "tests/unit/reversed_task_runner.hpp"

namespace sylva {
namespace {

using synth::SyntheticPayload;
using synth::SyntheticSceneOptions;

const SyntheticPayload& scene() {
  static const SyntheticPayload payload = [] {
    SyntheticSceneOptions o;
    std::printf("synthetic payload seed %llu\n", static_cast<unsigned long long>(o.seed));
    return synth::make_synthetic_payload(o);
  }();
  return payload;
}

double distance(const Point3f& a, const Point3f& b) {
  return std::sqrt(std::pow(static_cast<double>(a.x_m) - b.x_m, 2) +
                   std::pow(static_cast<double>(a.y_m) - b.y_m, 2) +
                   std::pow(static_cast<double>(a.z_m) - b.z_m, 2));
}

struct Evaluation {
  std::vector<int> matches_per_stem;
  std::vector<int> stem_of_cluster;  // -1: false positive
  int false_positives = 0;
  int bush_false_positives = 0;
};

/// A cluster matches the stem whose truth axis point is nearest, if within 0.3 m.
Evaluation evaluate(const SyntheticPayload& p, const PayloadSegmenter& seg) {
  Evaluation e;
  e.matches_per_stem.assign(p.stems.size(), 0);
  for (const SegmentedCluster& c : seg.clusters()) {
    int best = -1;
    double best_d = 0.3;
    for (std::size_t s = 0; s < p.stems.size(); ++s) {
      const double d = distance(c.axis_point_sensor, p.stems[s].dbh_point_sensor);
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(s);
      }
    }
    e.stem_of_cluster.push_back(best);
    if (best >= 0) {
      ++e.matches_per_stem[static_cast<std::size_t>(best)];
      continue;
    }
    ++e.false_positives;
    // Is it a bush? Its points are mostly bush points.
    std::size_t bush = 0;
    const auto idx = seg.cluster_point_indices().subspan(c.first_point, c.point_count);
    for (const std::uint32_t i : idx) bush += p.truth[i] == synth::kTruthBush ? 1 : 0;
    e.bush_false_positives += 2 * bush > idx.size() ? 1 : 0;
  }
  return e;
}

Eigen::Vector3f to_vec(const Point3f& p) { return {p.x_m, p.y_m, p.z_m}; }

/// R_G^T R_S: sensor frame -> gravity-aligned frame.
Eigen::Matrix3f gravity_from_sensor(const Pose& map_from_sensor) {
  const Eigen::Matrix3d r = to_isometry(gravity_aligned(map_from_sensor)).rotation().transpose() *
                            to_isometry(map_from_sensor).rotation();
  return r.cast<float>();
}

MethodConfig default_config() { return MethodConfig{}; }

TEST(PayloadSegmenter, FindsEveryStemOnceWithAxisRadiusAndPoints) {
  const SyntheticPayload& p = scene();
  PayloadSegmenter seg;
  ASSERT_TRUE(seg.configure(default_config(), p.points_sensor.size()).ok());
  Result<SegmentationStats> r = seg.process(p.points_sensor, p.map_from_sensor);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const SegmentationStats& st = r.value();
  std::printf(
      "points %llu ground %llu no_terrain %llu bands %llu/%llu/%llu clusters %llu/%llu/%llu "
      "candidates %llu rejected %llu (fitness %llu) kept %llu assigned %llu unassigned %llu "
      "csf iterations %u\n",
      static_cast<unsigned long long>(st.points), static_cast<unsigned long long>(st.ground_points),
      static_cast<unsigned long long>(st.no_terrain_points),
      static_cast<unsigned long long>(st.band_points[0]),
      static_cast<unsigned long long>(st.band_points[1]),
      static_cast<unsigned long long>(st.band_points[2]),
      static_cast<unsigned long long>(st.band_clusters[0]),
      static_cast<unsigned long long>(st.band_clusters[1]),
      static_cast<unsigned long long>(st.band_clusters[2]),
      static_cast<unsigned long long>(st.candidates),
      static_cast<unsigned long long>(st.rejected_candidates),
      static_cast<unsigned long long>(st.rejected_by_fitness),
      static_cast<unsigned long long>(st.kept_axes),
      static_cast<unsigned long long>(st.assigned_points),
      static_cast<unsigned long long>(st.unassigned_points), st.csf_iterations);
  EXPECT_EQ(st.points, p.points_sensor.size());
  EXPECT_EQ(st.non_finite_points, 0u);
  EXPECT_EQ(st.kept_axes, seg.clusters().size());
  EXPECT_FALSE(st.csf_stopped_early);

  const Evaluation e = evaluate(p, seg);
  for (std::size_t c = 0; c < seg.clusters().size(); ++c) {
    const SegmentedCluster& cl = seg.clusters()[c];
    std::printf("cluster %zu: stem %d points %u radius %.3f fitness %.2f\n", c,
                e.stem_of_cluster[c], cl.point_count, static_cast<double>(cl.radius_m),
                static_cast<double>(cl.fitness));
  }
  std::printf("false positives %d (bushes %d) of %zu clusters\n", e.false_positives,
              e.bush_false_positives, seg.clusters().size());
  // With the paper's min_fitness (1.5) filled bushes pass (Eq. 1 is about 5.8 for a filled disc);
  // every false positive must be a bush, and the test below measures a better threshold.
  EXPECT_EQ(e.false_positives, e.bush_false_positives);
  EXPECT_LE(e.bush_false_positives, static_cast<int>(p.bush_centres_world.size()));
  for (std::size_t s = 0; s < p.stems.size(); ++s) {
    EXPECT_EQ(e.matches_per_stem[s], 1)
        << "stem " << s << " radius " << p.stems[s].radius_m << " lean " << p.stems[s].lean_deg;
  }

  // Per matched cluster: axis point, radius, and the stem's own points assigned to it.
  std::vector<std::size_t> stem_points(p.stems.size(), 0), stem_points_right(p.stems.size(), 0);
  for (std::size_t i = 0; i < p.truth.size(); ++i) {
    // Points within CSF's class threshold (0.5 m) of the ground are ground by design.
    if (p.truth[i] >= 0 && p.height_above_m[i] > 0.6f) {
      ++stem_points[static_cast<std::size_t>(p.truth[i])];
    }
  }
  const Eigen::Matrix3f r_gs = gravity_from_sensor(p.map_from_sensor);
  double worst_horizontal = 0.0, worst_vertical = 0.0, worst_radius = 0.0;
  for (std::size_t c = 0; c < seg.clusters().size(); ++c) {
    const int s = e.stem_of_cluster[c];
    if (s < 0) continue;
    const SegmentedCluster& cl = seg.clusters()[c];
    const synth::SyntheticStem& stem = p.stems[static_cast<std::size_t>(s)];
    // Compare in G (z up): horizontally against the truth; vertically the axis point must be
    // dbh_height_m above the local terrain (the cloth's own error is LocalTerrain's subject).
    const Eigen::Vector3f a = r_gs * to_vec(cl.axis_point_sensor);
    const Eigen::Vector3f truth = r_gs * to_vec(stem.dbh_point_sensor);
    const double horizontal_error =
        std::hypot(static_cast<double>(a.x() - truth.x()), static_cast<double>(a.y() - truth.y()));
    const double vertical_error = static_cast<double>(a.z() - truth.z());
    const double above_terrain =
        static_cast<double>(a.z()) - seg.local_terrain().height_at(a.x(), a.y()).value_or(1e9);
    const double radius_error = static_cast<double>(cl.radius_m) - stem.radius_m;
    std::printf(
        "stem %d: radius %.3f lean %.1f deg: axis error horizontal %.4f m vertical %+.4f m "
        "(above terrain %.4f m) radius error %+.4f m fitness %.1f\n",
        s, stem.radius_m, stem.lean_deg, horizontal_error, vertical_error, above_terrain,
        radius_error, static_cast<double>(cl.fitness));
    worst_horizontal = std::max(worst_horizontal, horizontal_error);
    worst_vertical = std::max(worst_vertical, std::abs(vertical_error));
    worst_radius = std::max(worst_radius, std::abs(radius_error));
    EXPECT_LT(horizontal_error, 0.03) << "stem " << s;
    EXPECT_NEAR(above_terrain, 1.3, 1e-3) << "stem " << s;
    EXPECT_LT(std::abs(vertical_error), 0.06) << "stem " << s;
    EXPECT_LT(std::abs(radius_error), 0.01) << "stem " << s;
    const auto idx = seg.cluster_point_indices().subspan(cl.first_point, cl.point_count);
    for (std::size_t j = 0; j < idx.size(); ++j) {
      const std::uint32_t i = idx[j];
      // cluster_points() are the input points themselves (sensor frame).
      ASSERT_EQ(seg.cluster_points()[cl.first_point + j].x_m, p.points_sensor[i].x_m);
      if (p.truth[i] == s && p.height_above_m[i] > 0.6f) {
        ++stem_points_right[static_cast<std::size_t>(s)];
      }
    }
  }
  std::printf("worst axis error: horizontal %.4f m, vertical %.4f m; worst radius error %.4f m\n",
              worst_horizontal, worst_vertical, worst_radius);
  for (std::size_t s = 0; s < p.stems.size(); ++s) {
    const double share = static_cast<double>(stem_points_right[s]) /
                         static_cast<double>(std::max<std::size_t>(1, stem_points[s]));
    std::printf("stem %zu: %zu of %zu points above 0.6 m assigned to it (%.2f %%)\n", s,
                stem_points_right[s], stem_points[s], 100.0 * share);
    EXPECT_GE(share, 0.95) << "stem " << s;
  }
}

// The fitness of stems and of bush false positives over several scenes (seeds, stem noise 1 and
// 2 cm), for Eq. 1 at the paper's threshold and at 10, and for the published surface share: the
// figures behind the min_fitness discussion in docs/SEGMENTATION.md. Asserted: at the defaults
// every stem is found once and every false positive is a bush.
TEST(PayloadSegmenter, FitnessOfStemsAndBushes) {
  struct Variant {
    const char* name;
    FitnessScore score;
    double min_fitness;
    double min_stem = std::numeric_limits<double>::infinity(), max_bush = 0.0;
    int missed = 0, bushes_passed = 0;
  };
  Variant variants[] = {{"Eq. 1 > 1.5", FitnessScore::kPaperEq1, 1.5},
                        {"Eq. 1 > 10", FitnessScore::kPaperEq1, 10.0},
                        {"surface share >= 0.25", FitnessScore::kPublishedSurfaceShare, 1.5}};
  int stems = 0, bushes = 0;
  for (const std::uint64_t seed : {11u, 12u, 13u, 14u}) {
    SyntheticSceneOptions o;
    o.seed = seed;
    o.half_extent_m = 7.0;
    o.stems = 8;
    o.bushes = 6;
    o.stem_noise_m = seed % 2 == 0 ? 0.02 : 0.01;
    const SyntheticPayload p = synth::make_synthetic_payload(o);
    stems += static_cast<int>(p.stems.size());
    bushes += o.bushes;
    for (Variant& v : variants) {
      MethodConfig config = default_config();
      config.segmentation.fitness = v.score;
      config.segmentation.min_fitness = v.min_fitness;
      PayloadSegmenter seg;
      ASSERT_TRUE(seg.configure(config, p.points_sensor.size()).ok());
      ASSERT_TRUE(seg.process(p.points_sensor, p.map_from_sensor).ok());
      const Evaluation e = evaluate(p, seg);
      for (std::size_t c = 0; c < seg.clusters().size(); ++c) {
        const auto f = static_cast<double>(seg.clusters()[c].fitness);
        if (e.stem_of_cluster[c] >= 0) v.min_stem = std::min(v.min_stem, f);
        if (e.stem_of_cluster[c] < 0) v.max_bush = std::max(v.max_bush, f);
      }
      for (std::size_t s = 0; s < p.stems.size(); ++s) v.missed += e.matches_per_stem[s] == 0;
      v.bushes_passed += e.bush_false_positives;
      EXPECT_EQ(e.false_positives, e.bush_false_positives) << "seed " << seed << " " << v.name;
      if (v.score == FitnessScore::kPaperEq1 && v.min_fitness == 1.5) {
        for (std::size_t s = 0; s < p.stems.size(); ++s) {
          EXPECT_EQ(e.matches_per_stem[s], 1) << "seed " << seed << " stem " << s;
        }
      }
    }
  }
  for (const Variant& v : variants) {
    std::printf(
        "%-22s over %d stems / %d bushes (seeds 11-14): stems missed %d, lowest stem %.2f; "
        "bushes passed %d, highest %.2f\n",
        v.name, stems, bushes, v.missed, v.min_stem, v.bushes_passed, v.max_bush);
  }
}

// A crowded plot: stems and bushes only 1.3 m apart (NMS suppresses within 1 m), so bushes stand
// next to stems and stems next to stems. Every stem is still found once, within tolerance, and
// keeps 95 % of its points above 0.6 m.
TEST(PayloadSegmenter, CrowdedPlot) {
  SyntheticSceneOptions o;
  o.seed = 31;
  o.half_extent_m = 6.0;
  o.stems = 14;
  o.bushes = 8;
  o.min_separation_m = 1.3;
  std::printf("crowded plot seed %llu\n", static_cast<unsigned long long>(o.seed));
  const SyntheticPayload p = synth::make_synthetic_payload(o);
  PayloadSegmenter seg;
  ASSERT_TRUE(seg.configure(default_config(), p.points_sensor.size()).ok());
  ASSERT_TRUE(seg.process(p.points_sensor, p.map_from_sensor).ok());
  const Evaluation e = evaluate(p, seg);
  std::printf("crowded: %zu clusters, %d false positives (%d bushes)\n", seg.clusters().size(),
              e.false_positives, e.bush_false_positives);
  EXPECT_EQ(e.false_positives, e.bush_false_positives);
  const Eigen::Matrix3f r_gs = gravity_from_sensor(p.map_from_sensor);
  std::vector<std::size_t> total(p.stems.size(), 0), right(p.stems.size(), 0);
  for (std::size_t i = 0; i < p.truth.size(); ++i) {
    if (p.truth[i] >= 0 && p.height_above_m[i] > 0.6f)
      ++total[static_cast<std::size_t>(p.truth[i])];
  }
  for (std::size_t c = 0; c < seg.clusters().size(); ++c) {
    const int s = e.stem_of_cluster[c];
    if (s < 0) continue;
    const SegmentedCluster& cl = seg.clusters()[c];
    const synth::SyntheticStem& stem = p.stems[static_cast<std::size_t>(s)];
    const Eigen::Vector3f a = r_gs * to_vec(cl.axis_point_sensor);
    const Eigen::Vector3f t = r_gs * to_vec(stem.dbh_point_sensor);
    EXPECT_LT(std::hypot(a.x() - t.x(), a.y() - t.y()), 0.03f) << "stem " << s;
    EXPECT_LT(std::abs(static_cast<double>(cl.radius_m) - stem.radius_m), 0.01) << "stem " << s;
    for (const std::uint32_t i :
         seg.cluster_point_indices().subspan(cl.first_point, cl.point_count)) {
      if (p.truth[i] == s && p.height_above_m[i] > 0.6f) ++right[static_cast<std::size_t>(s)];
    }
  }
  for (std::size_t s = 0; s < p.stems.size(); ++s) {
    EXPECT_EQ(e.matches_per_stem[s], 1) << "stem " << s << " radius " << p.stems[s].radius_m;
    const double share =
        static_cast<double>(right[s]) / static_cast<double>(std::max<std::size_t>(1, total[s]));
    std::printf("crowded stem %zu: radius %.3f, %.2f %% of its points\n", s, p.stems[s].radius_m,
                100.0 * share);
    EXPECT_GE(share, 0.95) << "stem " << s;
  }
}

// Band support (segmentation.min_supporting_bands): bushes reach only the lowest band, so the
// default (2) drops them while the paper's rule (1) lets filled bushes through; no stem is lost.
TEST(PayloadSegmenter, BandSupportDropsBushesAndKeepsEveryStem) {
  SyntheticSceneOptions o;
  o.seed = 31;
  o.half_extent_m = 6.0;
  o.stems = 14;
  o.bushes = 8;
  o.min_separation_m = 1.3;
  std::printf("band support plot seed %llu\n", static_cast<unsigned long long>(o.seed));
  const SyntheticPayload p = synth::make_synthetic_payload(o);
  int fp_by_bands[2] = {0, 0};
  for (const int bands : {1, 2}) {
    MethodConfig config = default_config();
    config.segmentation.min_supporting_bands = bands;
    PayloadSegmenter seg;
    ASSERT_TRUE(seg.configure(config, p.points_sensor.size()).ok());
    Result<SegmentationStats> r = seg.process(p.points_sensor, p.map_from_sensor);
    ASSERT_TRUE(r.ok()) << r.error().message;
    const Evaluation e = evaluate(p, seg);
    std::printf("bands %d: %zu clusters, %d false positives (%d bushes), %llu unsupported\n", bands,
                seg.clusters().size(), e.false_positives, e.bush_false_positives,
                static_cast<unsigned long long>(r.value().unsupported_candidates));
    fp_by_bands[bands - 1] = e.false_positives;
    if (bands == 1) {
      EXPECT_EQ(r.value().unsupported_candidates, 0u);
    }
    for (std::size_t s = 0; s < p.stems.size(); ++s) {
      EXPECT_EQ(e.matches_per_stem[s], 1) << "bands " << bands << " stem " << s;
    }
  }
  EXPECT_EQ(fp_by_bands[1], 0);
  EXPECT_GT(fp_by_bands[0], 0) << "the scene no longer exercises the rule: bushes fail anyway";
}

TEST(PayloadSegmenter, DeterministicAndAllocationFree) {
  const SyntheticPayload& p = scene();
  PayloadSegmenter seg;
  ASSERT_TRUE(seg.configure(default_config(), p.points_sensor.size()).ok());
  ASSERT_TRUE(seg.process(p.points_sensor, p.map_from_sensor).ok());
  const std::vector<SegmentedCluster> first(seg.clusters().begin(), seg.clusters().end());
  const std::vector<std::uint32_t> first_idx(seg.cluster_point_indices().begin(),
                                             seg.cluster_point_indices().end());
  bool ok = false;
  const std::function<bool()> never = [] { return false; };
  const std::uint64_t allocations = alloc_guard::count_allocations(
      [&] { ok = seg.process(p.points_sensor, p.map_from_sensor, never).ok(); });
  EXPECT_TRUE(ok);
  EXPECT_EQ(allocations, 0u);
  ASSERT_EQ(seg.clusters().size(), first.size());
  for (std::size_t c = 0; c < first.size(); ++c) {
    EXPECT_EQ(seg.clusters()[c].first_point, first[c].first_point);
    EXPECT_EQ(seg.clusters()[c].point_count, first[c].point_count);
    EXPECT_EQ(seg.clusters()[c].axis_point_sensor.x_m, first[c].axis_point_sensor.x_m);
    EXPECT_EQ(seg.clusters()[c].radius_m, first[c].radius_m);
  }
  EXPECT_TRUE(std::equal(first_idx.begin(), first_idx.end(), seg.cluster_point_indices().begin(),
                         seg.cluster_point_indices().end()));
  // A second segmenter gives the same result.
  PayloadSegmenter other;
  ASSERT_TRUE(other.configure(default_config(), p.points_sensor.size()).ok());
  ASSERT_TRUE(other.process(p.points_sensor, p.map_from_sensor).ok());
  ASSERT_EQ(other.clusters().size(), first.size());
  for (std::size_t c = 0; c < first.size(); ++c) {
    EXPECT_EQ(other.clusters()[c].axis_point_sensor.y_m, first[c].axis_point_sensor.y_m);
  }
}

/// A band larger than segmentation.max_band_points is thinned evenly (every stride-th point),
/// the points left out are counted exactly, nothing allocates, and the stems are still found.
TEST(PayloadSegmenter, ABandOverItsCapacityIsThinnedEvenlyAndCounted) {
  const SyntheticPayload& p = scene();
  PayloadSegmenter full;
  ASSERT_TRUE(full.configure(default_config(), p.points_sensor.size()).ok());
  Result<SegmentationStats> whole = full.process(p.points_sensor, p.map_from_sensor);
  ASSERT_TRUE(whole.ok());
  EXPECT_EQ(whole.value().thinned_band_points, 0u);
  const Evaluation reference = evaluate(p, full);

  // A capacity a little above half the largest band: that band (and any other above it) keeps
  // every second point.
  std::uint64_t largest = 0;
  for (const std::uint64_t k : whole.value().band_points) largest = std::max(largest, k);
  ASSERT_GT(largest, 4000u);
  MethodConfig config = default_config();
  config.segmentation.max_band_points = static_cast<std::uint32_t>(largest / 2 + 10);
  std::uint64_t expected_thinned = 0;
  for (const std::uint64_t k : whole.value().band_points) {
    if (k <= config.segmentation.max_band_points) continue;
    const std::uint64_t stride =
        (k + config.segmentation.max_band_points - 1) / config.segmentation.max_band_points;
    expected_thinned += k - (k + stride - 1) / stride;
  }
  ASSERT_GT(expected_thinned, 0u);
  PayloadSegmenter thinned;
  ASSERT_TRUE(thinned.configure(config, p.points_sensor.size()).ok());
  Result<SegmentationStats> r{SegmentationStats{}};
  const std::uint64_t allocations = alloc_guard::count_allocations(
      [&] { r = thinned.process(p.points_sensor, p.map_from_sensor); });
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(r.value().thinned_band_points, expected_thinned);
  for (int b = 0; b < 3; ++b) EXPECT_EQ(r.value().band_points[b], whole.value().band_points[b]);
  // Half the density of a 0.1 m DBSCAN neighbourhood still holds every stem the full bands found.
  const Evaluation e = evaluate(p, thinned);
  for (std::size_t s = 0; s < p.stems.size(); ++s) {
    if (reference.matches_per_stem[s] == 1) {
      EXPECT_EQ(e.matches_per_stem[s], 1) << "stem " << s;
    }
  }
}

using ReversedRunner = test_support::ReversedTaskRunner;

void expect_same_segmentation(const PayloadSegmenter& a, const PayloadSegmenter& b) {
  ASSERT_EQ(a.clusters().size(), b.clusters().size());
  for (std::size_t c = 0; c < a.clusters().size(); ++c) {
    const SegmentedCluster& x = a.clusters()[c];
    const SegmentedCluster& y = b.clusters()[c];
    EXPECT_EQ(x.first_point, y.first_point);
    EXPECT_EQ(x.point_count, y.point_count);
    EXPECT_EQ(x.axis_point_sensor.x_m, y.axis_point_sensor.x_m);
    EXPECT_EQ(x.axis_point_sensor.y_m, y.axis_point_sensor.y_m);
    EXPECT_EQ(x.axis_point_sensor.z_m, y.axis_point_sensor.z_m);
    EXPECT_EQ(x.radius_m, y.radius_m);
    EXPECT_EQ(x.fitness, y.fitness);
  }
  EXPECT_TRUE(std::equal(a.cluster_point_indices().begin(), a.cluster_point_indices().end(),
                         b.cluster_point_indices().begin(), b.cluster_point_indices().end()));
}

TEST(PayloadSegmenter, ABandPointStrideClustersEveryNthPointAndKeepsEveryStem) {
  const SyntheticPayload& p = scene();
  PayloadSegmenter full;
  ASSERT_TRUE(full.configure(default_config(), p.points_sensor.size()).ok());
  Result<SegmentationStats> whole = full.process(p.points_sensor, p.map_from_sensor);
  ASSERT_TRUE(whole.ok());
  const Evaluation reference = evaluate(p, full);
  MethodConfig config = default_config();
  config.segmentation.band_point_stride = 2;
  PayloadSegmenter strided;
  ASSERT_TRUE(strided.configure(config, p.points_sensor.size()).ok());
  Result<SegmentationStats> r{SegmentationStats{}};
  const std::uint64_t allocations = alloc_guard::count_allocations(
      [&] { r = strided.process(p.points_sensor, p.map_from_sensor); });
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(allocations, 0u);
  // The stride is by design: no band point counts as thinned, and the bands are the same.
  EXPECT_EQ(r.value().thinned_band_points, 0u);
  for (int b = 0; b < 3; ++b) EXPECT_EQ(r.value().band_points[b], whole.value().band_points[b]);
  // Every stem the full bands found is found once, with (nearly) every point assigned as before:
  // the assignment and the clusters keep every point.
  const Evaluation e = evaluate(p, strided);
  for (std::size_t s = 0; s < p.stems.size(); ++s) {
    if (reference.matches_per_stem[s] == 1) {
      EXPECT_EQ(e.matches_per_stem[s], 1) << "stem " << s;
    }
  }
  EXPECT_GT(static_cast<double>(strided.cluster_points().size()),
            0.95 * static_cast<double>(full.cluster_points().size()));
  config.segmentation.band_point_stride = 0;
  EXPECT_FALSE(strided.configure(config, 10).ok());
}

TEST(PayloadSegmenter, TasksInAnyOrderAndLaneGiveTheSequentialResult) {
  const SyntheticPayload& p = scene();
  PayloadSegmenter sequential;
  ASSERT_TRUE(sequential.configure(default_config(), p.points_sensor.size()).ok());
  auto expected = sequential.process(p.points_sensor, p.map_from_sensor);
  ASSERT_TRUE(expected.ok());
  ASSERT_GT(sequential.clusters().size(), 5u);
  PayloadSegmenter lanes;
  ASSERT_TRUE(lanes.configure(default_config(), p.points_sensor.size(), 3).ok());
  ReversedRunner runner;
  std::uint64_t allocations = 0;
  Result<SegmentationStats> got = fail(ErrorCode::kInternal, "not run");
  allocations = alloc_guard::count_allocations(
      [&] { got = lanes.process(p.points_sensor, p.map_from_sensor, {}, &runner); });
  ASSERT_TRUE(got.ok());
  EXPECT_GT(runner.tasks, 12u);  // the fits of three bands and the assignment's chunks
  EXPECT_EQ(allocations, 0u);
  expect_same_segmentation(lanes, sequential);
  EXPECT_EQ(got->candidates, expected->candidates);
  EXPECT_EQ(got->rejected_candidates, expected->rejected_candidates);
  EXPECT_EQ(got->truncated_slices, expected->truncated_slices);
  EXPECT_EQ(got->assigned_points, expected->assigned_points);
  EXPECT_EQ(got->unassigned_points, expected->unassigned_points);
  // A runner with more lanes than configured is not used (the tasks run in order instead).
  PayloadSegmenter one_lane;
  ASSERT_TRUE(one_lane.configure(default_config(), p.points_sensor.size(), 1).ok());
  ReversedRunner unused;
  ASSERT_TRUE(one_lane.process(p.points_sensor, p.map_from_sensor, {}, &unused).ok());
  EXPECT_EQ(unused.tasks, 0u);
  expect_same_segmentation(one_lane, sequential);
  EXPECT_FALSE(one_lane.configure(default_config(), 10, 0).ok());
}

TEST(PayloadSegmenter, BufferBytesCountEveryLanesSliceBuffer) {
  // Each lane beyond the first has its own slice buffer for the axis-point fits (besides its
  // CSF buffers, counted by Csf itself), sized for min(max_points, kMaxSlicePoints) points.
  const std::size_t max_points = 2 * PayloadSegmenter::kMaxSlicePoints;
  const double max_extent_m = 5.0;
  PayloadSegmenter one, three;
  ASSERT_TRUE(one.configure(default_config(), max_points, 1, max_extent_m).ok());
  ASSERT_TRUE(three.configure(default_config(), max_points, 3, max_extent_m).ok());
  Csf csf_one, csf_three;
  const std::uint32_t cells = static_cast<std::uint32_t>(one.max_cloth_nodes());
  ASSERT_TRUE(csf_one.configure(max_points, default_config().terrain, cells, 1).ok());
  ASSERT_TRUE(csf_three.configure(max_points, default_config().terrain, cells, 3).ok());
  const std::uint64_t lane_slices = 2 * PayloadSegmenter::kMaxSlicePoints * sizeof(Point2f);
  EXPECT_GE(three.buffer_bytes() - one.buffer_bytes(),
            csf_three.buffer_bytes() - csf_one.buffer_bytes() + lane_slices);
}

TEST(PayloadSegmenter, LocalTerrainIsTheClothInTheGravityAlignedFrame) {
  const SyntheticPayload& p = scene();
  PayloadSegmenter seg;
  EXPECT_TRUE(seg.local_terrain().empty());
  ASSERT_TRUE(seg.configure(default_config(), p.points_sensor.size()).ok());
  ASSERT_TRUE(seg.process(p.points_sensor, p.map_from_sensor).ok());
  const TerrainGrid& t = seg.local_terrain();
  ASSERT_FALSE(t.empty());
  // G: origin at the sensor, z up, yaw kept. The ground plane in G: rotate world xy by -yaw.
  const SyntheticSceneOptions o;
  const double yaw = o.yaw_deg * std::numbers::pi / 180.0;
  double worst = 0.0;
  for (double gx = -5.0; gx <= 5.0; gx += 1.0) {
    for (double gy = -5.0; gy <= 5.0; gy += 1.0) {
      const double wx = std::cos(yaw) * gx - std::sin(yaw) * gy;
      const double wy = std::sin(yaw) * gx + std::cos(yaw) * gy;
      const double truth = synth::ground_z(o, wx, wy) - o.sensor_height_m;
      const std::optional<double> h = t.height_at(gx, gy);
      ASSERT_TRUE(h.has_value());
      worst = std::max(worst, std::abs(*h - truth));
    }
  }
  std::printf("local terrain: worst error %.4f m over a 10 m x 10 m grid\n", worst);
  EXPECT_LT(worst, 0.05);
}

TEST(PayloadSegmenter, EmptyPayload) {
  PayloadSegmenter seg;
  ASSERT_TRUE(seg.configure(default_config(), 1000).ok());
  Result<SegmentationStats> r = seg.process({}, Pose{});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r.value().points, 0u);
  EXPECT_EQ(r.value().kept_axes, 0u);
  EXPECT_TRUE(seg.clusters().empty());
  EXPECT_TRUE(seg.cluster_points().empty());
  EXPECT_TRUE(seg.local_terrain().empty());
}

TEST(PayloadSegmenter, AllGroundPayload) {
  std::mt19937 rng(3);
  std::printf("seed 3\n");
  std::normal_distribution<float> noise(0.0f, 0.01f);
  std::vector<Point3f> cloud;
  for (int iy = 0; iy < 200; ++iy) {
    for (int ix = 0; ix < 200; ++ix) {
      cloud.push_back({-5.0f + 0.05f * static_cast<float>(ix),
                       -5.0f + 0.05f * static_cast<float>(iy), -1.8f + noise(rng)});
    }
  }
  PayloadSegmenter seg;
  ASSERT_TRUE(seg.configure(default_config(), cloud.size()).ok());
  Result<SegmentationStats> r = seg.process(cloud, Pose{});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r.value().ground_points, cloud.size());
  EXPECT_EQ(r.value().band_points[0] + r.value().band_points[1] + r.value().band_points[2], 0u);
  EXPECT_EQ(r.value().candidates, 0u);
  EXPECT_TRUE(seg.clusters().empty());
  EXPECT_FALSE(seg.local_terrain().empty());
}

TEST(PayloadSegmenter, NanPayloadsAreCountedNotFatal) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  PayloadSegmenter seg;
  ASSERT_TRUE(seg.configure(default_config(), 100).ok());
  const std::vector<Point3f> all_nan(100, Point3f{nan, 0.0f, nan});
  Result<SegmentationStats> r = seg.process(all_nan, Pose{});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r.value().non_finite_points, 100u);
  EXPECT_TRUE(seg.clusters().empty());

  // NaNs mixed into the synthetic payload: counted, and the stems are still all found.
  const SyntheticPayload& p = scene();
  std::vector<Point3f> mixed = p.points_sensor;
  for (std::size_t i = 0; i < mixed.size(); i += 97) mixed[i].y_m = nan;
  const std::size_t expected_nan = (mixed.size() + 96) / 97;
  ASSERT_TRUE(seg.configure(default_config(), mixed.size()).ok());
  r = seg.process(mixed, p.map_from_sensor);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r.value().non_finite_points, expected_nan);
  const Evaluation e = evaluate(p, seg);
  for (std::size_t s = 0; s < p.stems.size(); ++s) EXPECT_EQ(e.matches_per_stem[s], 1);
  for (const Point3f& q : seg.cluster_points()) {
    EXPECT_TRUE(std::isfinite(q.x_m) && std::isfinite(q.y_m) && std::isfinite(q.z_m));
  }
}

TEST(PayloadSegmenter, ShouldStopEndsCsfEarly) {
  // A steep ramp (5 m over 10 m): the cloth needs many iterations to settle, so the first poll
  // (after Csf::kStopPollIterations) comes before convergence.
  std::vector<Point3f> cloud;
  for (int iy = 0; iy < 200; ++iy) {
    for (int ix = 0; ix < 200; ++ix) {
      const float x = -5.0f + 0.05f * static_cast<float>(ix);
      cloud.push_back({x, -5.0f + 0.05f * static_cast<float>(iy), -1.8f + 0.5f * x});
    }
  }
  PayloadSegmenter seg;
  ASSERT_TRUE(seg.configure(default_config(), cloud.size()).ok());
  Result<SegmentationStats> full = seg.process(cloud, Pose{});
  ASSERT_TRUE(full.ok()) << full.error().message;
  std::printf("ramp: %u CSF iterations without a stop\n", full.value().csf_iterations);
  ASSERT_GT(full.value().csf_iterations, static_cast<std::uint32_t>(Csf::kStopPollIterations));
  EXPECT_FALSE(full.value().csf_stopped_early);
  int polls = 0;
  Result<SegmentationStats> r = seg.process(cloud, Pose{}, [&] {
    ++polls;
    return true;
  });
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(polls, 1);
  EXPECT_TRUE(r.value().csf_stopped_early);
  EXPECT_EQ(r.value().csf_iterations, static_cast<std::uint32_t>(Csf::kStopPollIterations));
  EXPECT_EQ(r.value().points, cloud.size());
}

TEST(PayloadSegmenter, CapacityAndConfigurationErrors) {
  PayloadSegmenter seg;
  const std::vector<Point3f> cloud(11, Point3f{});
  Result<SegmentationStats> before = seg.process(cloud, Pose{});
  ASSERT_FALSE(before.ok());
  EXPECT_EQ(before.error().code, ErrorCode::kInvalidArgument);
  ASSERT_TRUE(seg.configure(default_config(), 10).ok());
  Result<SegmentationStats> r = seg.process(cloud, Pose{});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kCapacity);

  MethodConfig bad = default_config();
  bad.segmentation.band_high_m[1] = bad.segmentation.band_low_m[1];
  Status s = seg.configure(bad, 10);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("segmentation.band_low_m/band_high_m[1]"), std::string::npos)
      << s.error().message;
  bad = default_config();
  bad.segmentation.min_cluster_points = 0;
  EXPECT_FALSE(seg.configure(bad, 10).ok());
  bad = default_config();
  bad.segmentation.max_band_points = 0;
  s = seg.configure(bad, 10);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("segmentation.max_band_points"), std::string::npos);
}

}  // namespace
}  // namespace sylva
