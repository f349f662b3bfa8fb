// Band cylinders and both fitness scores on synthetic clusters: a clean stem, a stem in a bush,
// a stem with branches, a random blob; the tilt and radius checks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "core/algo/circle_common.hpp"
#include "core/base/alloc_guard.hpp"
#include "core/segmentation/band_cylinder.hpp"

namespace sylva {
namespace {

constexpr std::uint64_t kSeed = 1234;
constexpr double kR = 0.15;

/// Stem of radius 0.15 m at (2, 3) over the band 0.5-1.5 m, 5 mm noise, leaning `lean` m per m.
void add_stem(std::vector<Point3f>& out, std::mt19937_64& rng, int n, double lean = 0.0) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.005);
  for (int i = 0; i < n; ++i) {
    const double z = 0.5 + u(rng), a = 2 * std::numbers::pi * u(rng), r = kR + noise(rng);
    out.push_back({static_cast<float>(2.0 + lean * z + r * std::cos(a)),
                   static_cast<float>(3.0 + r * std::sin(a)), static_cast<float>(z)});
  }
}

struct Clusters {
  std::vector<Point3f> clean, bush, branches, blob;
};

Clusters make_clusters() {
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Clusters c;
  add_stem(c.clean, rng, 1500);
  // Bush: twigs around the stem, denser on one side, never inside the wood.
  add_stem(c.bush, rng, 1500);
  while (c.bush.size() < 1900) {
    const double x = 2.0 + 0.25 + 1.2 * (u(rng) - 0.5), y = 3.0 + 1.2 * (u(rng) - 0.5);
    if (std::hypot(x - 2.0, y - 3.0) < kR) continue;
    c.bush.push_back(
        {static_cast<float>(x), static_cast<float>(y), static_cast<float>(0.5 + u(rng))});
  }
  // Branches: three limbs leaving the stem at 45 degrees upward.
  add_stem(c.branches, rng, 1500);
  for (int b = 0; b < 3; ++b) {
    const double a = 2 * std::numbers::pi * b / 3.0 + 0.3, z0 = 0.6 + 0.25 * b;
    for (int i = 0; i < 150; ++i) {
      const double s = 0.9 * u(rng), d = kR + s;
      if (z0 + s > 1.5) continue;  // leaves the band
      c.branches.push_back({static_cast<float>(2.0 + d * std::cos(a) + 0.02 * (u(rng) - 0.5)),
                            static_cast<float>(3.0 + d * std::sin(a) + 0.02 * (u(rng) - 0.5)),
                            static_cast<float>(z0 + s)});
    }
  }
  // Blob: foliage, uniform in a 0.6 m box.
  for (int i = 0; i < 1500; ++i) {
    c.blob.push_back({static_cast<float>(2.0 + 0.6 * u(rng)),
                      static_cast<float>(3.0 + 0.6 * u(rng)), static_cast<float>(0.5 + u(rng))});
  }
  return c;
}

double score(const std::vector<Point3f>& cluster, FitnessScore s, BandCylinder* out = nullptr) {
  SegmentationConfig config;
  config.fitness = s;
  config.min_fitness = 0.0;  // score every cluster here; thresholds are tested separately
  BandCylinderFitter fitter(config, 5000);
  BullockFitter circles;
  const CylinderFit fit = fitter.fit(cluster, circles);
  if (out != nullptr) *out = fit.cylinder;
  if (fit.reject != CylinderReject::kNone) {
    std::printf("  rejected: reason %d, radius %.3f m, tilt %.1f deg\n",
                static_cast<int>(fit.reject), fit.cylinder.radius_m, fit.cylinder.tilt_deg);
  }
  if (fit.reject != CylinderReject::kNone && fit.reject != CylinderReject::kFitness) return -1.0;
  return fit.fitness;
}

TEST(BandCylinder, CleanStemAxisAndRadius) {
  const Clusters c = make_clusters();
  BandCylinder cylinder;
  ASSERT_GT(score(c.clean, FitnessScore::kPaperEq1, &cylinder), 0.0);
  EXPECT_NEAR(cylinder.radius_m, kR, 0.005);
  EXPECT_NEAR(cylinder.bottom_m.x_m, 2.0, 0.01);
  EXPECT_NEAR(cylinder.top_m.y_m, 3.0, 0.01);
  EXPECT_LT(cylinder.tilt_deg, 2.0);
  EXPECT_NEAR(distance_to_axis_m({2.0f, 3.3f, 1.0f}, cylinder), 0.3, 0.01);
}

TEST(BandCylinder, BothScoresRankTheCleanStemFirst) {
  std::printf("seed %llu\n", static_cast<unsigned long long>(kSeed));
  const Clusters c = make_clusters();
  for (FitnessScore s : {FitnessScore::kPaperEq1, FitnessScore::kPublishedSurfaceShare}) {
    const double clean = score(c.clean, s), bush = score(c.bush, s),
                 branches = score(c.branches, s), blob = score(c.blob, s);
    std::printf("%s: clean %.3f bush %.3f branches %.3f blob %.3f\n",
                s == FitnessScore::kPaperEq1 ? "eq1" : "published", clean, bush, branches, blob);
    // A rejected cylinder (-1) counts as the worst score.
    EXPECT_GT(clean, bush);
    EXPECT_GT(clean, branches);
    EXPECT_GT(clean, blob);
    // Not asserted: cluttered versus blob. With a least-squares circle the clutter pulls the
    // cylinder off the stem and the cluttered clusters score at the blob's level (printed above;
    // docs/STEMS.md); the robust fitters must be checked here once they land.
    SegmentationConfig config;
    config.fitness = s;
    EXPECT_TRUE(fitness_passes(clean, config));
    // Not asserted: whether the blob fails the threshold. A least-squares circle adapts to a
    // uniform blob (r = R / sqrt 2), which then scores 5.76 on Eq. 1 and 0.33 on the published
    // share, above both thresholds (1.5 and 0.25); see docs/STEMS.md.
  }
}

TEST(BandCylinder, Eq1PenalisesPointsInsideAndIgnoresTheFarOutside) {
  // On a fixed axis: a ring, the ring with points inside it, the ring with points far outside.
  std::mt19937_64 rng(kSeed + 1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Point3f> ring;
  add_stem(ring, rng, 1000);
  std::vector<Point3f> filled = ring, far = ring;
  for (int i = 0; i < 200; ++i) {
    const double a = 2 * std::numbers::pi * u(rng), d = 0.4 * kR * std::sqrt(u(rng));
    filled.push_back({static_cast<float>(2.0 + d * std::cos(a)),
                      static_cast<float>(3.0 + d * std::sin(a)), static_cast<float>(0.5 + u(rng))});
    far.push_back({static_cast<float>(2.0 + 3 * kR * std::cos(a)),
                   static_cast<float>(3.0 + 3 * kR * std::sin(a)),
                   static_cast<float>(0.5 + u(rng))});
  }
  const BandCylinder axis{{2.0, 3.0, 0.6}, {2.0, 3.0, 1.4}, kR, 0.0};
  EXPECT_TRUE(std::isinf(fitness_paper_eq1(ring, axis)));
  EXPECT_NEAR(fitness_paper_eq1(filled, axis), 1200.0 / 200.0, 1e-12);
  EXPECT_TRUE(std::isinf(fitness_paper_eq1(far, axis)));
  EXPECT_NEAR(fitness_surface_share(ring, axis), 1.0, 0.01);
  EXPECT_NEAR(fitness_surface_share(filled, axis), 1000.0 / 1200.0, 0.01);
  EXPECT_NEAR(fitness_surface_share(far, axis), 1.0, 0.01);
  EXPECT_EQ(fitness_paper_eq1({}, axis), 0.0);
  EXPECT_EQ(fitness_surface_share({}, axis), 0.0);
}

TEST(BandCylinder, RejectsTiltRadiusAndShortClusters) {
  std::mt19937_64 rng(kSeed + 2);
  std::vector<Point3f> leaning;
  add_stem(leaning, rng, 1500, 0.5);  // 26.6 degrees
  SegmentationConfig config;
  BandCylinderFitter fitter(config, 5000);
  BullockFitter circles;
  const CylinderFit tilt = fitter.fit(leaning, circles);
  EXPECT_EQ(tilt.reject, CylinderReject::kTilt);
  EXPECT_NEAR(tilt.cylinder.tilt_deg, std::atan(0.5) * 180 / std::numbers::pi, 1.5);
  config.max_radius_m = 0.1;
  BandCylinderFitter small(config, 5000);
  std::vector<Point3f> straight;
  add_stem(straight, rng, 1500);
  // The fitter applies the radius range per circle; the cylinder check catches the mean.
  const CylinderReject radius = small.fit(straight, circles).reject;
  EXPECT_TRUE(radius == CylinderReject::kNoBottomCircle || radius == CylinderReject::kRadius);
  const std::vector<Point3f> flat = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1.1f}};
  EXPECT_EQ(fitter.fit(flat, circles).reject, CylinderReject::kTooFewPoints);
  // fit() allocates nothing once constructed.
  ASSERT_TRUE(alloc_guard::hooks_installed());
  CylinderFit fit;
  EXPECT_EQ(alloc_guard::count_allocations([&] { fit = fitter.fit(straight, circles); }), 0u);
  EXPECT_TRUE(fit.ok());
}

std::vector<Point2f> arc_points(double from_deg, double to_deg, int n, double r = kR) {
  std::vector<Point2f> out;
  for (int i = 0; i < n; ++i) {
    const double a = (from_deg + (to_deg - from_deg) * i / (n - 1)) * std::numbers::pi / 180.0;
    out.push_back(
        {static_cast<float>(2.0 + r * std::cos(a)), static_cast<float>(3.0 + r * std::sin(a))});
  }
  return out;
}

TEST(WidestArc, MeasuresTheLongestUnbrokenRunOfTheCircle) {
  const Circle c{2.0, 3.0, kR};  // 0.94 m round: 36 sectors of 10 degrees
  EXPECT_EQ(widest_arc_deg(arc_points(0, 359, 400), c), 360.0);
  EXPECT_NEAR(widest_arc_deg(arc_points(0, 180, 200), c), 180.0, 10.0);
  // Across the wrap: 300 to 420 degrees is one run of 120.
  EXPECT_NEAR(widest_arc_deg(arc_points(300, 420, 200), c), 120.0, 10.0);
  // Two thin objects on opposite sides: two short runs, not one long one.
  std::vector<Point2f> two = arc_points(40, 44, 30);
  const std::vector<Point2f> other = arc_points(220, 224, 30);
  two.insert(two.end(), other.begin(), other.end());
  EXPECT_LE(widest_arc_deg(two, c), 20.0);
  // Points off the circle (its centre, far outside) trace nothing; nor does no point at all.
  EXPECT_EQ(widest_arc_deg(arc_points(0, 359, 100, 0.02), c), 0.0);
  EXPECT_EQ(widest_arc_deg(arc_points(0, 359, 100, 0.5), c), 0.0);
  EXPECT_EQ(widest_arc_deg({}, c), 0.0);
  EXPECT_EQ(widest_arc_deg(arc_points(0, 180, 50), Circle{2.0, 3.0, 0.0}), 0.0);
  // A thin circle gets fewer, longer sectors (about 2.5 cm each, at least 8).
  const Circle thin{2.0, 3.0, 0.03};
  EXPECT_NEAR(widest_arc_deg(arc_points(0, 180, 100, 0.03), thin), 180.0, 45.0);
}

TEST(BandCylinder, MinArcRejectsACircleThroughThinObjectsAndKeepsAHalfSeenStem) {
  // Three saplings 1 cm thick on a circle of 0.12 m (at 0, 100 and 200 degrees): Eq. 1 scores
  // such a "stem" without interior points at infinity. A real stem seen from one side only
  // (half of its surface) must pass.
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Point3f> saplings;
  for (double deg : {0.0, 100.0, 200.0}) {
    const double a = deg * std::numbers::pi / 180.0;
    for (int i = 0; i < 300; ++i) {
      saplings.push_back({static_cast<float>(2.0 + 0.12 * std::cos(a) + 0.01 * (u(rng) - 0.5)),
                          static_cast<float>(3.0 + 0.12 * std::sin(a) + 0.01 * (u(rng) - 0.5)),
                          static_cast<float>(0.5 + u(rng))});
    }
  }
  std::vector<Point3f> half;
  std::normal_distribution<double> noise(0.0, 0.005);
  for (int i = 0; i < 1500; ++i) {
    const double z = 0.5 + u(rng), a = std::numbers::pi * u(rng), r = kR + noise(rng);
    half.push_back({static_cast<float>(2.0 + r * std::cos(a)),
                    static_cast<float>(3.0 + r * std::sin(a)), static_cast<float>(z)});
  }
  SegmentationConfig off;
  off.min_arc_deg = 0.0;
  SegmentationConfig on;  // the default, 90
  ASSERT_EQ(on.min_arc_deg, 90.0);
  BullockFitter circles;
  BandCylinderFitter without(off, 5000), with(on, 5000);
  const CylinderFit loose = without.fit(saplings, circles);
  ASSERT_TRUE(loose.ok()) << "reason " << static_cast<int>(loose.reject);
  EXPECT_NEAR(loose.cylinder.radius_m, 0.12, 0.01);
  EXPECT_EQ(with.fit(saplings, circles).reject, CylinderReject::kArc);
  const CylinderFit seen = with.fit(half, circles);
  EXPECT_TRUE(seen.ok()) << "reason " << static_cast<int>(seen.reject);
  EXPECT_NEAR(seen.cylinder.radius_m, kR, 0.01);
}

}  // namespace
}  // namespace sylva
