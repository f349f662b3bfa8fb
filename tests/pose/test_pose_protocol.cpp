// The pose wire protocol: byte layout of a known datagram, CRC check value, encode -> parse round
// trips, fragmentation and reassembly (out of order, duplicated, abandoned, stale), every bad
// datagram rejected with its reason, and the receiver over UDP and a Unix datagram socket.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "drivers/live/live_sources.hpp"
#include "drivers/net/udp_socket.hpp"
#include "drivers/pose/pose_protocol.hpp"
#include "drivers/pose/pose_receiver.hpp"
#include "drivers/pose/udp_pose_source.hpp"

namespace sylva::pose {
namespace {

using Bytes = std::vector<std::byte>;

StampedPose pose_at(std::int64_t i) {
  StampedPose p;
  p.stamp_ns = 1'700'000'000'000'000'000 + i * 100'000'000;
  p.pose.translation_m = {0.5 * static_cast<double>(i), -1.25 * static_cast<double>(i), 0.125};
  const double a = 0.01 * static_cast<double>(i);
  p.pose.rotation = {std::cos(a), 0.0, 0.0, std::sin(a)};
  return p;
}

std::vector<StampedPose> graph_of(std::size_t n) {
  std::vector<StampedPose> k;
  for (std::size_t i = 0; i < n; ++i) k.push_back(pose_at(static_cast<std::int64_t>(i)));
  return k;
}

std::vector<Bytes> fragments_of(std::uint64_t version, const std::vector<StampedPose>& k,
                                std::uint32_t first_sequence) {
  std::vector<Bytes> out;
  const std::size_t n = fragment_count(k.size());
  for (std::size_t f = 0; f < n; ++f) {
    Bytes b(kMaxDatagramBytes);
    b.resize(encode_graph_fragment(version, k, static_cast<std::uint16_t>(f),
                                   first_sequence + static_cast<std::uint32_t>(f), b));
    out.push_back(b);
  }
  return out;
}

void expect_same(const StampedPose& a, const StampedPose& b) {
  EXPECT_EQ(a.stamp_ns, b.stamp_ns);
  EXPECT_EQ(a.pose.translation_m.x_m, b.pose.translation_m.x_m);
  EXPECT_EQ(a.pose.translation_m.y_m, b.pose.translation_m.y_m);
  EXPECT_EQ(a.pose.translation_m.z_m, b.pose.translation_m.z_m);
  EXPECT_EQ(a.pose.rotation.w, b.pose.rotation.w);
  EXPECT_EQ(a.pose.rotation.z, b.pose.rotation.z);
}

TEST(PoseProtocol, Crc32CheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(crc32(std::as_bytes(std::span(s.data(), s.size()))), 0xCBF43926u);
}

TEST(PoseProtocol, OdometryBytesAsDocumented) {
  StampedPose p;
  p.stamp_ns = 0x0102030405060708;
  p.pose.translation_m = {1.0, 0.0, 0.0};
  std::array<std::byte, kOdometryDatagramBytes> b{};
  ASSERT_EQ(encode_odometry(p, 0xAABBCCDD, b), 84u);
  auto u8 = [&](std::size_t i) { return static_cast<unsigned>(b[i]); };
  EXPECT_EQ(u8(0), 'S');
  EXPECT_EQ(u8(3), 'S');
  EXPECT_EQ(u8(4), 1u);   // version
  EXPECT_EQ(u8(5), 1u);   // odometry
  EXPECT_EQ(u8(8), 64u);  // payload bytes, little endian
  EXPECT_EQ(u8(9), 0u);
  EXPECT_EQ(u8(12), 0xDDu);  // sequence, little endian
  EXPECT_EQ(u8(15), 0xAAu);
  EXPECT_EQ(u8(16), 0x08u);  // stamp, little endian
  EXPECT_EQ(u8(23), 0x01u);
  EXPECT_EQ(u8(24 + 6), 0xF0u);  // x = 1.0 = 0x3FF0000000000000
  EXPECT_EQ(u8(24 + 7), 0x3Fu);
  EXPECT_EQ(u8(48 + 7), 0x3Fu);  // qw = 1.0
  const std::uint32_t crc = crc32(std::span<const std::byte>(b).first(80));
  EXPECT_EQ(u8(80), crc & 0xFFu);
  EXPECT_EQ(u8(83), crc >> 24);
  auto m = parse(b);
  ASSERT_TRUE(m) << m.error().describe();
  EXPECT_EQ(m->type, MessageType::kOdometry);
  EXPECT_EQ(m->sequence, 0xAABBCCDDu);
  expect_same(m->odometry, p);
}

TEST(PoseProtocol, GraphRoundTripInOrderShuffledDuplicated) {
  for (const std::size_t n :
       {std::size_t{0}, std::size_t{1}, std::size_t{21}, std::size_t{22}, std::size_t{1000}}) {
    const auto k = graph_of(n);
    auto frags = fragments_of(7, k, 100);
    EXPECT_EQ(frags.size(), fragment_count(n));
    for (const Bytes& f : frags) EXPECT_LE(f.size(), kMaxDatagramBytes);
    std::mt19937 rng(static_cast<unsigned>(n));
    std::shuffle(frags.begin(), frags.end(), rng);
    frags.insert(frags.begin() + static_cast<std::ptrdiff_t>(frags.size() / 2), frags.front());
    PoseGraphAssembler a(2000);
    int completed = 0;
    for (const Bytes& b : frags) {
      auto m = parse(b);
      ASSERT_TRUE(m) << m.error().describe();
      ASSERT_EQ(m->type, MessageType::kGraphFragment);
      if (a.add(m->fragment)) {
        ++completed;
        EXPECT_EQ(a.graph_version(), 7u);
        ASSERT_EQ(a.keyframes().size(), n);
        for (std::size_t i = 0; i < n; ++i) expect_same(a.keyframes()[i], k[i]);
      }
    }
    EXPECT_EQ(completed, 1) << n << " keyframes";
    EXPECT_EQ(a.counters().duplicate_fragments + a.counters().stale_fragments, 1u);
  }
}

TEST(PoseProtocol, NewerVersionAbandonsAnIncompleteOneAndOlderIsStale) {
  const auto k = graph_of(50);  // 3 fragments
  const auto v1 = fragments_of(1, k, 0), v2 = fragments_of(2, k, 3);
  PoseGraphAssembler a(100);
  auto add = [&](const Bytes& b) { return a.add(parse(b)->fragment); };
  EXPECT_FALSE(add(v1[0]));
  EXPECT_FALSE(add(v2[0]));  // v1 abandoned
  EXPECT_FALSE(add(v1[1]));  // stale
  EXPECT_FALSE(add(v2[1]));
  EXPECT_TRUE(add(v2[2]));
  EXPECT_FALSE(add(v1[2]));  // older than the completed version
  EXPECT_EQ(a.counters().abandoned, 1u);
  EXPECT_EQ(a.counters().stale_fragments, 2u);
  EXPECT_EQ(a.counters().graphs, 1u);
  PoseGraphAssembler small(10);
  EXPECT_FALSE(small.add(parse(v1[0])->fragment));
  EXPECT_EQ(small.counters().too_large, 1u);
}

TEST(PoseProtocol, EveryCorruptionIsRejectedWithItsReason) {
  const auto k = graph_of(30);
  const Bytes good = fragments_of(3, k, 0)[1];
  ASSERT_TRUE(parse(good));
  struct Case {
    std::size_t at;
    std::uint8_t value;
    const char* reason;
  };
  for (const Case& c : {Case{0, 'X', "magic"}, Case{4, 2, "version 2"}, Case{5, 9, "CRC"},
                        Case{100, 0x55, "CRC"}, Case{good.size() - 1, 0, "CRC"}}) {
    Bytes b = good;
    b[c.at] = static_cast<std::byte>(c.value);
    auto m = parse(b);
    ASSERT_FALSE(m) << c.at;
    EXPECT_NE(m.error().describe().find(c.reason), std::string::npos) << m.error().describe();
  }
  // Truncated, and a length field that lies (CRC recomputed, so only the length is wrong).
  EXPECT_FALSE(parse(std::span(good).first(good.size() - 3)));
  EXPECT_FALSE(parse(std::span(good).first(10)));
  Bytes lying = good;
  lying[16 + 20] = std::byte{5};  // keyframes_in_fragment
  const std::size_t body = lying.size() - 4;
  const std::uint32_t crc = crc32(std::span<const std::byte>(lying).first(body));
  for (std::size_t i = 0; i < 4; ++i)
    lying[body + i] = static_cast<std::byte>((crc >> (8 * i)) & 0xFF);
  auto m = parse(lying);
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().describe().find("do not fill"), std::string::npos) << m.error().describe();
}

TEST(PoseProtocol, ParsingAndAssemblingAllocateNothing) {
  const auto k = graph_of(100);
  const auto frags = fragments_of(1, k, 0);
  PoseGraphAssembler a(200);
  int done = 0;
  EXPECT_EQ(alloc_guard::count_allocations([&] {
              for (const Bytes& b : frags) {
                auto m = parse(b);
                if (m && a.add(m->fragment)) ++done;
              }
            }),
            0u);
  EXPECT_EQ(done, 1);
}

TEST(PoseReceiver, CountsLossBadAndUnsupportedDatagrams) {
  PoseReceiverOptions o;
  o.bind_address = "127.0.0.1";
  auto r = PoseReceiver::open(o);
  ASSERT_TRUE(r) << r.error().describe();
  std::vector<Bytes> stream;
  std::array<std::byte, kOdometryDatagramBytes> odo{};
  for (std::uint32_t i = 0; i < 10; ++i) {
    if (i == 4) continue;  // lost
    encode_odometry(pose_at(i), i, odo);
    stream.emplace_back(odo.begin(), odo.end());
  }
  for (const Bytes& f : fragments_of(1, graph_of(45), 10)) stream.push_back(f);  // 3 fragments
  Bytes bad = stream[0];
  bad[20] = std::byte{0x77};  // CRC fails
  stream.push_back(bad);
  Bytes v2 = stream[1];
  v2[4] = std::byte{2};
  stream.push_back(v2);
  auto s = net::UdpSender::open("127.0.0.1", r->port());
  ASSERT_TRUE(s);
  for (const Bytes& b : stream) ASSERT_TRUE(s->send(b));
  std::vector<StampedPose> odometry;
  std::size_t graphs = 0, keyframes = 0;
  for (int i = 0; i < 40 && r->counters().datagrams < stream.size(); ++i) {
    ASSERT_TRUE(r->poll(
        50, [&](const StampedPose& p) { odometry.push_back(p); },
        [&](const PoseGraphUpdate& g) {
          ++graphs;
          keyframes = g.keyframes.size();
        }));
  }
  const PoseReceiverCounters& c = r->counters();
  EXPECT_EQ(c.datagrams, stream.size());
  EXPECT_EQ(c.odometry, 9u);
  EXPECT_EQ(odometry.size(), 9u);
  EXPECT_EQ(c.lost, 1u);
  EXPECT_EQ(c.fragments, 3u);
  EXPECT_EQ(graphs, 1u);
  EXPECT_EQ(keyframes, 45u);
  EXPECT_EQ(c.bad, 1u);
  EXPECT_EQ(c.unsupported, 1u);
  expect_same(odometry[4], pose_at(5));
}

TEST(PoseReceiver, UnixDatagramSocketAndASenderRestart) {
  const std::string path = "/tmp/sylva_test_poses_" + std::to_string(::getpid()) + ".sock";
  PoseReceiverOptions o;
  o.unix_path = path;
  auto r = PoseReceiver::open(o);
  ASSERT_TRUE(r) << r.error().describe();
  auto s = net::UdpSender::open_unix(path);
  ASSERT_TRUE(s) << s.error().describe();
  std::array<std::byte, kOdometryDatagramBytes> odo{};
  std::size_t got = 0;
  auto drain = [&] {
    ASSERT_TRUE(r->poll(
        0, [&](const StampedPose&) { ++got; }, [](const PoseGraphUpdate&) {}));
  };
  // A Unix datagram socket queues only net.unix.max_dgram_qlen (10) datagrams: drain as we go.
  for (std::uint32_t i = 0; i < 200; ++i) {
    encode_odometry(pose_at(i), i, odo);
    ASSERT_TRUE(s->send(odo));
    if (i % 5 == 4) drain();
  }
  for (std::uint32_t i = 0; i < 5; ++i) {  // the sender restarted: its sequence begins at 0
    encode_odometry(pose_at(1000 + i), i, odo);
    ASSERT_TRUE(s->send(odo));
  }
  drain();
  EXPECT_EQ(got, 205u);
  EXPECT_EQ(r->counters().lost, 0u);
  EXPECT_EQ(r->counters().odometry, 205u);
}

// hal::PoseSource: the order of odometry and graph updates is kept across batches.
TEST(UdpPoseSource, BatchesKeepTheOrderOfOdometryAndUpdates) {
  PoseReceiverOptions o;
  o.bind_address = "127.0.0.1";
  auto source = UdpPoseSource::open(o);
  ASSERT_TRUE(source) << source.error().describe();
  auto s = net::UdpSender::open("127.0.0.1", (*source)->port());
  ASSERT_TRUE(s);
  std::uint32_t seq = 0;
  std::array<std::byte, kOdometryDatagramBytes> odo{};
  auto send_odometry = [&](std::int64_t i) {
    encode_odometry(pose_at(i), seq++, odo);
    ASSERT_TRUE(s->send(odo));
  };
  send_odometry(0);
  send_odometry(1);
  for (const Bytes& f : fragments_of(5, graph_of(50), seq)) ASSERT_TRUE(s->send(f));
  seq += 3;
  send_odometry(2);
  Bytes bad(40, std::byte{1});
  ASSERT_TRUE(s->send(bad));
  std::vector<StampedPose> odometry(8), keyframes(40);  // the graph has 50: 10 do not fit
  hal::PoseGraphUpdate graph;
  graph.keyframes = keyframes;
  std::vector<std::string> order;
  for (int i = 0; i < 20 && order.size() < 3; ++i) {
    auto b = (*source)->receive(odometry, graph, 50'000'000);
    ASSERT_TRUE(b) << b.error().describe();
    if (b->odometry_count > 0) order.push_back("odometry x" + std::to_string(b->odometry_count));
    if (b->has_graph) {
      order.push_back("graph " + std::to_string(graph.graph_version));
      EXPECT_EQ(graph.keyframe_count, 40u);
      EXPECT_EQ(graph.truncated_keyframes, 10u);
      expect_same(keyframes[39], pose_at(39));
    }
  }
  ASSERT_EQ(order.size(), 3u);
  EXPECT_EQ(order[0], "odometry x2");
  EXPECT_EQ(order[1], "graph 5");
  EXPECT_EQ(order[2], "odometry x1");
  auto b = (*source)->receive(odometry, graph, 20'000'000);
  ASSERT_TRUE(b);
  const hal::PoseSourceCounters c = (*source)->pose_counters();
  EXPECT_EQ(c.odometry, 3u);
  EXPECT_EQ(c.graph_updates, 1u);
  EXPECT_EQ(c.bad_messages, 1u);
  EXPECT_EQ(c.truncated_updates, 1u);
  EXPECT_EQ((*source)->receiver_counters().lost, 0u);
}

// The live back-ends from the configuration: an ephemeral LiDAR port and a pose Unix socket.
TEST(LiveSources, OpenFromTheConfiguration) {
  DriversConfig c;
  c.lidar.model = LidarModel::kVelodyneVlp16;
  c.lidar.bind_address = "127.0.0.1";
  c.lidar.data_port = 0;
  c.lidar.position_port = 0;  // off: 8308 may be taken (LiveSources.Vlp16PositionPort* bind one)
  c.poses.socket_path = "/tmp/sylva_test_live_" + std::to_string(::getpid()) + ".sock";
  hal::ManualClock clock;
  auto s = live::open_live_sources(c, 1000, clock);
  ASSERT_TRUE(s) << s.error().describe();
  EXPECT_STREQ(s->lidar->sensor_model(), "velodyne_vlp16");
  EXPECT_GT(s->lidar->port(), 0);
  c.lidar.model = LidarModel::kHesaiXt32;
  c.lidar.calibration_file = "/nonexistent.csv";
  auto bad = live::open_live_sources(c, 1000, clock);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().describe().find("/nonexistent.csv"), std::string::npos);
}

// A socket that cannot be bound is an error naming the configuration keys.
TEST(LiveSources, BindErrorsNameTheConfigurationKeys) {
  DriversConfig c;
  c.lidar.bind_address = "127.0.0.1";
  c.lidar.data_port = 0;
  c.poses.bind_address = "127.0.0.1";
  c.poses.udp_port = 0;
  c.poses.socket_path = "/nonexistent-dir/poses.sock";
  hal::ManualClock clock;
  auto bad_pose = live::open_live_sources(c, 1000, clock);
  ASSERT_FALSE(bad_pose);
  EXPECT_NE(bad_pose.error().describe().find("poses.socket_path = \"/nonexistent-dir/poses.sock\""),
            std::string::npos)
      << bad_pose.error().describe();
  // A port already taken: the LiDAR port, then the pose port.
  net::UdpReceiverOptions taken_options;
  taken_options.bind_address = "127.0.0.1";
  taken_options.port = 0;
  auto taken = net::UdpReceiver::open(taken_options);
  ASSERT_TRUE(taken) << taken.error().describe();
  c.lidar.data_port = taken->port();
  auto bad_lidar = live::open_live_sources(c, 1000, clock);
  ASSERT_FALSE(bad_lidar);
  const std::string lidar_text = bad_lidar.error().describe();
  EXPECT_NE(lidar_text.find("lidar.bind_address:lidar.data_port = 127.0.0.1:" +
                            std::to_string(taken->port())),
            std::string::npos)
      << lidar_text;
  EXPECT_NE(lidar_text.find("bind"), std::string::npos) << lidar_text;
  c.lidar.data_port = 0;
  c.poses.udp_port = taken->port();
  auto bad_udp_pose = live::open_live_sources(c, 1000, clock);
  ASSERT_FALSE(bad_udp_pose);
  EXPECT_NE(bad_udp_pose.error().describe().find("poses.bind_address:poses.udp_port = 127.0.0.1:" +
                                                 std::to_string(taken->port())),
            std::string::npos)
      << bad_udp_pose.error().describe();
}

// Scripted sources for IdleEnd: each receive() hands out the next count (packets / odometry).
class ScriptedLidar final : public hal::LidarSource {
 public:
  std::vector<std::size_t> script;
  std::size_t calls = 0;
  Result<std::size_t> receive(std::span<hal::PacketSlot>, StampNs) override {
    const std::size_t n = calls < script.size() ? script[calls] : 0;
    ++calls;
    return n;
  }
  [[nodiscard]] hal::LinkState link_state() const noexcept override { return hal::LinkState::kUp; }
  [[nodiscard]] hal::LidarSourceCounters counters() const noexcept override { return {}; }
  [[nodiscard]] const char* sensor_model() const noexcept override { return "hesai_xt32"; }
};
class ScriptedPoses final : public hal::PoseSource {
 public:
  std::vector<std::size_t> script;
  std::size_t calls = 0;
  Result<hal::PoseBatch> receive(std::span<StampedPose>, hal::PoseGraphUpdate&, StampNs) override {
    hal::PoseBatch b;
    b.odometry_count = calls < script.size() ? script[calls] : 0;
    ++calls;
    return b;
  }
  [[nodiscard]] hal::PoseSourceCounters pose_counters() const noexcept override { return {}; }
};

// The live mission ends after the configured idle time, counted from the last packet or pose and
// only once something has arrived; 0 never ends it.
TEST(LiveSources, IdleEndAfterTheConfiguredQuietTime) {
  hal::ManualClock clock(1'000'000'000);
  ScriptedLidar lidar;
  ScriptedPoses poses;
  lidar.script = {0, 0, 5, 0, 0, 0, 0};
  poses.script = {0, 0, 0, 0, 2, 0, 0};
  live::IdleEnd idle(lidar, poses, clock, 1.5);
  std::vector<hal::PacketSlot> slots(4);
  std::vector<StampedPose> odometry(4);
  hal::PoseGraphUpdate graph;
  const auto step = [&](StampNs advance_ns) {
    clock.advance_ns(advance_ns);
    auto l = idle.lidar().receive(slots, 0);
    EXPECT_TRUE(l);
    auto p = idle.poses().receive(odometry, graph, 0);
    EXPECT_TRUE(p);
    return p && p->ended;
  };
  // Nothing received yet: 10 s of silence do not end it.
  EXPECT_FALSE(step(5'000'000'000));
  EXPECT_FALSE(step(5'000'000'000));
  EXPECT_FALSE(idle.ended());
  EXPECT_FALSE(step(0));              // 5 packets
  EXPECT_FALSE(step(1'000'000'000));  // 1.0 s quiet
  EXPECT_FALSE(step(400'000'000));    // 2 odometry samples after 1.4 s: activity again
  EXPECT_FALSE(step(1'000'000'000));  // 1.0 s after the poses
  EXPECT_EQ(idle.lidar().link_state(), hal::LinkState::kUp);
  EXPECT_FALSE(idle.ended());
  EXPECT_TRUE(step(600'000'000));  // 1.6 s after the poses
  EXPECT_TRUE(idle.ended());
  EXPECT_EQ(idle.lidar().link_state(), hal::LinkState::kEnded);
  // Ended: the wrapped sources are no longer read.
  const std::size_t lidar_calls = lidar.calls;
  auto after = idle.lidar().receive(slots, 0);
  ASSERT_TRUE(after);
  EXPECT_EQ(*after, 0u);
  EXPECT_EQ(lidar.calls, lidar_calls);

  ScriptedLidar lidar2;
  ScriptedPoses poses2;
  lidar2.script = {3};
  live::IdleEnd never(lidar2, poses2, clock, 0.0);
  for (int i = 0; i < 5; ++i) {
    clock.advance_ns(100'000'000'000);
    auto l = never.lidar().receive(slots, 0);
    ASSERT_TRUE(l);
    auto p = never.poses().receive(odometry, graph, 0);
    ASSERT_TRUE(p);
    EXPECT_FALSE(p->ended);
  }
  EXPECT_FALSE(never.ended());
}

}  // namespace
}  // namespace sylva::pose
