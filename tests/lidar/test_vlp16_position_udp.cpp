// VLP-16 position packets on their own port, over loopback: data packets to the data port and
// position packets (good and bad) to the position port through one UdpLidarSource, each counted
// where it belongs; the position socket is only polled, never waited on; the live sources open it
// from lidar.position_port and name the key when it cannot be bound.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "drivers/hal/steady_clock.hpp"
#include "drivers/lidar/udp_lidar_source.hpp"
#include "drivers/lidar/vlp16_encoder.hpp"
#include "drivers/lidar/vlp16_packet.hpp"
#include "drivers/lidar/vlp16_position_receiver.hpp"
#include "drivers/live/live_sources.hpp"
#include "drivers/net/udp_socket.hpp"
#include "tests/lidar/vlp16_position_builder.hpp"

namespace sylva::lidar {
namespace {

using Bytes = std::vector<std::byte>;

std::vector<Bytes> vlp16_packets(std::size_t count) {
  const SensorModel model = vlp16_model();
  Vlp16Encoder encoder(model, ReturnMode::kStrongest);
  LidarColumn column;
  for (std::uint32_t ch = 0; ch < model.channel_count; ++ch) {
    column.range_m[ch][0] = 4.0f + static_cast<float>(ch);
    column.intensity[ch][0] = 80;
  }
  constexpr StampNs kStart = 1'700'000'000'000'000'000;
  std::vector<Bytes> out;
  EncodedPacket packet;
  for (std::size_t k = 0; out.size() < count; ++k) {
    column.stamp_ns = kStart + static_cast<StampNs>(k) * model.column_period_ns;
    column.azimuth_deg = std::fmod(static_cast<double>(k) * model.azimuth_step_deg, 360.0);
    if (encoder.push(column, packet)) out.emplace_back(packet.bytes.begin(), packet.bytes.end());
  }
  return out;
}

// The k-th good position packet: PPS cycling through 0..3, every other fix valid, southern and
// western coordinates (the last one is locked with a valid fix).
Bytes good_position(std::size_t k) {
  const bool valid = k % 2 == 1;
  const std::string rmc = std::string("GPRMC,1200") + (k < 10 ? "0" : "") + std::to_string(k) +
                          "," + (valid ? "A" : "V") +
                          ",3351.5230,S,07036.1200,W,001.5,270.0,211226,,,A";
  return test::position_packet(static_cast<std::uint32_t>(1'000'000 * k),
                               static_cast<std::uint8_t>((k + 3) % 4),
                               test::with_checksum(rmc) + "\r\n");
}

struct Opened {
  std::unique_ptr<UdpLidarSource> source;
  std::uint16_t position_port = 0;
};

Opened open_vlp16_with_position(const hal::Clock& clock) {
  LidarUdpOptions options;
  options.model = vlp16_model();
  options.socket.bind_address = "127.0.0.1";
  options.link_timeout_s = 0.5;
  auto source = UdpLidarSource::open(options, clock);
  EXPECT_TRUE(source) << source.error().describe();
  net::UdpReceiverOptions ps;
  ps.bind_address = "127.0.0.1";
  auto position = Vlp16PositionReceiver::open(ps);
  EXPECT_TRUE(position) << position.error().describe();
  if (!source || !position) return {};
  Opened o;
  o.position_port = (*position)->port();
  (*source)->attach_position_receiver(std::move(*position));
  o.source = std::move(*source);
  return o;
}

TEST(Vlp16PositionUdp, DataAndPositionPacketsAreCountedOnTheirOwnPorts) {
  hal::SteadyClock clock;
  Opened o = open_vlp16_with_position(clock);
  ASSERT_TRUE(o.source);
  ASSERT_NE(o.position_port, o.source->port());
  auto data = net::UdpSender::open("127.0.0.1", o.source->port());
  auto position = net::UdpSender::open("127.0.0.1", o.position_port);
  ASSERT_TRUE(data && position);
  const std::vector<Bytes> packets = vlp16_packets(300);
  constexpr std::size_t kGood = 20;
  // Bad position packets: a wrong checksum (twice), truncated, PPS status 7, oversized, and a
  // data packet sent to the position port.
  Bytes bad_checksum = good_position(3);
  bad_checksum[206 + 20] = static_cast<std::byte>('9');
  Bytes truncated = good_position(4);
  truncated.resize(300);
  Bytes bad_pps = good_position(5);
  bad_pps[202] = std::byte{7};
  Bytes oversized = good_position(6);
  oversized.resize(600, std::byte{0});
  const std::vector<Bytes> bad = {bad_checksum, bad_checksum, truncated,
                                  bad_pps,      oversized,    packets[0]};
  std::size_t good_sent = 0, bad_sent = 0;
  for (std::size_t i = 0; i < packets.size(); ++i) {
    ASSERT_TRUE(data->send(packets[i]));
    if (i % 12 == 5 && good_sent < kGood) {
      ASSERT_TRUE(position->send(good_position(good_sent++)));
    }
    if (i % 50 == 7 && bad_sent < bad.size()) {
      ASSERT_TRUE(position->send(bad[bad_sent++]));
    }
    if (i == 100) {  // a position packet on the data port
      ASSERT_TRUE(data->send(good_position(0)));
    }
  }
  while (good_sent < kGood) ASSERT_TRUE(position->send(good_position(good_sent++)));
  while (bad_sent < bad.size()) ASSERT_TRUE(position->send(bad[bad_sent++]));

  std::vector<hal::PacketSlot> slots(16);
  std::size_t handed = 0;
  const Vlp16PositionReceiver* pr = o.source->position_receiver();
  ASSERT_NE(pr, nullptr);
  for (int i = 0; i < 200; ++i) {
    auto n = o.source->receive(slots, 20'000'000);
    ASSERT_TRUE(n) << n.error().describe();
    for (std::size_t k = 0; k < *n; ++k) {
      EXPECT_EQ(slots[k].size_bytes, kVlp16PacketBytes);
      EXPECT_TRUE(parse_vlp16(slots[k].payload()));
    }
    handed += *n;
    if (handed >= packets.size() && pr->counters().datagrams >= kGood + bad.size() &&
        o.source->driver_counters().datagrams >= packets.size() + 1) {
      break;
    }
  }
  // The data port: every data packet, and the stray position packet as a short datagram.
  EXPECT_EQ(handed, packets.size());
  const LidarDriverCounters& d = o.source->driver_counters();
  EXPECT_EQ(d.datagrams, packets.size() + 1);
  EXPECT_EQ(d.packets, packets.size());
  EXPECT_EQ(d.truncated, 1u);
  EXPECT_EQ(d.lost, 0u);
  EXPECT_EQ(d.kernel_drops, 0u);
  // The position port.
  const Vlp16PositionCounters& c = pr->counters();
  EXPECT_EQ(c.datagrams, kGood + bad.size());
  EXPECT_EQ(c.packets, kGood);
  EXPECT_EQ(c.bad, bad.size());
  EXPECT_EQ(c.with_sentence, kGood);
  EXPECT_EQ(c.valid_fixes, kGood / 2);
  EXPECT_EQ(c.receive_errors, 0u);
  EXPECT_EQ(c.kernel_drops, 0u);
  EXPECT_EQ(c.last_pps, PpsStatus::kLocked);  // (19 + 3) % 4 = 2
  EXPECT_TRUE(c.last_fix_valid);
  ASSERT_TRUE(pr->last_position().has_value());
  const Vlp16Position& last = *pr->last_position();
  EXPECT_EQ(last.timestamp_us, 19'000'000u);
  EXPECT_NEAR(last.nmea.latitude_deg, -(33.0 + 51.523 / 60.0), 1e-9);
  EXPECT_NEAR(last.nmea.longitude_deg, -(70.0 + 36.12 / 60.0), 1e-9);
  EXPECT_NEAR(last.nmea.speed_mps, 1.5 * 1852.0 / 3600.0, 1e-9);
  EXPECT_GT(pr->last_receive_stamp_ns(), 0);
  // The last bad one sent was the data packet.
  EXPECT_NE(pr->last_drop_reason().find("position packet: size 1206 bytes, expected 512"),
            std::string::npos)
      << pr->last_drop_reason();
}

// Position packets never make the data path wait: with the data port silent, a poll
// (timeout 0) returns at once and still takes every queued position packet; a receive with a
// timeout waits on the data socket only.
TEST(Vlp16PositionUdp, ThePositionSocketIsPolledNotWaitedOn) {
  hal::SteadyClock clock;
  Opened o = open_vlp16_with_position(clock);
  ASSERT_TRUE(o.source);
  auto position = net::UdpSender::open("127.0.0.1", o.position_port);
  ASSERT_TRUE(position);
  for (std::size_t k = 0; k < 10; ++k) ASSERT_TRUE(position->send(good_position(k)));
  std::vector<hal::PacketSlot> slots(4);
  const Vlp16PositionReceiver* pr = o.source->position_receiver();
  for (int i = 0; i < 100 && pr->counters().packets < 10; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    auto n = o.source->receive(slots, 0);
    const auto dt = std::chrono::steady_clock::now() - t0;
    ASSERT_TRUE(n);
    EXPECT_EQ(*n, 0u);
    EXPECT_LT(dt, std::chrono::milliseconds(50));
    if (pr->counters().packets < 10) usleep(2000);
  }
  EXPECT_EQ(pr->counters().packets, 10u);
  EXPECT_EQ(o.source->link_state(), hal::LinkState::kUnknown);  // positions are not the data link
  // A receive with a timeout: waits on the data socket (about 30 ms), not longer.
  const auto t0 = std::chrono::steady_clock::now();
  auto n = o.source->receive(slots, 30'000'000);
  const auto dt = std::chrono::steady_clock::now() - t0;
  ASSERT_TRUE(n);
  EXPECT_GE(dt, std::chrono::milliseconds(25));
  EXPECT_LT(dt, std::chrono::milliseconds(500));
  // Steady state: a valid position packet costs no allocation.
  for (std::size_t k = 10; k < 20; ++k) ASSERT_TRUE(position->send(good_position(k % 20)));
  usleep(20'000);
  const auto allocations = alloc_guard::count_allocations([&] {
    for (int i = 0; i < 10 && pr->counters().packets < 20; ++i) (void)o.source->receive(slots, 0);
  });
  EXPECT_EQ(pr->counters().packets, 20u);
  EXPECT_EQ(allocations, 0u);
}

// A port number that was free a moment ago (bound to an ephemeral port, then released).
std::uint16_t free_udp_port() {
  net::UdpReceiverOptions o;
  o.bind_address = "127.0.0.1";
  auto r = net::UdpReceiver::open(o);
  return r ? r->port() : 0;
}

TEST(LiveSources, Vlp16PositionPortFromTheConfiguration) {
  DriversConfig c;
  c.lidar.model = LidarModel::kVelodyneVlp16;
  c.lidar.bind_address = "127.0.0.1";
  c.lidar.data_port = 0;
  c.lidar.position_port = free_udp_port();
  ASSERT_GT(c.lidar.position_port, 0);
  c.poses.socket_path = "/tmp/sylva_test_live_position_" + std::to_string(::getpid()) + ".sock";
  hal::ManualClock clock;
  {
    auto s = live::open_live_sources(c, 1000, clock);
    ASSERT_TRUE(s) << s.error().describe();
    ASSERT_NE(s->lidar->position_receiver(), nullptr);
    EXPECT_EQ(s->lidar->position_receiver()->port(), c.lidar.position_port);
    EXPECT_NE(s->description.find("(velodyne_vlp16), position udp 127.0.0.1:" +
                                  std::to_string(c.lidar.position_port) + ", poses"),
              std::string::npos)
        << s->description;
    // Sent to the configured port, counted by the live source.
    auto sender =
        net::UdpSender::open("127.0.0.1", static_cast<std::uint16_t>(c.lidar.position_port));
    ASSERT_TRUE(sender);
    ASSERT_TRUE(sender->send(good_position(1)));
    std::vector<hal::PacketSlot> slots(2);
    for (int i = 0; i < 100 && s->lidar->position_receiver()->counters().packets == 0; ++i) {
      ASSERT_TRUE(s->lidar->receive(slots, 5'000'000));
    }
    EXPECT_EQ(s->lidar->position_receiver()->counters().packets, 1u);
    EXPECT_TRUE(s->lidar->position_receiver()->counters().last_fix_valid);
  }
  {  // 0 = off
    DriversConfig off = c;
    off.lidar.position_port = 0;
    auto s = live::open_live_sources(off, 1000, clock);
    ASSERT_TRUE(s) << s.error().describe();
    EXPECT_EQ(s->lidar->position_receiver(), nullptr);
    EXPECT_EQ(s->description.find("position udp"), std::string::npos);
  }
  {  // the XT32 has no position packets
    DriversConfig xt = c;
    xt.lidar.model = LidarModel::kHesaiXt32;
    auto s = live::open_live_sources(xt, 1000, clock);
    ASSERT_TRUE(s) << s.error().describe();
    EXPECT_EQ(s->lidar->position_receiver(), nullptr);
  }
}

TEST(LiveSources, Vlp16PositionPortBindErrorNamesTheKey) {
  net::UdpReceiverOptions taken_options;
  taken_options.bind_address = "127.0.0.1";
  auto taken = net::UdpReceiver::open(taken_options);
  ASSERT_TRUE(taken) << taken.error().describe();
  DriversConfig c;
  c.lidar.model = LidarModel::kVelodyneVlp16;
  c.lidar.bind_address = "127.0.0.1";
  c.lidar.data_port = 0;
  c.lidar.position_port = taken->port();
  c.poses.socket_path =
      "/tmp/sylva_test_live_position_bind_" + std::to_string(::getpid()) + ".sock";
  hal::ManualClock clock;
  auto bad = live::open_live_sources(c, 1000, clock);
  ASSERT_FALSE(bad);
  const std::string text = bad.error().describe();
  EXPECT_NE(text.find("lidar.bind_address:lidar.position_port = 127.0.0.1:" +
                      std::to_string(taken->port())),
            std::string::npos)
      << text;
}

}  // namespace
}  // namespace sylva::lidar
