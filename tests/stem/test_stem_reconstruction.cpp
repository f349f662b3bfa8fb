// StemReconstructor on synthetic trees with known stems (taper, lean, noise, branches, several
// misregistered clusters, sloped and partly unknown terrain).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "core/stem/stem_reconstruction.hpp"

namespace sylva {
namespace {

constexpr std::uint64_t kSeed = 7;

/// A synthetic tree: stem radius r(z) = 0.2 - 0.008 z over a terrain at z = 0.5, axis leaning
/// (0.03, -0.02) m per m, seen over `coverage` of its circumference with 5 mm noise; optional
/// branches (points scattered up to 1.5 m from the axis above 1.8 m) and a spherical crown.
struct SyntheticTree {
  std::vector<Point3f> points;
  static constexpr double kGround = 0.5;
  static double radius(double h) { return 0.2 - 0.008 * h; }
  static double cx(double h) { return 3.0 + 0.03 * h; }
  static double cy(double h) { return -2.0 - 0.02 * h; }
};

SyntheticTree make_tree(std::uint64_t seed, bool branches, double coverage = 0.7) {
  SyntheticTree tree;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.005);
  for (int i = 0; i < 40000; ++i) {
    const double h = 12.0 * u(rng);
    const double a = 2.0 * std::numbers::pi * coverage * u(rng);
    const double r = SyntheticTree::radius(h) + noise(rng);
    tree.points.push_back({static_cast<float>(SyntheticTree::cx(h) + r * std::cos(a)),
                           static_cast<float>(SyntheticTree::cy(h) + r * std::sin(a)),
                           static_cast<float>(SyntheticTree::kGround + h)});
  }
  if (branches) {
    for (int i = 0; i < 6000; ++i) {
      const double h = 1.8 + 10.0 * u(rng);
      const double a = 2.0 * std::numbers::pi * u(rng);
      const double d = SyntheticTree::radius(h) + 0.05 + 1.5 * u(rng);
      tree.points.push_back({static_cast<float>(SyntheticTree::cx(h) + d * std::cos(a)),
                             static_cast<float>(SyntheticTree::cy(h) + d * std::sin(a)),
                             static_cast<float>(SyntheticTree::kGround + h)});
    }
  }
  for (int i = 0; i < 3000; ++i) {  // crown: a ball of radius 3 m centred 13 m above the ground
    const double z = 2 * u(rng) - 1, phi = 2 * std::numbers::pi * u(rng);
    const double rho = 3.0 * std::cbrt(u(rng)), s = std::sqrt(1 - z * z);
    tree.points.push_back({static_cast<float>(SyntheticTree::cx(13) + rho * s * std::cos(phi)),
                           static_cast<float>(SyntheticTree::cy(13) + rho * s * std::sin(phi)),
                           static_cast<float>(SyntheticTree::kGround + 13.0 + rho * z)});
  }
  return tree;
}

StemCapacity capacity_for(std::size_t points) {
  StemCapacity c;
  c.max_clusters = 4;
  c.max_slice_points = points;
  c.max_canopy_points = points;
  c.max_slices = 40;
  return c;
}

TEST(StemReconstruction, CleanLeaningTaperedStem) {
  std::printf("seed %llu\n", static_cast<unsigned long long>(kSeed));
  const SyntheticTree tree = make_tree(kSeed, false);
  StemReconstructor reconstructor({}, {}, capacity_for(tree.points.size()));
  BullockFitter fitter;
  const std::span<const Point3f> cluster(tree.points);
  ASSERT_TRUE(reconstructor.reconstruct(std::span(&cluster, 1), {nullptr, 0.5}, fitter).ok());
  const TreeTraits& t = reconstructor.traits();
  ASSERT_TRUE(t.has_dbh);
  EXPECT_NEAR(t.dbh_m, 2 * SyntheticTree::radius(1.3), 0.003);
  EXPECT_NEAR(t.x_m, SyntheticTree::cx(0.0), 0.005);
  EXPECT_NEAR(t.y_m, SyntheticTree::cy(0.0), 0.005);
  EXPECT_NEAR(t.lean_deg, std::atan(std::hypot(0.03, 0.02)) * 180 / std::numbers::pi, 0.2);
  EXPECT_GE(t.stem_height_m, 11.0);
  EXPECT_EQ(t.slices_fitted, 12u);
  EXPECT_NEAR(t.tree_height_m, 16.0, 0.1);
  EXPECT_GT(t.canopy.hull_volume_m3, 0.8 * 4.0 / 3.0 * std::numbers::pi * 27.0 * 0.5);
  for (const StemCurveRow& row : reconstructor.curve()) {
    EXPECT_NEAR(row.diameter_m, 2 * SyntheticTree::radius(row.h_m), 0.004) << row.h_m;
    EXPECT_NEAR(row.x_m, SyntheticTree::cx(row.h_m), 0.005) << row.h_m;
  }
  // Volume of the true frustum stack between the fitted heights.
  EXPECT_NEAR(t.stem_volume_m3, reconstructor.stem().volume_m3(), 1e-12);
}

TEST(StemReconstruction, SlopedGridTerrain) {
  // The same tree over a terrain grid sloping 10 % in x and passing through the stem base
  // (3, -2, 0.5): the base, DBH and heights follow the grid.
  const SyntheticTree tree = make_tree(kSeed + 3, false);
  TerrainGrid grid;
  grid.origin_x_m = -7.0;
  grid.origin_y_m = -12.0;
  grid.resolution_m = 0.5;
  grid.nx = 41;
  grid.ny = 41;
  for (std::uint32_t iy = 0; iy < grid.ny; ++iy) {
    for (std::uint32_t ix = 0; ix < grid.nx; ++ix) {
      const double x = grid.origin_x_m + grid.resolution_m * ix;
      grid.height_m.push_back(static_cast<float>(0.5 + 0.1 * (x - 3.0)));
    }
  }
  StemReconstructor reconstructor({}, {}, capacity_for(tree.points.size()));
  BullockFitter fitter;
  const std::span<const Point3f> cluster(tree.points);
  ASSERT_TRUE(reconstructor.reconstruct(std::span(&cluster, 1), {&grid, 0.0}, fitter).ok());
  const TreeTraits& t = reconstructor.traits();
  // The axis leans 0.03 m/m in x, so the fixed point sits a little above 0.5 m.
  EXPECT_NEAR(t.terrain_z_m, 0.5, 0.005);
  EXPECT_NEAR(t.x_m, 3.0, 0.005);
  ASSERT_TRUE(t.has_dbh);
  EXPECT_NEAR(t.dbh_m, 2 * SyntheticTree::radius(1.3), 0.004);
}

TEST(StemReconstruction, StackStartingAtBreastHeightKeepsItsDbh) {
  // Nothing of the stem below 1.1 m (undergrowth, a log in front of it): the stack starts with
  // the breast-height slice. Adding that circle moves the axis and so the base by millimetres on
  // a sloped terrain; the DBH must not fall just below the stack because of it.
  TerrainGrid grid;
  grid.origin_x_m = -7.0;
  grid.origin_y_m = -12.0;
  grid.resolution_m = 0.5;
  grid.nx = 41;
  grid.ny = 41;
  for (std::uint32_t iy = 0; iy < grid.ny; ++iy) {
    for (std::uint32_t ix = 0; ix < grid.nx; ++ix) {
      const double x = grid.origin_x_m + grid.resolution_m * ix;
      const double y = grid.origin_y_m + grid.resolution_m * iy;
      grid.height_m.push_back(static_cast<float>(0.5 + 0.15 * (x - 3.0) - 0.1 * (y + 2.0)));
    }
  }
  int with_dbh = 0;
  for (std::uint64_t seed = 0; seed < 8; ++seed) {
    SyntheticTree tree = make_tree(kSeed + 20 + seed, false, 0.5);
    std::erase_if(tree.points, [&](const Point3f& p) {
      const double ground = 0.5 + 0.15 * (p.x_m - 3.0) - 0.1 * (p.y_m + 2.0);
      return p.z_m - ground < 1.1;
    });
    StemReconstructor reconstructor({}, {}, capacity_for(tree.points.size()));
    BullockFitter fitter;
    const std::span<const Point3f> cluster(tree.points);
    ASSERT_TRUE(reconstructor.reconstruct(std::span(&cluster, 1), {&grid, 0.0}, fitter).ok());
    const TreeTraits& t = reconstructor.traits();
    EXPECT_TRUE(t.dbh_from_own_slice) << seed;
    if (!t.has_dbh) continue;
    ++with_dbh;
    EXPECT_NEAR(t.dbh_m, 2 * SyntheticTree::radius(1.3), 0.006) << seed;
  }
  EXPECT_EQ(with_dbh, 8);
}

TEST(StemReconstruction, TreeAtTheTerrainEdgeKeepsItsDbh) {
  // The terrain grid is known only from x = 4 m on (the tree stands at x = 3 m, in a payload's
  // corner): the nearest known node stands in and the DBH is still measured.
  const SyntheticTree tree = make_tree(kSeed + 4, false);
  TerrainGrid grid;
  grid.origin_x_m = -7.0;
  grid.origin_y_m = -12.0;
  grid.resolution_m = 0.5;
  grid.nx = 41;
  grid.ny = 41;
  for (std::uint32_t iy = 0; iy < grid.ny; ++iy) {
    for (std::uint32_t ix = 0; ix < grid.nx; ++ix) {
      const double x = grid.origin_x_m + grid.resolution_m * ix;
      grid.height_m.push_back(x >= 4.0 ? 0.5f : NAN);
    }
  }
  StemReconstructor reconstructor({}, {}, capacity_for(tree.points.size()));
  BullockFitter fitter;
  const std::span<const Point3f> cluster(tree.points);
  ASSERT_TRUE(reconstructor.reconstruct(std::span(&cluster, 1), {&grid, 0.0}, fitter).ok());
  const TreeTraits& t = reconstructor.traits();
  EXPECT_TRUE(t.terrain_from_nearest);
  EXPECT_NEAR(t.terrain_z_m, 0.5, 1e-6);
  ASSERT_TRUE(t.has_dbh);
  EXPECT_NEAR(t.dbh_m, 2 * SyntheticTree::radius(1.3), 0.004);
  // Farther than 3 m from any known node: an error, not a made-up terrain.
  for (float& h : grid.height_m) h = NAN;
  grid.height_m.back() = 0.5f;
  EXPECT_EQ(reconstructor.reconstruct(std::span(&cluster, 1), {&grid, 0.0}, fitter).error().code,
            ErrorCode::kNotFound);
}

TEST(StemReconstruction, BranchesAreTrimmedAndResultIsDeterministic) {
  const SyntheticTree tree = make_tree(kSeed + 1, true);
  StemReconstructor reconstructor({}, {}, capacity_for(tree.points.size()));
  BullockFitter fitter;
  const std::span<const Point3f> cluster(tree.points);
  ASSERT_TRUE(reconstructor.reconstruct(std::span(&cluster, 1), {nullptr, 0.5}, fitter).ok());
  const TreeTraits first = reconstructor.traits();
  ASSERT_TRUE(first.has_dbh);
  EXPECT_NEAR(first.dbh_m, 2 * SyntheticTree::radius(1.3), 0.004);
  EXPECT_GE(first.slices_fitted, 10u);
  for (const StemCurveRow& row : reconstructor.curve()) {
    EXPECT_NEAR(row.diameter_m, 2 * SyntheticTree::radius(row.h_m), 0.01) << row.h_m;
  }
  // Same input, same output; and the steady-state call allocates nothing.
  ASSERT_TRUE(alloc_guard::hooks_installed());
  Status status;
  const auto allocations = alloc_guard::count_allocations([&] {
    status = reconstructor.reconstruct(std::span(&cluster, 1), {nullptr, 0.5}, fitter);
  });
  ASSERT_TRUE(status.ok());
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(reconstructor.traits().dbh_m, first.dbh_m);
  EXPECT_EQ(reconstructor.traits().canopy.hull_volume_m3, first.canopy.hull_volume_m3);
}

TEST(StemReconstruction, MisregisteredClustersAreAlignedOnTheirCentres) {
  // Three views of the stem, each shifted by a few centimetres (odometry drift) and each seeing a
  // different side: merged raw they would smear the circle; aligned they give the diameter.
  std::vector<std::vector<Point3f>> views(3);
  const double shift_x[3] = {0.0, 0.06, -0.04}, shift_y[3] = {0.0, -0.05, 0.07};
  for (int v = 0; v < 3; ++v) {
    const SyntheticTree tree = make_tree(kSeed + 10 + static_cast<std::uint64_t>(v), false, 0.4);
    const double turn = 2.0 * std::numbers::pi * v / 3.0;
    for (const Point3f& p : tree.points) {
      // Rotate the view about the stem axis so the three cover different sides.
      const double h = p.z_m - SyntheticTree::kGround;
      const double dx = p.x_m - SyntheticTree::cx(h), dy = p.y_m - SyntheticTree::cy(h);
      const double rx = dx * std::cos(turn) - dy * std::sin(turn);
      const double ry = dx * std::sin(turn) + dy * std::cos(turn);
      views[static_cast<std::size_t>(v)].push_back(
          {static_cast<float>(SyntheticTree::cx(h) + rx + shift_x[v]),
           static_cast<float>(SyntheticTree::cy(h) + ry + shift_y[v]), p.z_m});
    }
  }
  const std::span<const Point3f> clusters[3] = {views[0], views[1], views[2]};
  StemReconstructor reconstructor({}, {}, capacity_for(3 * views[0].size()));
  BullockFitter fitter;
  const Status status = reconstructor.reconstruct(clusters, {nullptr, 0.5}, fitter);
  ASSERT_TRUE(status.ok()) << status.error().describe();
  const TreeTraits t = reconstructor.traits();
  EXPECT_EQ(t.clusters, 3u);
  ASSERT_TRUE(t.has_dbh);
  const double truth = 2 * SyntheticTree::radius(1.3);
  // Arcs of 144 degrees each: Bullock's algebraic fit per arc is slightly biased, hence 6 mm.
  EXPECT_NEAR(t.dbh_m, truth, 0.006);
  // The same points as one cluster (no alignment) give a clearly worse diameter, or none.
  std::vector<Point3f> merged;
  for (const auto& view : views) merged.insert(merged.end(), view.begin(), view.end());
  const std::span<const Point3f> one(merged);
  const Status raw = reconstructor.reconstruct(std::span(&one, 1), {nullptr, 0.5}, fitter);
  if (raw.ok() && reconstructor.traits().has_dbh) {
    std::printf("unaligned dbh %.4f m, aligned %.4f m, truth %.4f m\n",
                reconstructor.traits().dbh_m, t.dbh_m, truth);
    EXPECT_GT(std::abs(reconstructor.traits().dbh_m - truth), 2.0 * std::abs(t.dbh_m - truth));
  }
}

/// A fitter that answers one fixed circle, whatever the points: it stands for a robust fitter
/// that extrapolated a circle from a blob.
class FixedCircleFitter final : public CircleFitter {
 public:
  explicit FixedCircleFitter(Circle circle) : circle_(circle) {}
  CircleFitResult fit(std::span<const Point2f> points, const CircleWindow&, double,
                      double) override {
    return {true, circle_, static_cast<std::uint32_t>(points.size())};
  }
  void reseed(std::uint64_t) override {}

 private:
  Circle circle_;
};

/// A vertical stem of radius `r_m` at (3, -2) seen over `coverage` of its circumference, or, for
/// r_m = 0, a sapling-like blob 4 cm across; 2 mm noise, from z = 0.5 to 6.5.
std::vector<Point3f> vertical_stem(double r_m, double coverage) {
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.002);
  std::vector<Point3f> points;
  for (int i = 0; i < 20000; ++i) {
    const double a = 2.0 * std::numbers::pi * coverage * u(rng);
    const double rho = r_m > 0.0 ? r_m + noise(rng) : 0.02 * std::sqrt(u(rng));
    points.push_back({static_cast<float>(3.0 + rho * std::cos(a)),
                      static_cast<float>(-2.0 + rho * std::sin(a)),
                      static_cast<float>(0.5 + 6.0 * u(rng))});
  }
  return points;
}

TEST(StemReconstruction, ACircleMuchWiderThanItsPointsIsNotTrusted) {
  // A 4 cm blob (a sapling) given a 15 cm circle by the fitter, its points on one side of it.
  const std::vector<Point3f> blob = vertical_stem(0.0, 1.0);
  const std::span<const Point3f> cluster(blob);
  FixedCircleFitter wide({3.06, -2.0, 0.075});
  ReconstructionConfig off;
  off.min_silhouette_fraction = 0.0;
  off.min_arc_deg = 0.0;  // the arc test would reject it too
  StemReconstructor without_test(off, {}, capacity_for(blob.size()));
  const Status accepted = without_test.reconstruct(std::span(&cluster, 1), {nullptr, 0.5}, wide);
  ASSERT_TRUE(accepted.ok()) << accepted.error().describe();
  ASSERT_TRUE(without_test.traits().has_dbh);
  EXPECT_GT(without_test.traits().dbh_m, 0.10);  // what the blob read before the test
  ReconstructionConfig on;                       // the default, 0.6
  ASSERT_GT(on.min_silhouette_fraction, 0.0);
  StemReconstructor with_test(on, {}, capacity_for(blob.size()));
  const Status rejected = with_test.reconstruct(std::span(&cluster, 1), {nullptr, 0.5}, wide);
  EXPECT_FALSE(rejected.ok() && with_test.traits().has_dbh);
}

TEST(StemReconstruction, AStemSeenFromOneSideShowsItsWholeWidth) {
  // Half of a 20 cm stem (one payload's view): its points span the diameter, the circle stands.
  const std::vector<Point3f> half = vertical_stem(0.10, 0.5);
  const std::span<const Point3f> cluster(half);
  FixedCircleFitter exact({3.0, -2.0, 0.10});
  StemReconstructor reconstructor({}, {}, capacity_for(half.size()));
  const Status status = reconstructor.reconstruct(std::span(&cluster, 1), {nullptr, 0.5}, exact);
  ASSERT_TRUE(status.ok()) << status.error().describe();
  ASSERT_TRUE(reconstructor.traits().has_dbh);
  EXPECT_NEAR(reconstructor.traits().dbh_m, 0.20, 0.005);
  // A quarter of it spans 0.71 of the diameter: still above 0.6.
  const std::vector<Point3f> quarter = vertical_stem(0.10, 0.25);
  const std::span<const Point3f> q(quarter);
  ASSERT_TRUE(reconstructor.reconstruct(std::span(&q, 1), {nullptr, 0.5}, exact).ok());
  EXPECT_TRUE(reconstructor.traits().has_dbh);
}

/// A straight stem of radius `r_m` (perpendicular to its axis) leaning `lean_deg` towards +x from
/// (3, -2) on a terrain at z = 0.5, 12 m of it seen over 0.7 of its circumference, 5 mm noise.
std::vector<Point3f> oblique_stem(double lean_deg, double r_m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.005);
  const double t = std::tan(lean_deg * std::numbers::pi / 180.0);
  // Unit axis (t, 0, 1)/n and two unit vectors perpendicular to it.
  const double n = std::hypot(t, 1.0);
  const double e1x = 1.0 / n, e1z = -t / n;  // in the lean plane
  std::vector<Point3f> points;
  for (int i = 0; i < 40000; ++i) {
    const double h = 12.0 * u(rng);
    const double a = 2.0 * std::numbers::pi * 0.7 * u(rng);
    const double r = r_m + noise(rng);
    points.push_back({static_cast<float>(3.0 + t * h + r * std::cos(a) * e1x),
                      static_cast<float>(-2.0 + r * std::sin(a)),
                      static_cast<float>(0.5 + h + r * std::cos(a) * e1z)});
  }
  return points;
}

TEST(StemReconstruction, TrackingFollowsALeaningStem) {
  // 14 degrees of lean (the simulator's broad-leaf trees reach 15): the axis moves 0.25 m per
  // 1 m slice, beyond max_centre_step_m (0.1 m) around the last circle.
  constexpr double kLeanDeg = 14.0, kRadius = 0.12;
  const double t = std::tan(kLeanDeg * std::numbers::pi / 180.0);
  const std::vector<Point3f> stem = oblique_stem(kLeanDeg, kRadius, kSeed);
  const std::span<const Point3f> cluster(stem);
  BullockFitter fitter;
  ReconstructionConfig vertical;
  vertical.max_lean_deg = 0.0;  // windows around the last circle, horizontal slices (the paper)
  StemReconstructor paper(vertical, {}, capacity_for(stem.size()));
  ASSERT_TRUE(paper.reconstruct(std::span(&cluster, 1), {nullptr, 0.5}, fitter).ok());
  EXPECT_LT(paper.traits().stem_height_m, 6.0);  // what this stem read before: tracking lost it

  StemReconstructor reconstructor({}, {}, capacity_for(stem.size()));
  const Status status = reconstructor.reconstruct(std::span(&cluster, 1), {nullptr, 0.5}, fitter);
  ASSERT_TRUE(status.ok()) << status.error().describe();
  const TreeTraits& traits = reconstructor.traits();
  EXPECT_GE(traits.stem_height_m, 11.0);
  EXPECT_NEAR(traits.lean_deg, kLeanDeg, 0.5);
  ASSERT_TRUE(traits.has_dbh);
  // The diameter perpendicular to the axis: a horizontal section would read 2r / cos(lean), 6 mm
  // more, and a 0.3 m thick one smears it by 7 cm along the lean.
  EXPECT_NEAR(traits.dbh_m, 2.0 * kRadius, 0.003);
  for (const StemCurveRow& row : reconstructor.curve()) {
    EXPECT_NEAR(row.x_m, 3.0 + t * row.h_m, 0.01) << row.h_m;
    EXPECT_NEAR(row.y_m, -2.0, 0.01) << row.h_m;
    EXPECT_NEAR(row.diameter_m, 2.0 * kRadius, 0.004) << row.h_m;
  }
}

TEST(StemReconstruction, TheInitialCircleIsTheOneTheOthersAgreeWith) {
  // A clean 22 cm-radius ring at the 0.3 m slice (a root flare, undergrowth round the foot) and a
  // noisier 13 cm stem above it: by score alone the ring wins the initialisation, and the radius
  // window then holds the whole stack to it. The slices at 1.3 and 2.3 m agree on the stem.
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.008);
  std::vector<Point3f> points;
  for (int i = 0; i < 4000; ++i) {
    const double a = 2.0 * std::numbers::pi * u(rng);
    points.push_back({static_cast<float>(3.0 + 0.22 * std::cos(a)),
                      static_cast<float>(-2.0 + 0.22 * std::sin(a)),
                      static_cast<float>(0.5 + 0.15 + 0.3 * u(rng))});
  }
  for (int i = 0; i < 30000; ++i) {
    const double h = 0.6 + 7.4 * u(rng);
    const double a = 2.0 * std::numbers::pi * 0.7 * u(rng);
    const double r = 0.13 + noise(rng);
    points.push_back({static_cast<float>(3.0 + r * std::cos(a)),
                      static_cast<float>(-2.0 + r * std::sin(a)), static_cast<float>(0.5 + h)});
  }
  const std::span<const Point3f> cluster(points);
  StemReconstructor reconstructor({}, {}, capacity_for(points.size()));
  BullockFitter fitter;
  const Status status = reconstructor.reconstruct(std::span(&cluster, 1), {nullptr, 0.5}, fitter);
  ASSERT_TRUE(status.ok()) << status.error().describe();
  const TreeTraits& traits = reconstructor.traits();
  EXPECT_GE(traits.initial_slice, 1u);
  ASSERT_TRUE(traits.has_dbh);
  EXPECT_NEAR(traits.dbh_m, 0.26, 0.005);
  EXPECT_GE(traits.stem_height_m, 7.0);
}

TEST(StemReconstruction, ReportsErrors) {
  StemReconstructor reconstructor({}, {}, capacity_for(100));
  BullockFitter fitter;
  EXPECT_EQ(reconstructor.reconstruct({}, {nullptr, 0.0}, fitter).error().code,
            ErrorCode::kInvalidArgument);
  const std::vector<Point3f> few = {{0, 0, 1}, {0.1f, 0, 1}, {0, 0.1f, 1}};
  const std::span<const Point3f> five[5] = {few, few, few, few, few};
  EXPECT_EQ(reconstructor.reconstruct(five, {nullptr, 0.0}, fitter).error().code,
            ErrorCode::kCapacity);
  EXPECT_EQ(reconstructor.reconstruct(std::span(five, 1), {nullptr, 0.0}, fitter).error().code,
            ErrorCode::kNotFound);
  TerrainGrid empty_grid;
  EXPECT_EQ(reconstructor.reconstruct(std::span(five, 1), {&empty_grid, 0.0}, fitter).error().code,
            ErrorCode::kNotFound);
}

}  // namespace
}  // namespace sylva
