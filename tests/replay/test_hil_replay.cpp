// Hardware-in-the-loop replay over loopback: a simulated recording of the `small` scenario sent
// by replay::send_recording at 1x and 4x through real UDP sockets into the live drivers
// (LidarUdpDriver, PoseReceiver) gives exactly the revolutions, odometry and pose-graph updates of
// decoding the recording directly; at 1x no packet is lost.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <variant>

#include "drivers/hal/steady_clock.hpp"
#include "drivers/lidar/lidar_udp.hpp"
#include "drivers/lidar/revolution_assembler.hpp"
#include "drivers/mcap/recording.hpp"
#include "drivers/pose/pose_receiver.hpp"
#include "drivers/replay/packet_replay.hpp"
#include "drivers/sim/recording_sim.hpp"
#include "drivers/sim/scenario.hpp"
#include "drivers/sim/world.hpp"

namespace sylva::replay {
namespace {

constexpr double kSeconds = 2.5;

// What a consumer sees of a stream: every revolution's points (exactly), odometry, graphs.
struct Seen {
  std::vector<std::vector<LidarPoint>> scans;
  std::vector<StampNs> scan_stamps;
  std::vector<StampedPose> odometry;
  std::vector<std::pair<std::uint64_t, std::size_t>> graphs;
  std::uint64_t packets = 0;
};

void expect_same(const Seen& a, const Seen& b, const char* what) {
  EXPECT_EQ(a.packets, b.packets) << what;
  ASSERT_EQ(a.scans.size(), b.scans.size()) << what;
  for (std::size_t i = 0; i < a.scans.size(); ++i) {
    ASSERT_EQ(a.scans[i].size(), b.scans[i].size()) << what << " scan " << i;
    EXPECT_EQ(a.scan_stamps[i], b.scan_stamps[i]) << what << " scan " << i;
    for (std::size_t k = 0; k < a.scans[i].size(); ++k) {
      const LidarPoint& p = a.scans[i][k];
      const LidarPoint& q = b.scans[i][k];
      ASSERT_TRUE(p.x_m == q.x_m && p.y_m == q.y_m && p.z_m == q.z_m &&
                  p.time_offset_ns == q.time_offset_ns && p.intensity == q.intensity)
          << what << " scan " << i << " point " << k;
    }
  }
  ASSERT_EQ(a.odometry.size(), b.odometry.size()) << what;
  for (std::size_t i = 0; i < a.odometry.size(); ++i) {
    EXPECT_EQ(a.odometry[i].stamp_ns, b.odometry[i].stamp_ns);
    EXPECT_EQ(a.odometry[i].pose.translation_m.x_m, b.odometry[i].pose.translation_m.x_m);
  }
  EXPECT_EQ(a.graphs, b.graphs) << what;
}

class HilReplay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto sc = sim::load_scenario(std::string(SYLVA_SOURCE_DIR) + "/config/scenarios/small.toml");
    ASSERT_TRUE(sc) << sc.error().describe();
    auto world = sim::build_world(*sc);
    ASSERT_TRUE(world) << world.error().describe();
    dir_ =
        (std::filesystem::temp_directory_path() / ("sylva_test_hil_" + std::to_string(::getpid())))
            .string();
    std::filesystem::remove_all(dir_);
    sim::RecordingOptions o;
    o.model = lidar::xt32_nominal_model();
    o.duration_s = kSeconds;
    o.threads = 2;
    o.scenario_toml = "name = \"small\"\n";
    auto summary = sim::write_simulated_recording(**world, *sc, o, dir_);
    ASSERT_TRUE(summary) << summary.error().describe();
    std::printf("small scenario, %.1f s: %llu packets, %llu odometry, %llu graph updates\n",
                kSeconds, static_cast<unsigned long long>(summary->packets),
                static_cast<unsigned long long>(summary->odometry),
                static_cast<unsigned long long>(summary->pose_graph_updates));
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }
  static std::string recording() { return dir_ + "/recording.mcap"; }
  static inline std::string dir_;
};

lidar::RevolutionAssembler make_assembler() {
  return lidar::RevolutionAssembler(2001 * 32 * 2 + 4096);
}

auto scan_collector(Seen& seen) {
  return [&seen](const lidar::Scan& s) {
    seen.scans.push_back(s.points);
    seen.scan_stamps.push_back(s.header.stamp_ns);
  };
}

// The reference: the recording decoded directly (the same decoder and assembler).
Seen decode_directly(const std::string& path) {
  Seen seen;
  recording::RecordingReader reader;
  EXPECT_TRUE(reader.open(path));
  lidar::LidarPacketDecoder decoder(lidar::xt32_nominal_model(), lidar::DecodeOptions{});
  auto assembler = make_assembler();
  for (;;) {
    auto next = reader.next();
    EXPECT_TRUE(next);
    if (!next || !next->has_value()) break;
    if (const auto* p = std::get_if<recording::LidarPacketMessage>(&**next)) {
      if (const lidar::PacketPoints* points = decoder.decode(p->payload, false, p->stamp_ns)) {
        ++seen.packets;
        assembler.add(*points, scan_collector(seen));
      }
    } else if (const auto* o = std::get_if<recording::OdometryMessage>(&**next)) {
      seen.odometry.push_back(o->pose);
    } else if (const auto* g = std::get_if<recording::PoseGraphMessage>(&**next)) {
      seen.graphs.emplace_back(g->graph_version, g->keyframes.size());
    }
  }
  assembler.flush(scan_collector(seen));
  return seen;
}

TEST_F(HilReplay, SocketsGiveWhatTheRecordingHoldsAt1xAnd4x) {
  const Seen reference = decode_directly(recording());
  ASSERT_GT(reference.packets, 1000u);
  ASSERT_GE(reference.scans.size(), 20u);
  for (const double speed : {1.0, 4.0}) {
    hal::SteadyClock clock;
    lidar::LidarUdpOptions lo;
    lo.model = lidar::xt32_nominal_model();
    lo.socket.bind_address = "127.0.0.1";
    // Room for the whole recording (12,500 datagrams, ~30 MB of kernel buffers), so a receiver
    // slowed by sanitizers still gets every packet when SO_RCVBUFFORCE is permitted.
    lo.socket.receive_buffer_bytes = 64 * 1024 * 1024;
    auto lidar_driver = lidar::LidarUdpDriver::open(lo, clock);
    ASSERT_TRUE(lidar_driver) << lidar_driver.error().describe();
    pose::PoseReceiverOptions po;
    po.bind_address = "127.0.0.1";
    auto poses = pose::PoseReceiver::open(po);
    ASSERT_TRUE(poses) << poses.error().describe();

    ReplayTargets targets;
    targets.lidar_port = lidar_driver->port();
    targets.pose_port = poses->port();
    ReplaySendOptions options;
    options.speed = speed;
    std::atomic<bool> done{false};
    Result<ReplaySendReport> report = fail(ErrorCode::kInternal, "not run");
    std::thread sender([&] {
      hal::SteadyClock send_clock;
      report = send_recording(recording(), targets, options, send_clock);
      done = true;
    });
    Seen seen;
    auto assembler = make_assembler();
    int idle = 0;
    while (idle < 3) {
      auto got = lidar_driver->poll(20, [&](const lidar::PacketPoints& p, const net::Datagram&) {
        ++seen.packets;
        assembler.add(p, scan_collector(seen));
      });
      ASSERT_TRUE(got) << got.error().describe();
      auto pg = poses->poll(
          0, [&](const StampedPose& p) { seen.odometry.push_back(p); },
          [&](const pose::PoseGraphUpdate& g) {
            seen.graphs.emplace_back(g.graph_version, g.keyframes.size());
          });
      ASSERT_TRUE(pg);
      idle = done.load() && *got == 0 && *pg == 0 ? idle + 1 : 0;
    }
    sender.join();
    assembler.flush(scan_collector(seen));
    ASSERT_TRUE(report) << report.error().describe();
    const lidar::LidarDriverCounters& c = lidar_driver->counters();
    std::printf(
        "%.0fx: %llu packets sent in %.2f s (recorded %.2f s), latest send %.2f ms late; "
        "received %llu, lost %llu, kernel drops %llu; %zu scans, %zu odometry, %zu graphs\n",
        speed, static_cast<unsigned long long>(report->packets), report->wall_s, report->recorded_s,
        report->max_late_ms, static_cast<unsigned long long>(c.datagrams),
        static_cast<unsigned long long>(c.lost), static_cast<unsigned long long>(c.kernel_drops),
        seen.scans.size(), seen.odometry.size(), seen.graphs.size());
    EXPECT_EQ(report->packets, reference.packets);
    // Every packet sent is accounted for: received, or dropped by the kernel (counted).
    EXPECT_EQ(c.datagrams + c.kernel_drops, report->packets);
    EXPECT_EQ(c.reordered + c.corrupt + c.truncated, 0u);
    if (speed == 1.0) {
      EXPECT_EQ(c.lost, 0u);
      EXPECT_EQ(c.kernel_drops, 0u);
      EXPECT_EQ(poses->counters().lost, 0u);
    } else if (c.kernel_drops > 0) {
      // A receiver slower than 4x (a sanitizer build on a loaded machine) loses packets, counted;
      // then the revolutions cannot be compared. The release build keeps up (docs/DRIVERS.md).
      std::printf("4x: the receiver did not keep up (%llu kernel drops): comparison skipped\n",
                  static_cast<unsigned long long>(c.kernel_drops));
      continue;
    }
    expect_same(seen, reference, speed == 1.0 ? "1x" : "4x");
  }
}

}  // namespace
}  // namespace sylva::replay
