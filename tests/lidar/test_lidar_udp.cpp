// The LiDAR socket driver: sequence accounting (SequenceTracker), the decoder's drop counters on
// the real captures and on deliberately damaged streams, and the UDP driver over loopback at the
// sensors' real packet rates with drops, reorders, truncations, corruptions and duplicates each
// counted exactly, plus link lost / regained.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "drivers/hal/steady_clock.hpp"
#include "drivers/lidar/lidar_udp.hpp"
#include "drivers/lidar/packet_tracker.hpp"
#include "drivers/lidar/pcap.hpp"
#include "drivers/lidar/revolution_assembler.hpp"
#include "drivers/lidar/udp_lidar_source.hpp"
#include "drivers/lidar/vlp16_encoder.hpp"
#include "drivers/lidar/vlp16_packet.hpp"
#include "drivers/lidar/xt32_encoder.hpp"
#include "drivers/lidar/xt32_packet.hpp"
#include "drivers/net/udp_socket.hpp"
#include "tests/lidar/lidar_test_util.hpp"

namespace sylva::lidar {
namespace {

using Bytes = std::vector<std::byte>;

TEST(SequenceTracker, CountsGapsSwapsDuplicatesStaleAndResets) {
  SequenceTracker t(1000);
  for (std::int64_t s : {10, 11, 12}) EXPECT_EQ(t.observe(s), SequenceVerdict::kInOrder);
  EXPECT_EQ(t.observe(15), SequenceVerdict::kAfterGap);  // 13, 14 missing
  EXPECT_EQ(t.counters().lost, 2u);
  EXPECT_EQ(t.observe(13), SequenceVerdict::kReordered);  // fills one gap
  EXPECT_EQ(t.counters().lost, 1u);
  EXPECT_EQ(t.observe(13), SequenceVerdict::kDuplicate);  // not twice
  EXPECT_EQ(t.observe(15), SequenceVerdict::kDuplicate);
  EXPECT_EQ(t.observe(16), SequenceVerdict::kInOrder);
  EXPECT_EQ(t.observe(14), SequenceVerdict::kReordered);
  EXPECT_EQ(t.counters().lost, 0u);
  EXPECT_EQ(t.counters().reordered, 2u);
  EXPECT_EQ(t.counters().duplicates, 2u);
  for (std::int64_t s = 17; s < 200; ++s) t.observe(s);
  EXPECT_EQ(t.observe(100), SequenceVerdict::kStale);  // 99 behind: outside the window
  EXPECT_EQ(t.observe(5000), SequenceVerdict::kReset);
  EXPECT_EQ(t.observe(5001), SequenceVerdict::kInOrder);
  EXPECT_EQ(t.counters().lost, 0u);
  EXPECT_EQ(t.counters().stale, 1u);
  EXPECT_EQ(t.counters().resets, 1u);
  // A gap wider than the window: all counted lost, the early ones no longer recoverable.
  EXPECT_EQ(t.observe(5101), SequenceVerdict::kAfterGap);
  EXPECT_EQ(t.counters().lost, 99u);
  EXPECT_EQ(t.observe(5100), SequenceVerdict::kReordered);
  EXPECT_EQ(t.observe(5002), SequenceVerdict::kStale);
  EXPECT_EQ(t.counters().lost, 98u);
}

TEST(SequenceTracker, UnwrapsThe32BitWireSequence) {
  SequenceUnwrapper u;
  SequenceTracker t;
  std::uint32_t wire = 0xFFFFFFFDu;
  for (int i = 0; i < 6; ++i) EXPECT_NE(t.observe(u.unwrap(wire++)), SequenceVerdict::kReset);
  EXPECT_EQ(t.counters().in_order, 6u);
  EXPECT_EQ(t.counters().lost, 0u);
}

TEST(SequenceTracker, Vlp16TimeSequenceAcrossTheHour) {
  Vlp16VirtualSequence v;
  bool restarted = false;
  constexpr std::int64_t kHourNs = 3'600'000'000'000;
  const std::int64_t start_ns = kHourNs - 3 * 663'552;  // three dual packets before the hour
  for (int i = 0; i < 8; ++i) {
    const std::int64_t t_ns = (start_ns + i * 663'552) % kHourNs;
    const auto wire = static_cast<std::uint32_t>(t_ns / 1000);  // the sensor's whole us
    EXPECT_EQ(v.next(wire, true, restarted), i);
    EXPECT_EQ(restarted, i == 0);
  }
  v.next(1000, false, restarted);  // return mode changed: a new series
  EXPECT_TRUE(restarted);
}

// Packets of a sensor spinning at 10 Hz with a few constant returns: `count` packets.
std::vector<Bytes> encoded_packets(LidarModel which, ReturnMode mode, std::size_t count,
                                   std::uint32_t first_sequence = 0) {
  const SensorModel model = which == LidarModel::kHesaiXt32 ? xt32_nominal_model() : vlp16_model();
  Xt32Encoder xt32(model, mode, first_sequence);
  Vlp16Encoder vlp16(model, mode);
  std::vector<Bytes> packets;
  packets.reserve(count);
  LidarColumn column;
  for (std::uint32_t ch = 0; ch < model.channel_count; ch += 3) {
    column.range_m[ch][0] = 5.0f + static_cast<float>(ch);
    column.range_m[ch][1] = 7.0f + static_cast<float>(ch);
    column.intensity[ch][0] = 100;
    column.intensity[ch][1] = 50;
  }
  constexpr StampNs kStart = 1'700'000'000'000'000'000;
  EncodedPacket out;
  for (std::size_t k = 0; packets.size() < count; ++k) {
    column.stamp_ns = kStart + static_cast<StampNs>(k) * model.column_period_ns;
    column.azimuth_deg = std::fmod(static_cast<double>(k) * model.azimuth_step_deg, 360.0);
    const bool done =
        which == LidarModel::kHesaiXt32 ? xt32.push(column, out) : vlp16.push(column, out);
    if (done) packets.emplace_back(out.bytes.begin(), out.bytes.end());
  }
  return packets;
}

SensorModel model_of(LidarModel which) {
  return which == LidarModel::kHesaiXt32 ? xt32_nominal_model() : vlp16_model();
}

// What a test does to a stream, and what the driver must then count.
struct Faults {
  std::vector<std::size_t> drop, swap_with_next, truncate, corrupt, duplicate;
};

// The stream with the faults applied, in sending order.
std::vector<Bytes> damaged(const std::vector<Bytes>& clean, const Faults& f) {
  auto in = [](const std::vector<std::size_t>& v, std::size_t i) {
    return std::find(v.begin(), v.end(), i) != v.end();
  };
  std::vector<Bytes> out;
  for (std::size_t i = 0; i < clean.size(); ++i) {
    if (in(f.swap_with_next, i) && i + 1 < clean.size()) {
      out.push_back(clean[i + 1]);
      out.push_back(clean[i]);
      ++i;
      continue;
    }
    if (in(f.drop, i)) continue;
    Bytes b = clean[i];
    if (in(f.truncate, i)) b.resize(b.size() - 17);
    if (in(f.corrupt, i)) {
      // XT32: the pre-header; VLP-16: the first block flag.
      b[0] = std::byte{0x12};
      b[1] = std::byte{0x34};
    }
    out.push_back(b);
    if (in(f.duplicate, i)) out.push_back(b);
  }
  return out;
}

const Faults kFaults{{100, 101, 102, 500, 777, 1200, 1800},  // drop 7
                     {300, 900, 1500},                       // 3 swaps
                     {400, 1000, 1333, 1700},                // 4 truncated
                     {250, 650, 1100, 1400, 1900},           // 5 corrupt
                     {600, 1600}};                           // 2 duplicated

void expect_fault_counts(const LidarDriverCounters& c, std::size_t clean_count) {
  EXPECT_EQ(c.truncated, 4u);
  EXPECT_EQ(c.corrupt, 5u);
  EXPECT_EQ(c.duplicates, 2u);
  EXPECT_EQ(c.reordered, 3u);
  // Sequence numbers never decoded: the dropped, truncated and corrupt packets.
  EXPECT_EQ(c.lost, 7u + 4u + 5u);
  EXPECT_EQ(c.packets, clean_count - 16u);
  EXPECT_EQ(c.stale, 0u);
  EXPECT_EQ(c.sequence_resets, 0u);
  EXPECT_EQ(c.oversized, 0u);
}

class DecoderFaults : public ::testing::TestWithParam<LidarModel> {};

TEST_P(DecoderFaults, EachDeliberateFaultIsCountedExactly) {
  const LidarModel which = GetParam();
  const auto clean = encoded_packets(which, ReturnMode::kDual, 2000);
  const auto stream = damaged(clean, kFaults);
  LidarPacketDecoder decoder(model_of(which), DecodeOptions{});
  constexpr StampNs kHost = 1'700'000'000'000'000'000;
  std::uint64_t delivered = 0;
  for (const Bytes& b : stream) delivered += decoder.decode(b, false, kHost) != nullptr ? 1 : 0;
  expect_fault_counts(decoder.counters(), clean.size());
  EXPECT_EQ(delivered, decoder.counters().packets);
  EXPECT_EQ(decoder.counters().datagrams, stream.size());
  EXPECT_NE(decoder.last_drop_reason().find("packet"), std::string::npos)
      << decoder.last_drop_reason();
  // Steady state: decoding good packets allocates nothing.
  LidarPacketDecoder fresh(model_of(which), DecodeOptions{});
  fresh.decode(clean[0], false, kHost);
  EXPECT_EQ(alloc_guard::count_allocations([&] {
              for (std::size_t i = 1; i < 200; ++i) fresh.decode(clean[i], false, kHost);
            }),
            0u);
  EXPECT_EQ(fresh.counters().packets, 200u);
}

INSTANTIATE_TEST_SUITE_P(Models, DecoderFaults,
                         ::testing::Values(LidarModel::kHesaiXt32, LidarModel::kVelodyneVlp16),
                         [](const ::testing::TestParamInfo<LidarModel>& p) {
                           return p.param == LidarModel::kHesaiXt32 ? "Xt32" : "Vlp16";
                         });

TEST(DecoderFaults, OversizedAndSocketTruncatedDatagrams) {
  const auto clean = encoded_packets(LidarModel::kHesaiXt32, ReturnMode::kStrongest, 3);
  LidarPacketDecoder decoder(xt32_nominal_model(), DecodeOptions{});
  Bytes longer = clean[0];
  longer.push_back(std::byte{0});
  EXPECT_EQ(decoder.decode(longer, false, 0), nullptr);
  EXPECT_EQ(decoder.decode(clean[1], true, 0), nullptr);  // MSG_TRUNC from the socket
  EXPECT_NE(decoder.decode(clean[2], false, 0), nullptr);
  EXPECT_EQ(decoder.counters().oversized, 1u);
  EXPECT_EQ(decoder.counters().truncated, 1u);
  EXPECT_EQ(decoder.counters().packets, 1u);
}

// The real captures: no loss, no reordering, every datagram on the data port decoded.
TEST(DecoderRealCaptures, NoLossNoReorderOnTheRealCaptures) {
  for (const LidarModel which : {LidarModel::kHesaiXt32, LidarModel::kVelodyneVlp16}) {
    const bool xt32 = which == LidarModel::kHesaiXt32;
    const std::string path = test::shared_data(xt32 ? "hesai_xt32.pcap" : "velodyne_vlp16.pcap");
    if (!test::exists(path)) GTEST_SKIP() << "needs ../shared/data/lidar/: not found";
    auto file = read_pcap(path);
    ASSERT_TRUE(file) << file.error().describe();
    LidarPacketDecoder decoder(model_of(which), DecodeOptions{});
    std::uint64_t on_port = 0;
    for (const PcapPacket& p : file->packets) {
      if (p.dst_port != 2368) continue;
      ++on_port;
      decoder.decode(p.payload, false, p.stamp_ns);
    }
    const LidarDriverCounters& c = decoder.counters();
    std::printf("%s: %llu datagrams, %llu packets, lost %llu, reordered %llu\n", path.c_str(),
                static_cast<unsigned long long>(c.datagrams),
                static_cast<unsigned long long>(c.packets), static_cast<unsigned long long>(c.lost),
                static_cast<unsigned long long>(c.reordered));
    EXPECT_GT(on_port, 100u);
    EXPECT_EQ(c.packets, on_port);
    EXPECT_EQ(c.lost, 0u);
    EXPECT_EQ(c.reordered + c.duplicates + c.stale + c.corrupt + c.truncated, 0u);
  }
}

// Sends `stream` to 127.0.0.1:port at `rate_hz` packets a second from its own thread.
std::thread paced_sender(const std::vector<Bytes>& stream, std::uint16_t port, double rate_hz,
                         std::atomic<bool>& done) {
  return std::thread([&stream, port, rate_hz, &done] {
    auto sender = net::UdpSender::open("127.0.0.1", port);
    if (!sender) {
      std::fprintf(stderr, "%s\n", sender.error().describe().c_str());
      done = true;
      return;
    }
    const auto start = std::chrono::steady_clock::now();
    const auto period = std::chrono::duration<double>(1.0 / rate_hz);
    for (std::size_t i = 0; i < stream.size(); ++i) {
      std::this_thread::sleep_until(start +
                                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        period * static_cast<double>(i)));
      (void)sender->send(stream[i]);
    }
    done = true;
  });
}

struct LoopbackCase {
  LidarModel model;
  ReturnMode mode;
  double rate_hz;  ///< the sensor's packet rate at 10 Hz
  std::size_t packets;
  const char* name;
};

class LoopbackUdp : public ::testing::TestWithParam<LoopbackCase> {};

// About 2 s of traffic at the sensor's rate through a real socket; the faults counted exactly.
TEST_P(LoopbackUdp, RealRateWithFaultsCountedExactly) {
  const LoopbackCase& k = GetParam();
  const auto clean = encoded_packets(k.model, k.mode, k.packets);
  const auto stream = damaged(clean, kFaults);
  hal::SteadyClock clock;
  LidarUdpOptions options;
  options.model = model_of(k.model);
  options.socket.bind_address = "127.0.0.1";
  options.socket.port = 0;
  options.link_timeout_s = 0.2;
  auto driver = LidarUdpDriver::open(options, clock);
  ASSERT_TRUE(driver) << driver.error().describe();
  std::printf("receive buffer granted %d bytes, kernel timestamps %s\n",
              driver->receiver().granted_receive_buffer_bytes(),
              driver->receiver().kernel_timestamps() ? "on" : "off");
  std::atomic<bool> done{false};
  std::thread sender = paced_sender(stream, driver->port(), k.rate_hz, done);
  std::uint64_t handed = 0, kernel_stamped = 0;
  while (!done.load() || driver->counters().datagrams < stream.size()) {
    auto got = driver->poll(50, [&](const PacketPoints& points, const net::Datagram& d) {
      handed += points.count > 0 ? 1 : 0;
      kernel_stamped += d.kernel_stamp ? 1 : 0;
    });
    ASSERT_TRUE(got) << got.error().describe();
    if (done.load() && *got == 0) break;  // everything sent and nothing more queued
  }
  sender.join();
  const LidarDriverCounters& c = driver->counters();
  std::printf("%s: %zu sent, %llu received, kernel drops %llu, link %s\n", k.name, stream.size(),
              static_cast<unsigned long long>(c.datagrams),
              static_cast<unsigned long long>(c.kernel_drops), to_string(driver->link_state()));
  ASSERT_EQ(c.kernel_drops, 0u) << "the socket buffer overflowed: the receiver was starved";
  EXPECT_EQ(c.datagrams, stream.size());
  expect_fault_counts(c, clean.size());
  EXPECT_EQ(handed, c.packets);
  EXPECT_EQ(kernel_stamped, c.packets);  // loopback delivers SO_TIMESTAMPNS
  EXPECT_EQ(driver->link_state(), hal::LinkState::kUp);
  EXPECT_EQ(c.link_losses, 0u);

  // Silence longer than the timeout: the link is lost once; one more packet regains it.
  for (int i = 0; i < 6; ++i) ASSERT_TRUE(driver->poll(50, [](const auto&, const auto&) {}));
  EXPECT_EQ(driver->link_state(), hal::LinkState::kLost);
  EXPECT_EQ(driver->counters().link_losses, 1u);
  auto sender2 = net::UdpSender::open("127.0.0.1", driver->port());
  ASSERT_TRUE(sender2);
  ASSERT_TRUE(sender2->send(clean.back()));  // a duplicate by sequence: not a valid packet...
  const auto next = encoded_packets(k.model, k.mode, clean.size() + 1);
  ASSERT_TRUE(sender2->send(next.back()));  // ...the next one is
  for (int i = 0; i < 20 && driver->link_state() != hal::LinkState::kUp; ++i) {
    ASSERT_TRUE(driver->poll(50, [](const auto&, const auto&) {}));
  }
  EXPECT_EQ(driver->link_state(), hal::LinkState::kUp);
  EXPECT_EQ(driver->counters().link_regains, 1u);
}

// XT32 at 10 Hz: 2000 columns a revolution, 8 (single) or 4 (dual) a packet -> 2500 or 5000
// packets/s. VLP-16 at 10 Hz: 754 (single) or 1508 (dual) packets/s.
INSTANTIATE_TEST_SUITE_P(
    Sensors, LoopbackUdp,
    ::testing::Values(
        LoopbackCase{LidarModel::kHesaiXt32, ReturnMode::kDual, 5000.0, 10000, "xt32_dual"},
        LoopbackCase{LidarModel::kHesaiXt32, ReturnMode::kStrongest, 2500.0, 5000, "xt32_single"},
        LoopbackCase{LidarModel::kVelodyneVlp16, ReturnMode::kStrongest, 754.0, 2000,
                     "vlp16_single"},
        LoopbackCase{LidarModel::kVelodyneVlp16, ReturnMode::kDual, 1508.0, 3000, "vlp16_dual"}),
    [](const ::testing::TestParamInfo<LoopbackCase>& p) { return std::string(p.param.name); });

// The hal::LidarSource back-end: the same faulty stream into small batches of runtime slots.
TEST(UdpLidarSource, HandsOutValidPacketsIntoSlotsAndCountsTheRest) {
  const auto clean = encoded_packets(LidarModel::kHesaiXt32, ReturnMode::kDual, 2000);
  const auto stream = damaged(clean, kFaults);
  hal::SteadyClock clock;
  LidarUdpOptions options;
  options.model = xt32_nominal_model();
  options.socket.bind_address = "127.0.0.1";
  options.link_timeout_s = 0.2;
  auto source = UdpLidarSource::open(options, clock);
  ASSERT_TRUE(source) << source.error().describe();
  EXPECT_STREQ((*source)->sensor_model(), "hesai_xt32");
  EXPECT_EQ((*source)->link_state(), hal::LinkState::kUnknown);
  std::atomic<bool> done{false};
  std::thread sender = paced_sender(stream, (*source)->port(), 5000.0, done);
  std::vector<hal::PacketSlot> slots(16);
  std::uint64_t handed = 0, sequence_errors = 0;
  std::uint32_t previous = 0;
  for (;;) {
    auto n = (*source)->receive(slots, 50'000'000);
    ASSERT_TRUE(n) << n.error().describe();
    for (std::size_t i = 0; i < *n; ++i) {
      ASSERT_EQ(slots[i].size_bytes, kXt32PacketBytes);
      auto p = parse_xt32(slots[i].payload());
      ASSERT_TRUE(p);
      if (handed > 0 && p->udp_sequence <= previous) ++sequence_errors;  // the 3 swaps
      previous = p->udp_sequence;
      ++handed;
    }
    if (done.load() && *n == 0 && (*source)->driver_counters().datagrams >= stream.size()) break;
  }
  sender.join();
  expect_fault_counts((*source)->driver_counters(), clean.size());
  EXPECT_EQ(handed, clean.size() - 16u);
  EXPECT_EQ(sequence_errors, 3u);
  const hal::LidarSourceCounters c = (*source)->counters();
  EXPECT_EQ(c.packets, handed);
  EXPECT_EQ(c.bytes, handed * kXt32PacketBytes);
  EXPECT_EQ(c.truncated_packets, 4u);
  EXPECT_EQ((*source)->link_state(), hal::LinkState::kUp);
  for (int i = 0; i < 6; ++i) ASSERT_TRUE((*source)->receive(slots, 50'000'000));
  EXPECT_EQ((*source)->link_state(), hal::LinkState::kLost);
  EXPECT_EQ((*source)->counters().link_losses, 1u);
  // Steady state: receiving allocates nothing.
  auto s2 = net::UdpSender::open("127.0.0.1", (*source)->port());
  ASSERT_TRUE(s2);
  const auto more = encoded_packets(LidarModel::kHesaiXt32, ReturnMode::kDual, 2100);
  for (std::size_t i = 2000; i < 2100; ++i) ASSERT_TRUE(s2->send(more[i]));
  std::size_t got = 0;
  const auto allocations = alloc_guard::count_allocations([&] {
    for (int i = 0; i < 50 && got < 100; ++i) {
      auto n = (*source)->receive(slots, 20'000'000);
      if (n) got += *n;
    }
  });
  EXPECT_EQ(got, 100u);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ((*source)->link_state(), hal::LinkState::kUp);
}

// Found by fuzzing (tests/fuzz/regressions/*/stamp_jump_overflow): packets whose stamps jump by
// seconds within one revolution overflowed the points' 32-bit time offsets. Such points are now
// dropped and counted, and the revolution's times stay sane.
TEST(Assembler, StampJumpsWithinARevolutionAreCountedNotOverflowed) {
  RevolutionAssembler assembler(1000);
  auto packet = [](StampNs stamp, float azimuth) {
    PacketPoints p;
    p.stamp_ns = stamp;
    p.count = 1;
    p.points[0].azimuth_deg = azimuth;
    p.points[0].column_azimuth_deg = azimuth;
    p.points[0].point.time_offset_ns = 1000;
    p.first_column_azimuth_deg = azimuth;
    p.last_column_azimuth_deg = azimuth;
    p.column_count = 1;
    p.block_step_deg = 0.2f;
    return p;
  };
  constexpr StampNs kT = 1'700'000'000'000'000'000;
  std::vector<Scan> scans;
  auto keep = [&](const Scan& s) { scans.push_back(s); };
  const StampNs jumps[] = {0, 2'100'000'000, -2'100'000'000, 4'000'000'000, 1'000'000};
  float azimuth = 10.0f;
  for (const StampNs j : jumps) {
    assembler.add(packet(kT + j, azimuth), keep);
    azimuth += 1.0f;
  }
  assembler.flush(keep);
  EXPECT_EQ(assembler.counters().time_jump_points, 3u);
  std::size_t points = 0;
  for (const Scan& s : scans) {
    for (const LidarPoint& p : s.points) {
      EXPECT_GE(p.time_offset_ns, 0);
      EXPECT_LE(p.time_offset_ns, 1'000'000'000);
      ++points;
    }
    EXPECT_EQ(s.header.stamp_ns, kT + 1000);
  }
  EXPECT_EQ(points, 2u);
}

TEST(UdpSocket, BindFailureNamesTheAddress) {
  net::UdpReceiverOptions o;
  o.bind_address = "127.0.0.1";
  auto first = net::UdpReceiver::open(o);
  ASSERT_TRUE(first);
  o.bind_address = "no.such.host.invalid";
  auto bad = net::UdpReceiver::open(o);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().describe().find("no.such.host.invalid"), std::string::npos);
  auto hp = net::parse_host_port("127.0.0.1:70000", "--udp");
  ASSERT_FALSE(hp);
  EXPECT_NE(hp.error().describe().find("--udp"), std::string::npos);
  auto ok = net::parse_host_port("127.0.0.1:2368", "--udp");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->second, 2368);
}

TEST(UdpSocket, OversizedDatagramIsTruncatedAndFlagged) {
  net::UdpReceiverOptions o;
  o.bind_address = "127.0.0.1";
  o.max_datagram_bytes = 100;
  auto r = net::UdpReceiver::open(o);
  ASSERT_TRUE(r);
  auto s = net::UdpSender::open("127.0.0.1", r->port());
  ASSERT_TRUE(s);
  ASSERT_TRUE(s->send(Bytes(150, std::byte{7})));
  ASSERT_TRUE(s->send(Bytes(50, std::byte{8})));
  std::vector<net::Datagram> got;
  for (int i = 0; i < 20 && got.size() < 2; ++i) {
    auto batch = r->receive(50);
    ASSERT_TRUE(batch);
    for (const auto& d : *batch) got.push_back(d);
  }
  ASSERT_EQ(got.size(), 2u);
  EXPECT_TRUE(got[0].truncated);
  EXPECT_EQ(got[0].wire_bytes, 150u);
  EXPECT_EQ(got[0].bytes.size(), 100u);
  EXPECT_FALSE(got[1].truncated);
  EXPECT_EQ(got[1].bytes.size(), 50u);
  EXPECT_EQ(got[1].source_ipv4, 0x7F000001u);
}

}  // namespace
}  // namespace sylva::lidar
