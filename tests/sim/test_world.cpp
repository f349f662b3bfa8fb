// The simulated world and its truth: standard scenarios build, counts and DBH distributions match
// the scenario, the truth definitions (convex-hull girth) hold, the labels are right.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "drivers/sim/scenario.hpp"
#include "drivers/sim/truth.hpp"
#include "drivers/sim/world.hpp"

namespace sylva::sim {
namespace {

const std::string kScenarioDir = std::string(SYLVA_SOURCE_DIR) + "/config/scenarios/";

Scenario load(const std::string& name) {
  auto sc = load_scenario(kScenarioDir + name + ".toml");
  EXPECT_TRUE(sc) << sc.error().describe();
  return *sc;
}

TEST(ConvexHull, SquareAndStar) {
  EXPECT_NEAR(convex_hull_perimeter_m({{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0.5, 0.5}}), 4.0, 1e-12);
  // A star: the hull is the outer pentagon, whatever the inner vertices.
  std::vector<Eigen::Vector2d> star;
  for (int k = 0; k < 10; ++k) {
    const double a = 2.0 * M_PI * k / 10;
    const double r = k % 2 == 0 ? 1.0 : 0.3;
    star.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  EXPECT_NEAR(convex_hull_perimeter_m(star), 10.0 * std::sin(M_PI / 5), 1e-12);
}

TEST(World, StandardScenariosBuildWithExactCountsAndDbhDistribution) {
  for (const char* name : {"small", "conifer", "mixed", "deciduous", "hectare"}) {
    SCOPED_TRACE(name);
    const Scenario sc = load(name);
    auto world = build_world(sc);
    ASSERT_TRUE(world) << world.error().describe();
    const auto truth = tree_truth(**world);
    ASSERT_EQ(truth.size(), sc.plot.tree_count);
    std::printf("%s: seed %llu, %zu trees, %llu triangles, %u shrubs, %u saplings\n", name,
                static_cast<unsigned long long>(sc.plot.seed), truth.size(),
                static_cast<unsigned long long>((*world)->stats.triangles), (*world)->stats.shrubs,
                (*world)->stats.saplings);
    for (const auto& sp : sc.species) {
      double sum = 0.0;
      double sum2 = 0.0;
      std::uint32_t n = 0;
      for (const auto& t : truth) {
        if (t.species != sp.name) continue;
        ++n;
        sum += t.dbh_m;
        sum2 += t.dbh_m * t.dbh_m;
        EXPECT_GE(t.dbh_m, sp.dbh_min_m - 1e-9);
        EXPECT_LE(t.dbh_m, sp.dbh_max_m + 1e-9);
      }
      // Exact species counts (largest remainder): within one of share * count.
      EXPECT_LE(std::abs(n - sp.share * sc.plot.tree_count), 1.0) << sp.name;
      if (n < 10) continue;
      double mean = 0.0;
      double sd = 0.0;
      truncated_dbh_moments(sp, mean, sd);
      const double sample_mean = sum / n;
      const double sample_sd = std::sqrt(std::max(0.0, sum2 / n - sample_mean * sample_mean));
      // Four standard errors: fails by chance about once in 16000 species.
      EXPECT_NEAR(sample_mean, mean, 4.0 * sd / std::sqrt(n)) << sp.name;
      EXPECT_NEAR(sample_sd, sd, 4.0 * sd / std::sqrt(2.0 * n)) << sp.name;
      std::printf("  %s: n %u, DBH mean %.4f (expected %.4f), sd %.4f (expected %.4f)\n",
                  sp.name.c_str(), n, sample_mean, mean, sample_sd, sd);
    }
    // Spacing and plot bounds.
    for (std::size_t i = 0; i < truth.size(); ++i) {
      EXPECT_GE(truth[i].x_m, 0.0);
      EXPECT_LE(truth[i].x_m, sc.plot.size_x_m);
      for (std::size_t j = 0; j < i; ++j) {
        ASSERT_GE(std::hypot(truth[i].x_m - truth[j].x_m, truth[i].y_m - truth[j].y_m),
                  sc.plot.min_spacing_m);
      }
    }
  }
}

TEST(World, TapeDbhIsTheSampledDbhAndTheStemCurveIsSane) {
  const Scenario sc = load("deciduous");
  auto world = build_world(sc);
  ASSERT_TRUE(world) << world.error().describe();
  for (const Tree& t : (*world)->trees) {
    EXPECT_NEAR(ring_diameter_m(t, t.dbh_ring), t.dbh_target_m, 1e-6 * t.dbh_target_m);
    // The breast-height ring's axis point is 1.3 m above the uphill ground.
    EXPECT_NEAR(t.ring_centre[t.dbh_ring].z(), t.z_uphill_m + 1.3, 1e-9);
    EXPECT_GE(t.z_uphill_m, t.z_ground_m);
    EXPECT_LE(t.lean_deg, 15.0);
    EXPECT_GT(t.height_m, t.crown_base_m);
  }
  const auto curve = stem_curve(**world);
  std::map<std::uint32_t, std::vector<StemCurvePoint>> by_tree;
  for (const auto& p : curve) by_tree[p.tree_id].push_back(p);
  ASSERT_EQ(by_tree.size(), (*world)->trees.size());
  for (const auto& [id, points] : by_tree) {
    const Tree& t = (*world)->trees[id];
    ASSERT_GE(points.size(), 5u);
    EXPECT_DOUBLE_EQ(points.front().h_m, 0.5);
    // Taper: the diameter high up is smaller than at 2 m (buttress makes the base irregular).
    EXPECT_LT(points.back().diameter_m, points[3].diameter_m) << id;
    // The centre stays within the lean and sweep of the stem foot.
    const double reach = points.back().h_m * std::tan(t.lean_deg * M_PI / 180.0) + 0.3;
    EXPECT_LT(std::hypot(points.back().x_m - t.x_m, points.back().y_m - t.y_m), reach) << id;
  }
}

TEST(World, StemSurfaceDistanceIsZeroOnTheMesh) {
  auto world = build_world(load("small"));
  ASSERT_TRUE(world) << world.error().describe();
  for (const Tree& t : (*world)->trees) {
    for (std::uint32_t i = 5; i + 1 < t.ring_t_m.size(); i += 7) {
      for (std::uint32_t k = 0; k < t.sectors; k += 5) {
        auto vertex = [&](std::uint32_t kk) {
          const double a = 2.0 * M_PI * kk / t.sectors;
          const double r = t.ring_radius_m[i * t.sectors + kk];
          return Eigen::Vector3d(t.ring_centre[i] +
                                 r * (std::cos(a) * t.ring_u[i] + std::sin(a) * t.ring_v[i]));
        };
        EXPECT_NEAR(t.stem_surface_distance_m(vertex(k)), 0.0, 1e-6);
        const Eigen::Vector3d mid = 0.5 * (vertex(k) + vertex((k + 1) % t.sectors));
        EXPECT_NEAR(t.stem_surface_distance_m(mid), 0.0, 5e-4);
        // 5 cm outside along the radial direction.
        const Eigen::Vector3d out = vertex(k) + 0.05 * (vertex(k) - t.ring_centre[i]).normalized();
        EXPECT_NEAR(t.stem_surface_distance_m(out), 0.05, 2e-3);
      }
    }
  }
}

TEST(World, SameSeedSameWorldAndLabelsAreRight) {
  const Scenario sc = load("small");
  auto a = build_world(sc);
  auto b = build_world(sc);
  ASSERT_TRUE(a && b);
  ASSERT_EQ((*a)->trees.size(), (*b)->trees.size());
  for (std::size_t i = 0; i < (*a)->trees.size(); ++i) {
    EXPECT_EQ((*a)->trees[i].x_m, (*b)->trees[i].x_m);
    EXPECT_EQ((*a)->trees[i].ring_radius_m, (*b)->trees[i].ring_radius_m);
  }
  EXPECT_EQ((*a)->stats.triangles, (*b)->stats.triangles);
  for (const Tree& t : (*a)->trees) {
    EXPECT_EQ((*a)->label(t.stem_geometry_id).part, Part::kStem);
    EXPECT_EQ((*a)->label(t.stem_geometry_id).tree_id, t.id);
    EXPECT_EQ((*a)->label(t.branch_geometry_id).part, Part::kBranch);
    // A horizontal ray at breast height towards the stem centre hits this stem first.
    const Eigen::Vector3d c = t.ring_centre[t.dbh_ring];
    Ray ray;
    ray.origin_m[0] = static_cast<float>(c.x() - 2.0);
    ray.origin_m[1] = static_cast<float>(c.y());
    ray.origin_m[2] = static_cast<float>(c.z());
    ray.direction[0] = 1.0f;
    ray.direction[2] = 0.0f;
    const RayHit hit = (*a)->scene->cast(ray);
    ASSERT_TRUE(hit.hit);
    EXPECT_EQ(hit.geometry_id, t.stem_geometry_id);
    EXPECT_NEAR(hit.distance, 2.0 - 0.5 * t.dbh_target_m, 0.1 * t.dbh_target_m + 0.01);
  }
  // A vertical ray meets the terrain at the terrain function (mesh interpolation: mm).
  Ray down;
  down.origin_m[0] = 0.3f;
  down.origin_m[1] = -4.1f;  // in the margin, away from the trees
  down.origin_m[2] = 50.0f;
  down.direction[2] = -1.0f;
  const RayHit hit = (*a)->scene->cast(down);
  ASSERT_TRUE(hit.hit);
  const Part part = (*a)->label(hit.geometry_id).part;
  if (part == Part::kTerrain) {
    EXPECT_NEAR(50.0 - hit.distance, (*a)->terrain.height_m(0.3, -4.1), 0.005);
  }
}

TEST(Truth, FilesHaveTheColumnsAndRows) {
  auto world = build_world(load("small"));
  ASSERT_TRUE(world);
  const std::string dir = testing::TempDir() + "/sylva_sim_truth";
  ASSERT_TRUE(write_truth(**world, dir));
  auto lines = [](const std::string& path, std::string& header) {
    std::ifstream in(path);
    std::getline(in, header);
    std::size_t n = 0;
    for (std::string line; std::getline(in, line);) ++n;
    return n;
  };
  std::string header;
  EXPECT_EQ(lines(dir + "/trees.csv", header), 6u);
  EXPECT_EQ(header, "tree_id,species,x_m,y_m,z_ground_m,dbh_m,height_m,lean_deg,crown_base_m");
  EXPECT_GT(lines(dir + "/stem_curve.csv", header), 6u * 10u);
  EXPECT_EQ(header, "tree_id,h_m,x_m,y_m,diameter_m");
  // Every sapling of the understorey, thinner than the inventory's trees (1.2 to 6 cm at the foot).
  EXPECT_EQ(lines(dir + "/saplings.csv", header), (*world)->stats.saplings);
  EXPECT_EQ(header, "x_m,y_m,z_ground_m,dbh_m,height_m");
  ASSERT_EQ((*world)->saplings.size(), (*world)->stats.saplings);
  for (const Sapling& s : (*world)->saplings) {
    EXPECT_GT(s.dbh_m, 0.0);
    EXPECT_LT(s.dbh_m, 0.06);
    EXPECT_GT(s.height_m, 1.3);
  }
  EXPECT_EQ(lines(dir + "/dtm.csv", header), 81u * 81u);
  EXPECT_EQ(header, "x_m,y_m,z_m");
  std::filesystem::remove_all(dir);
  EXPECT_FALSE(write_truth(**world, "/proc/no/such/dir"));
}

}  // namespace
}  // namespace sylva::sim
