// A tree store of three payloads seeing three synthetic trees (cylindrical stems with a canopy)
// and a sapling below the caliper limit, walked along x: the store replay and live view tests.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "drivers/store/tree_store.hpp"

namespace sylva::test {

struct SyntheticTree {
  double x_m, y_m, radius_m;
};
constexpr SyntheticTree kTrees[] = {{0.0, 0.0, 0.15}, {5.0, 1.0, 0.20}, {-3.0, 4.0, 0.12}};
/// A sapling below the caliper limit (reconstruction.min_listed_dbh_m): counted, never exported.
constexpr SyntheticTree kSapling = {9.0, -2.0, 0.025};

inline store::ClusterRecord cylinder(const SyntheticTree& t, double offset_x_m, int payload) {
  store::ClusterRecord c;
  c.axis_point_sensor = {static_cast<float>(t.x_m - offset_x_m), static_cast<float>(t.y_m), 1.3f};
  c.radius_m = static_cast<float>(t.radius_m);
  c.fitness = 0.9f;
  for (int k = 0; k < 200; ++k) {  // stem: 0 .. 8 m every 4 cm
    // A full ring every 5 degrees (1-1.7 cm apart on these stems, as dense as a payload's 1 cm
    // voxels: the arc test, reconstruction.min_arc_deg, sees an unbroken ring), rotated per
    // payload.
    for (int a = 0; a < 72; ++a) {
      const double angle = 2.0 * std::numbers::pi * (a + 0.37 * payload) / 72.0;
      c.points_sensor.push_back(
          {static_cast<float>(t.x_m - offset_x_m + t.radius_m * std::cos(angle)),
           static_cast<float>(t.y_m + t.radius_m * std::sin(angle)), static_cast<float>(0.04 * k)});
    }
  }
  for (int k = 0; k < 300; ++k) {  // canopy: 10 .. 14 m, up to 2 m from the axis
    const double angle = 0.61 * k, r = 0.6 + 1.4 * ((k * 7) % 10) / 10.0;
    c.points_sensor.push_back({static_cast<float>(t.x_m - offset_x_m + r * std::cos(angle)),
                               static_cast<float>(t.y_m + r * std::sin(angle)),
                               static_cast<float>(10.0 + (k % 40) * 0.1)});
  }
  return c;
}

inline store::StoreContents synthetic_store(const std::string& dir) {
  auto opened = store::TreeStore::open(dir);
  EXPECT_TRUE(opened);
  for (int p = 0; p < 3; ++p) {
    store::PayloadRecord r;
    r.stamp_ns = (p + 1) * 10'000'000'000LL;
    const double sensor_x_m = -4.0 + 4.0 * p;  // the sensor walks along x
    r.map_from_sensor.translation_m = {sensor_x_m, -6.0, 0.0};
    for (int k = -5; k <= 5; ++k) r.path_sensor.push_back({static_cast<float>(k), 0.0f, 1.0f});
    for (const SyntheticTree& t : kTrees) {
      SyntheticTree in_sensor = t;
      in_sensor.y_m = t.y_m + 6.0;
      r.clusters.push_back(cylinder(in_sensor, sensor_x_m, p));
    }
    SyntheticTree sapling = kSapling;
    sapling.y_m += 6.0;
    r.clusters.push_back(cylinder(sapling, sensor_x_m, p));
    r.terrain = {-20.0, -14.0, 0.5, 81, 81, std::vector<float>(81 * 81, 0.0f), {}};
    EXPECT_TRUE((*opened)->append_payload(r));
  }
  const std::vector<StampedPose> graph = {{10'000'000'000LL, {{-4, -6, 0}, {}}},
                                          {20'000'000'000LL, {{0, -6, 0}, {}}},
                                          {30'000'000'000LL, {{4, -6, 0}, {}}}};
  EXPECT_TRUE((*opened)->append_pose_graph(2, graph));
  auto contents = (*opened)->load();
  EXPECT_TRUE(contents);
  return *contents;
}

}  // namespace sylva::test
