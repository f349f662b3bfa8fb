// ScanRegistration: a scan placed with a drifted pose is matched back onto the payload's map;
// scans it cannot match keep the previous correction and are counted; nothing allocates.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "core/mapping/scan_registration.hpp"

namespace sylva {
namespace {

/// A forest floor with relief and twelve stems of 10-60 cm, sampled as a scanner would see it
/// from `sensor` (every surface within 12 m, no occlusion), with 5 mm of range noise.
std::vector<Eigen::Vector3d> scan_of_scene(const Eigen::Vector3d& sensor, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.005);
  std::uniform_real_distribution<double> jitter(-0.5, 0.5);
  const auto ground = [](double x, double y) {
    return 0.3 * std::sin(x / 3.0) + 0.2 * std::cos(y / 4.0) + 0.05 * std::sin(1.7 * x + y);
  };
  std::vector<Eigen::Vector3d> out;
  const double range = 12.0;
  for (double x = sensor.x() - range; x <= sensor.x() + range; x += 0.05) {
    for (double y = sensor.y() - range; y <= sensor.y() + range; y += 0.05) {
      const double px = x + 0.05 * jitter(rng);
      const double py = y + 0.05 * jitter(rng);
      const Eigen::Vector3d p(px, py, ground(px, py) + noise(rng));
      if ((p - sensor).norm() < range) out.push_back(p);
    }
  }
  for (int i = 0; i < 12; ++i) {
    const double cx = -8.0 + 1.5 * i;
    const double cy = (i % 2 == 0 ? 4.0 : -5.0) + 0.3 * i;
    const double r = 0.05 + 0.025 * i;
    for (double z = 0.0; z < 4.0; z += 0.03) {
      for (double a = 0.0; a < 2.0 * M_PI; a += 0.03 / r) {
        const Eigen::Vector3d p(cx + (r + noise(rng)) * std::cos(a),
                                cy + (r + noise(rng)) * std::sin(a), ground(cx, cy) + z);
        if ((p - sensor).norm() < range) out.push_back(p);
      }
    }
  }
  return out;
}

std::vector<Point3f> placed(const std::vector<Eigen::Vector3d>& world,
                            const Eigen::Isometry3d& error) {
  std::vector<Point3f> out;
  out.reserve(world.size());
  for (const auto& w : world) {
    const Eigen::Vector3d p = error * w;
    out.push_back(
        {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
  }
  return out;
}

/// RMS distance of the registered points from where they truly are.
double rms_error(const std::vector<Point3f>& points, const std::vector<Eigen::Vector3d>& world) {
  double sum = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    sum += (Eigen::Vector3d(points[i].x_m, points[i].y_m, points[i].z_m) - world[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(points.size()));
}

Eigen::Isometry3d drift(double dx, double dy, double dz, double yaw_deg) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(dx, dy, dz);
  return t;
}

class ScanRegistrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // One scan builds the whole map here, so all of its points go in (a payload's map fills
    // from many scans, each contributing max_map_points_per_scan). The drifts below jump in one
    // scan as far as a payload's odometry drifts over forty, so the step limit is wider.
    config.max_map_points_per_scan = 1'000'000;
    config.max_step_m = 0.3;
    ASSERT_TRUE(registration.configure(config, 400'000));
    // The payload's first scan, placed where it truly is: the map's reference.
    first_world = scan_of_scene(first_sensor, 1);
    auto first = placed(first_world, Eigen::Isometry3d::Identity());
    registration.register_scan(first, first_sensor);
  }
  PayloadRegistrationConfig config;
  ScanRegistration registration;
  Eigen::Vector3d first_sensor{0.0, 0.0, 1.5};
  std::vector<Eigen::Vector3d> first_world;
};

TEST_F(ScanRegistrationTest, ADriftedScanIsMatchedBackOntoTheMap) {
  const Eigen::Vector3d sensor(1.0, 0.3, 1.5);
  const auto world = scan_of_scene(sensor, 2);
  const Eigen::Isometry3d error = drift(0.03, -0.025, 0.01, 0.2);
  auto points = placed(world, error);
  const double before = rms_error(points, world);
  const Eigen::Isometry3d correction = registration.register_scan(points, error * sensor);
  const double after = rms_error(points, world);
  EXPECT_GT(before, 0.035);
  EXPECT_LT(after, 0.004) << "before " << before;
  // The corrected sensor is where it truly was.
  EXPECT_LT((correction * (error * sensor) - sensor).norm(), 0.004);
  EXPECT_EQ(registration.stats().scans_first, 1u);
  EXPECT_EQ(registration.stats().scans_registered, 1u);
  EXPECT_GT(registration.map_voxels(), 1000u);
}

TEST_F(ScanRegistrationTest, AScanWithTooFewPlanesKeepsThePreviousCorrection) {
  const Eigen::Vector3d sensor(1.0, 0.3, 1.5);
  const Eigen::Isometry3d error = drift(0.02, 0.0, 0.0, 0.0);
  auto points = placed(scan_of_scene(sensor, 2), error);
  const Eigen::Isometry3d corrected = registration.register_scan(points, error * sensor);
  // Twenty points: far below min_matches.
  const auto world = scan_of_scene(sensor, 3);
  std::vector<Eigen::Vector3d> few(world.begin(), world.begin() + 20);
  auto sparse = placed(few, error);
  const Eigen::Isometry3d kept = registration.register_scan(sparse, error * sensor);
  EXPECT_EQ(registration.stats().scans_few_matches, 1u);
  EXPECT_TRUE(kept.isApprox(corrected));
  // The sparse scan still received the previous correction.
  EXPECT_LT(rms_error(sparse, few), 0.006);
}

TEST_F(ScanRegistrationTest, ACorrectionJumpingFartherThanTheStepIsRefused) {
  config.max_step_m = 0.01;
  ASSERT_TRUE(registration.configure(config, 400'000));
  auto first = placed(first_world, Eigen::Isometry3d::Identity());
  registration.register_scan(first, first_sensor);
  const Eigen::Vector3d sensor(1.0, 0.3, 1.5);
  const auto world = scan_of_scene(sensor, 2);
  const Eigen::Isometry3d error = drift(0.04, 0.0, 0.0, 0.0);
  auto points = placed(world, error);
  const std::size_t voxels_before = registration.map_voxels();
  const Eigen::Isometry3d correction = registration.register_scan(points, error * sensor);
  EXPECT_EQ(registration.stats().scans_step_too_large, 1u);
  // Refused scans stay out of the map (the sensor moved 1 m: it would have added voxels).
  EXPECT_EQ(registration.map_voxels(), voxels_before);
  EXPECT_TRUE(correction.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_NEAR(rms_error(points, world), 0.04, 0.001);  // left where the odometry put it
}

TEST_F(ScanRegistrationTest, ResetStartsAnEmptyMapWithNoCorrection) {
  const Eigen::Vector3d sensor(1.0, 0.3, 1.5);
  const Eigen::Isometry3d error = drift(0.02, 0.01, 0.0, 0.1);
  auto points = placed(scan_of_scene(sensor, 2), error);
  registration.register_scan(points, error * sensor);
  ASSERT_FALSE(registration.correction().isApprox(Eigen::Isometry3d::Identity()));
  registration.reset();
  EXPECT_EQ(registration.map_voxels(), 0u);
  EXPECT_TRUE(registration.correction().isApprox(Eigen::Isometry3d::Identity()));
  // The next scan is a payload's first again: kept as placed.
  auto again = placed(scan_of_scene(sensor, 4), error);
  const auto before = again;
  registration.register_scan(again, error * sensor);
  EXPECT_EQ(registration.stats().scans_first, 2u);
  EXPECT_EQ(again.front().x_m, before.front().x_m);
}

TEST(ScanRegistration, AGroundOnlySceneLeavesTheDirectionsItCannotSeeAlone) {
  // A bare flat floor fixes height, roll and pitch, but not x, y or yaw: those must stay.
  PayloadRegistrationConfig config;
  config.max_map_points_per_scan = 1'000'000;
  config.max_step_m = 0.3;
  ScanRegistration registration;
  ASSERT_TRUE(registration.configure(config, 400'000));
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.005);
  const auto floor = [&](const Eigen::Vector3d& sensor) {
    std::vector<Eigen::Vector3d> out;
    for (double x = -10; x <= 10; x += 0.05) {
      for (double y = -10; y <= 10; y += 0.05)
        out.emplace_back(sensor.x() + x, sensor.y() + y, noise(rng));
    }
    return out;
  };
  auto first = placed(floor({0, 0, 1.5}), Eigen::Isometry3d::Identity());
  registration.register_scan(first, {0, 0, 1.5});
  const Eigen::Isometry3d error = drift(0.03, 0.02, 0.015, 0.0);
  auto second = placed(floor({0.5, 0, 1.5}), error);
  const Eigen::Isometry3d c =
      registration.register_scan(second, error * Eigen::Vector3d(0.5, 0, 1.5));
  EXPECT_EQ(registration.stats().scans_registered, 1u)
      << registration.stats().scans_few_matches << " " << registration.stats().scans_step_too_large;
  EXPECT_NEAR(c.translation().z(), -0.015, 0.002);                        // the height is corrected
  EXPECT_LT(std::hypot(c.translation().x(), c.translation().y()), 0.002)  // x, y left alone
      << c.translation().transpose() << " angle " << Eigen::AngleAxisd(c.linear()).angle();
}

TEST(ScanRegistration, ThePointsOfOneLaserRingAreNoPlane) {
  // Rings on a flat floor 1 m apart: each voxel holds a piece of one line, thin across the ring
  // (1 mm of range noise) and a little thicker up and down (4 mm). Such a voxel looks flat, but
  // its "normal" is radial, not up; the planarity test refuses it, so nothing matches.
  std::mt19937 rng(3);
  std::normal_distribution<double> radial(0.0, 0.001), vertical(0.0, 0.004);
  const auto rings = [&](double dx) {
    std::vector<Eigen::Vector3d> out;
    for (double r = 2.0; r <= 11.0; r += 1.0) {
      for (double a = 0; a < 2 * M_PI; a += 0.005 / r) {
        const double rr = r + radial(rng);
        out.emplace_back(dx + rr * std::cos(a), rr * std::sin(a), vertical(rng));
      }
    }
    return out;
  };
  for (const double planarity : {0.05, 0.0}) {
    PayloadRegistrationConfig config;
    config.max_map_points_per_scan = 1'000'000;
    config.min_planarity = planarity;
    ScanRegistration registration;
    ASSERT_TRUE(registration.configure(config, 400'000));
    auto first = placed(rings(0.0), Eigen::Isometry3d::Identity());
    registration.register_scan(first, {0, 0, 1.5});
    auto second = placed(rings(0.0), Eigen::Isometry3d::Identity());
    registration.register_scan(second, {0, 0, 1.5});
    if (planarity > 0) {
      EXPECT_EQ(registration.stats().scans_few_matches, 1u) << "min_planarity " << planarity;
    } else {
      EXPECT_EQ(registration.stats().scans_few_matches, 0u) << "min_planarity " << planarity;
    }
  }
}

TEST_F(ScanRegistrationTest, PointsWithoutCoordinatesAreNeitherMatchedNorMapped) {
  const Eigen::Vector3d sensor(1.0, 0.3, 1.5);
  const auto world = scan_of_scene(sensor, 2);
  const Eigen::Isometry3d error = drift(0.01, 0.0, 0.0, 0.0);
  auto points = placed(world, error);
  for (std::size_t i = 0; i < points.size(); i += 10) points[i].x_m = std::nanf("");
  registration.register_scan(points, error * sensor);
  EXPECT_EQ(registration.stats().scans_registered, 1u);
  EXPECT_TRUE(registration.correction().matrix().allFinite());
  EXPECT_TRUE(std::isnan(points[0].x_m));
  EXPECT_NEAR(points[1].x_m, world[1].x(), 0.004);
}

TEST(ScanRegistration, OffLeavesThePointsWhereTheOdometryPutThem) {
  PayloadRegistrationConfig config;
  config.max_iterations = 0;
  ScanRegistration registration;
  ASSERT_TRUE(registration.configure(config, 1000));
  EXPECT_FALSE(registration.enabled());
  EXPECT_EQ(registration.buffer_bytes(), 0u);
  const Eigen::Vector3d sensor(0.0, 0.0, 1.5);
  for (std::uint32_t k = 0; k < 2; ++k) {
    auto points = placed(scan_of_scene(sensor, k), drift(0.05 * k, 0.0, 0.0, 0.0));
    const auto before = points;
    registration.register_scan(points, sensor);
    EXPECT_EQ(points.back().x_m, before.back().x_m);
  }
}

TEST(ScanRegistration, AMapCapacityThatIsNotAPowerOfTwoIsRefused) {
  PayloadRegistrationConfig config;
  config.map_max_voxels = 100'000;
  ScanRegistration registration;
  const auto status = registration.configure(config, 1000);
  ASSERT_FALSE(status);
  EXPECT_NE(status.error().describe().find("map_max_voxels"), std::string::npos);
}

TEST_F(ScanRegistrationTest, SteadyStateAllocatesNothing) {
  ASSERT_TRUE(alloc_guard::hooks_installed());
  std::vector<std::vector<Point3f>> scans;
  std::vector<Eigen::Vector3d> sensors;
  for (int k = 1; k <= 4; ++k) {
    sensors.emplace_back(0.5 * k, 0.0, 1.5);
    scans.push_back(placed(scan_of_scene(sensors.back(), 10u + static_cast<std::uint32_t>(k)),
                           drift(0.005 * k, 0.0, 0.0, 0.0)));
  }
  const auto allocations = alloc_guard::count_allocations([&] {
    for (std::size_t k = 0; k < scans.size(); ++k) registration.register_scan(scans[k], sensors[k]);
    registration.reset();
  });
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(registration.stats().scans_registered, 4u);
}

}  // namespace
}  // namespace sylva
