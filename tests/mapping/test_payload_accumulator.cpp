// PayloadAccumulator: deskew, path-based cut, centre stamp, frames, crop, counted drops.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "core/geometry/pose_math.hpp"
#include "core/mapping/payload_accumulator.hpp"

namespace sylva {
namespace {

constexpr StampNs kMs = 1'000'000;

/// A pass-through sink standing in for the voxel filter.
class CollectSink final : public PointSink {
 public:
  explicit CollectSink(std::size_t capacity) : points_(capacity) {}
  std::size_t add(std::span<const Point3f> points) override {
    std::size_t refused = 0;
    for (const Point3f& p : points) refused += points_.try_push_back(p) ? 0 : 1;
    return refused;
  }
  void finish(FixedVector<Point3f>& out) override {
    out.clear();
    for (const Point3f& p : points_) (void)out.try_push_back(p);
    points_.clear();
  }

 private:
  FixedVector<Point3f> points_;
};

/// The sensor walks along +x at 1 m/s, yawing slowly, 1.5 m above ground.
Pose true_pose(StampNs t) {
  const double s = to_seconds(t);
  const double yaw = 0.02 * s;
  return Pose{{1000.0 + s, 2000.0 + 0.1 * std::sin(s), 1.5},
              {std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)}};
}

/// World landmarks: poles every 2 m along the walk, 4 m to the side.
std::vector<Eigen::Vector3d> landmarks() {
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < 16; ++i) {
    for (int k = 0; k < 10; ++k) out.emplace_back(1000.0 + 2.0 * i, 2004.0, 0.2 * k);
  }
  return out;
}

/// One revolution starting at t0: each landmark observed at its own firing time.
std::vector<LidarPoint> scan_at(StampNs t0, const std::vector<Eigen::Vector3d>& world) {
  std::vector<LidarPoint> pts;
  for (std::size_t i = 0; i < world.size(); ++i) {
    const auto offset = static_cast<std::int32_t>((i * 100 * kMs) / world.size());
    const Eigen::Vector3d s = to_isometry(true_pose(t0 + offset)).inverse() * world[i];
    LidarPoint p;
    p.x_m = static_cast<float>(s.x());
    p.y_m = static_cast<float>(s.y());
    p.z_m = static_cast<float>(s.z());
    p.time_offset_ns = offset;
    pts.push_back(p);
  }
  return pts;
}

class AccumulatorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    PayloadConfig config;
    ASSERT_TRUE(accumulator.configure(config, 10'000, 500'000, 10'000));
  }
  void feed_until(StampNs end) {
    for (; odom_t <= end + 200 * kMs; odom_t += 10 * kMs)
      accumulator.add_odometry({odom_t, true_pose(odom_t)});
    for (; scan_t + 100 * kMs <= end; scan_t += 100 * kMs) {
      const auto pts = scan_at(scan_t, world);
      accumulator.add_scan(ScanHeader{scan_t, 0, static_cast<std::uint32_t>(pts.size()), 0}, pts,
                           sink);
    }
  }
  PayloadAccumulator accumulator;
  CollectSink sink{500'000};
  std::vector<Eigen::Vector3d> world = landmarks();
  StampNs odom_t = 0;
  StampNs scan_t = 0;
};

TEST_F(AccumulatorTest, CutsAfterTwentyMetresWithTheCentreStamp) {
  feed_until(19'000 * kMs);
  EXPECT_FALSE(accumulator.payload_complete());
  feed_until(20'400 * kMs);
  ASSERT_TRUE(accumulator.payload_complete());
  auto payload = accumulator.finish(sink);
  ASSERT_TRUE(payload);
  EXPECT_NEAR(payload->path_length_m, 20.0, 0.6);
  EXPECT_NEAR(to_seconds(payload->stamp_ns), 10.0, 0.4);
  EXPECT_GE(payload->path.size(), 20u);
  EXPECT_NEAR(payload->path.front().x_m, -10.0, 0.6);  // behind the centre sensor
}

TEST_F(AccumulatorTest, DeskewedPointsLandOnTheWorldWithinAMillimetre) {
  feed_until(20'400 * kMs);
  auto payload = accumulator.finish(sink);
  ASSERT_TRUE(payload);
  ASSERT_GT(payload->points.size(), 1000u);
  const Eigen::Isometry3d centre = to_isometry(true_pose(payload->stamp_ns));
  double worst = 0;
  for (const Point3f& p : payload->points) {
    const Eigen::Vector3d w = centre * Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
    double best = std::numeric_limits<double>::infinity();
    for (const auto& l : world) best = std::min(best, (w - l).norm());
    worst = std::max(worst, best);
  }
  EXPECT_LT(worst, 0.001);
  for (const Point3f& p : payload->points) {
    EXPECT_LE(std::sqrt(p.x_m * p.x_m + p.y_m * p.y_m + p.z_m * p.z_m), 20.0f + 1e-4f);
  }
}

TEST_F(AccumulatorTest, WithoutDeskewTheErrorWouldBeCentimetres) {
  // The same scans treated as if every point were fired at the scan stamp: the check above is
  // therefore sensitive to deskewing (a moving sensor covers 10 cm per revolution).
  const auto pts = scan_at(5'000 * kMs, world);
  const Eigen::Isometry3d at_stamp = to_isometry(true_pose(5'000 * kMs));
  double worst = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d w = at_stamp * Eigen::Vector3d(pts[i].x_m, pts[i].y_m, pts[i].z_m);
    worst = std::max(worst, (w - world[i]).norm());
  }
  EXPECT_GT(worst, 0.05);
}

TEST_F(AccumulatorTest, FinishingIntoASlotGivesTheSamePayloadAsIntoItsOwnBuffer) {
  // A second accumulator fed the same scans, configured without a payload buffer of its own,
  // finishes into a buffer it is given (the daemon's payload slot): the same points, path and
  // stamps, payload after payload, and 500'000 points fewer reserved.
  PayloadAccumulator other;
  ASSERT_TRUE(other.configure(PayloadConfig{}, 10'000, 500'000, 10'000,
                              PayloadAccumulator::PayloadBuffer::kCallerSupplied));
  EXPECT_FALSE(other.has_own_payload_buffer());
  EXPECT_TRUE(accumulator.has_own_payload_buffer());
  EXPECT_EQ(other.payload_capacity(), accumulator.payload_capacity());
  EXPECT_EQ(accumulator.buffer_bytes() - other.buffer_bytes(), 500'000 * sizeof(Point3f));
  CollectSink other_sink{500'000};
  FixedVector<Point3f> slot(other.payload_capacity());
  ASSERT_TRUE(slot.try_push_back({1.0f, 2.0f, 3.0f}));  // cleared by finish()
  StampNs t = 0;
  for (int payload = 0; payload < 2; ++payload) {
    const StampNs end = (payload + 1) * 20'400 * kMs;
    for (; odom_t <= end + 200 * kMs; odom_t += 10 * kMs) {
      accumulator.add_odometry({odom_t, true_pose(odom_t)});
      other.add_odometry({odom_t, true_pose(odom_t)});
    }
    for (; t + 100 * kMs <= end; t += 100 * kMs) {
      const auto pts = scan_at(t, world);
      const ScanHeader header{t, 0, static_cast<std::uint32_t>(pts.size()), 0};
      accumulator.add_scan(header, pts, sink);
      other.add_scan(header, pts, other_sink);
    }
    const auto own = accumulator.finish(sink);
    // Without a buffer of its own it finishes only into one it is given; the payload stays open.
    EXPECT_FALSE(other.finish(other_sink).has_value());
    const auto into = other.finish(other_sink, slot);
    ASSERT_TRUE(own && into) << "payload " << payload;
    EXPECT_EQ(into->points.data(), slot.data());
    EXPECT_EQ(into->stamp_ns, own->stamp_ns);
    EXPECT_EQ(into->first_stamp_ns, own->first_stamp_ns);
    EXPECT_EQ(into->last_stamp_ns, own->last_stamp_ns);
    ASSERT_GT(own->points.size(), 1000u);
    ASSERT_EQ(into->points.size(), own->points.size());
    for (std::size_t i = 0; i < own->points.size(); ++i) {
      ASSERT_EQ(into->points[i].x_m, own->points[i].x_m) << i;
      ASSERT_EQ(into->points[i].y_m, own->points[i].y_m) << i;
      ASSERT_EQ(into->points[i].z_m, own->points[i].z_m) << i;
    }
    ASSERT_EQ(into->path.size(), own->path.size());
    for (std::size_t i = 0; i < own->path.size(); ++i)
      EXPECT_EQ(into->path[i].x_m, own->path[i].x_m);
  }
  EXPECT_EQ(other.stats().dropped_crop, accumulator.stats().dropped_crop);
}

TEST_F(AccumulatorTest, BadPointsAreCountedNotKept) {
  for (; odom_t <= 1'000 * kMs; odom_t += 10 * kMs)
    accumulator.add_odometry({odom_t, true_pose(odom_t)});
  std::vector<LidarPoint> pts(4);
  pts[0].x_m = std::numeric_limits<float>::quiet_NaN();
  pts[1].x_m = 0.1f;   // closer than min_range_m
  pts[2].x_m = 50.0f;  // beyond range_crop_m
  pts[3].x_m = 5.0f;   // fine, but fired after the last odometry pose
  pts[3].time_offset_ns = 0;
  accumulator.add_scan(ScanHeader{2'000 * kMs, 0, 4, 0}, pts, sink);
  const AccumulatorStats& s = accumulator.stats();
  EXPECT_EQ(s.points_in, 4u);
  EXPECT_EQ(s.dropped_non_finite, 1u);
  EXPECT_EQ(s.dropped_min_range, 1u);
  EXPECT_EQ(s.dropped_max_range, 1u);
  EXPECT_EQ(s.dropped_no_odometry, 1u);
}

TEST_F(AccumulatorTest, SteadyStateAllocatesNothing) {
  std::vector<std::vector<LidarPoint>> scans;
  for (StampNs t = 0; t < 22'000 * kMs; t += 100 * kMs) scans.push_back(scan_at(t, world));
  const auto allocations = alloc_guard::count_allocations([&] {
    StampNs st = 0;
    for (StampNs t = 0; t <= 22'200 * kMs; t += 10 * kMs)
      accumulator.add_odometry({t, true_pose(t)});
    for (const auto& pts : scans) {
      accumulator.add_scan(ScanHeader{st, 0, static_cast<std::uint32_t>(pts.size()), 0}, pts, sink);
      st += 100 * kMs;
      if (accumulator.payload_complete()) (void)accumulator.finish(sink);
    }
  });
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(accumulator.stats().payloads, 1u);
}

/// A plot with ground and eight poles, and an odometry that drifts 1 cm per metre sideways and
/// 0.3 cm per metre up: the payload's poles are smeared by the drift unless the scans are
/// registered (ScanRegistration inside the accumulator).
class DriftingOdometryTest : public ::testing::Test {
 protected:
  static constexpr double kPoleRadius = 0.15;
  static Eigen::Vector3d pole(int i) { return {1000.0 + 1.5 * i, i % 2 == 0 ? 2003.0 : 1996.5, 0}; }
  static double ground(double x, double y) {
    return 0.3 * std::sin(x / 3.0) + 0.2 * std::cos(y / 4.0);
  }
  static Pose truth(StampNs t) {
    const double s = to_seconds(t);
    return Pose{{1000.0 + s, 2000.0, 1.5}, {1, 0, 0, 0}};
  }
  static Pose odometry(StampNs t) {
    Pose p = truth(t);
    const double walked = to_seconds(t);
    p.translation_m.y_m += 0.01 * walked;
    p.translation_m.z_m += 0.003 * walked;
    return p;
  }
  /// One revolution's returns: like a scanner's, a fresh sample of the surfaces each time (the
  /// ground every ~0.2 m, the poles every ~2-3 cm), with 3 mm of noise.
  std::vector<Eigen::Vector3d> sample_world(std::uint32_t seed) const {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> jitter(-0.5, 0.5);
    std::normal_distribution<double> noise(0.0, 0.003);
    std::vector<Eigen::Vector3d> out;
    for (double x = 985.0; x <= 1025.0; x += 0.2) {
      for (double y = 1985.0; y <= 2015.0; y += 0.2) {
        const double px = x + 0.2 * jitter(rng), py = y + 0.2 * jitter(rng);
        out.emplace_back(px, py, ground(px, py) + noise(rng));
      }
    }
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d c = pole(i);
      for (double z = 0; z < 4.0; z += 0.03) {
        for (double a = 0; a < 2 * M_PI; a += 0.02 / kPoleRadius) {
          const double pa = a + 0.02 / kPoleRadius * jitter(rng);
          const double r = kPoleRadius + noise(rng);
          out.emplace_back(c.x() + r * std::cos(pa), c.y() + r * std::sin(pa),
                           ground(c.x(), c.y()) + z + 0.03 * jitter(rng));
        }
      }
    }
    return out;
  }
  /// The RMS distance of the payload's pole points from the true pole surfaces (centre frame).
  double pole_rms(bool registered) {
    PayloadConfig config;
    config.path_length_m = 10.0;
    config.range_crop_m = 12.0;
    config.registration.max_iterations = registered ? 8 : 0;
    PayloadAccumulator accumulator;
    EXPECT_TRUE(accumulator.configure(config, 200'000, 4'000'000, 10'000));
    CollectSink sink(4'000'000);
    for (StampNs t = 0; t <= 11'000 * kMs; t += 10 * kMs)
      accumulator.add_odometry({t, odometry(t)});
    std::vector<LidarPoint> scan;
    for (StampNs t = 0; t + 100 * kMs <= 10'500 * kMs && !accumulator.payload_complete();
         t += 100 * kMs) {
      scan.clear();
      const Eigen::Isometry3d sensor_from_world = to_isometry(truth(t + 50 * kMs)).inverse();
      const auto world = sample_world(static_cast<std::uint32_t>(t / kMs));
      for (std::size_t i = 0; i < world.size(); ++i) {
        const Eigen::Vector3d s = sensor_from_world * world[i];
        if (s.norm() > 12.0) continue;
        LidarPoint p;
        p.x_m = static_cast<float>(s.x());
        p.y_m = static_cast<float>(s.y());
        p.z_m = static_cast<float>(s.z());
        p.time_offset_ns = 50 * kMs;  // the sensor stands still within a revolution here
        scan.push_back(p);
      }
      accumulator.add_scan(ScanHeader{t, 0, static_cast<std::uint32_t>(scan.size()), 0}, scan,
                           sink);
    }
    EXPECT_TRUE(accumulator.payload_complete());
    auto payload = accumulator.finish(sink);
    EXPECT_TRUE(payload);
    if (!payload) return 0.0;
    const Eigen::Isometry3d centre = to_isometry(truth(payload->stamp_ns));
    double sum = 0;
    std::size_t n = 0;
    for (const Point3f& p : payload->points) {
      const Eigen::Vector3d w = centre * Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
      for (int i = 0; i < 8; ++i) {
        const double d = std::hypot(w.x() - pole(i).x(), w.y() - pole(i).y());
        if (d < 0.4 && w.z() > ground(pole(i).x(), pole(i).y()) + 0.5) {
          sum += (d - kPoleRadius) * (d - kPoleRadius);
          ++n;
        }
      }
    }
    EXPECT_GT(n, 10'000u);
    return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
  }
};

TEST_F(DriftingOdometryTest, RegisteredScansKeepThePolesSharp) {
  const double odometry_only = pole_rms(false);
  const double registered = pole_rms(true);
  // 10 cm of sideways drift over the payload: +-5 cm about the centre, which smears the poles'
  // surfaces by about 1.8 cm RMS with the odometry alone. Registered, what is left is mostly the
  // surfaces' own 3 mm of noise.
  EXPECT_GT(odometry_only, 0.015);
  EXPECT_LT(registered, 0.008) << "odometry only: " << odometry_only;
  EXPECT_LT(registered, odometry_only / 3.0);
  std::printf("pole surface RMS: odometry only %.4f m, registered %.4f m\n", odometry_only,
              registered);
}

}  // namespace
}  // namespace sylva
