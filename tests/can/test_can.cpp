// SocketCAN back-end through a socket pair carrying struct can_frame (no vcan here): signals from
// the configured mapping, error frames and bus-off counted, sylva's status frame at a fixed rate;
// candump -l lines and the replay back-end at recorded timing.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstring>

#include "drivers/can/can_mapping.hpp"
#include "drivers/can/candump.hpp"
#include "drivers/can/socketcan.hpp"

namespace sylva::can {
namespace {

struct Pair {
  int peer = -1;
  SocketCanBus bus = SocketCanBus::adopt(-1, "none");
  Pair() {
    int fds[2];
    EXPECT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET, 0, fds), 0);
    bus = SocketCanBus::adopt(fds[0], "pair");
    peer = fds[1];
  }
  ~Pair() { ::close(peer); }
  void write(canid_t id, std::initializer_list<std::uint8_t> data) const {
    can_frame f{};
    f.can_id = id;
    f.can_dlc = static_cast<std::uint8_t>(data.size());
    std::copy(data.begin(), data.end(), f.data);
    ASSERT_EQ(::send(peer, &f, sizeof(f), 0), static_cast<ssize_t>(sizeof(f)));
  }
  can_frame read() const {
    can_frame f{};
    EXPECT_EQ(::recv(peer, &f, sizeof(f), MSG_DONTWAIT), static_cast<ssize_t>(sizeof(f)));
    return f;
  }
};

std::array<SignalSpec, kRobotSignalCount> mapping_specs() {
  std::array<SignalSpec, kRobotSignalCount> s;
  const char* texts[kRobotSignalCount] = {"0x100 0 1 le u 1", "0x100 1 1 le u 1",
                                          "0x101 0 2 be u 0.01", "0x18FF0102 0 2 le s 0.001",
                                          "0x18FF0102 2 2 le s 0.001 0.5"};
  for (std::size_t i = 0; i < kRobotSignalCount; ++i) {
    auto p = parse_signal_spec(texts[i], "can.test");
    EXPECT_TRUE(p) << p.error().describe();
    s[i] = *p;
  }
  return s;
}

TEST(CanMapping, SpecsAndTheirErrors) {
  auto ok = parse_signal_spec("0x18FF0102 2 2 le s 0.001 0.5", "can.wheel_right_mps");
  ASSERT_TRUE(ok);
  EXPECT_TRUE(ok->extended);
  EXPECT_EQ(ok->frame_id, 0x18FF0102u);
  EXPECT_TRUE(ok->is_signed);
  EXPECT_DOUBLE_EQ(ok->offset, 0.5);
  auto off = parse_signal_spec("", "can.heartbeat");
  ASSERT_TRUE(off);
  EXPECT_FALSE(off->enabled);
  struct Bad {
    const char* text;
    const char* reason;
  };
  for (const Bad& b :
       {Bad{"0x100 0 1 le u", "5 words"}, Bad{"0x100 7 2 le u 1", "byte length"},
        Bad{"0x100 0 1 middle u 1", "endianness"}, Bad{"0x100 0 1 le x 1", "signedness"},
        Bad{"0x100 0 1 le u abc", "scale"}, Bad{"0x3FFFFFFF 0 1 le u 1", "frame id"},
        Bad{"0x100 9 1 le u 1", "byte offset"}}) {
    auto r = parse_signal_spec(b.text, "can.battery_v");
    ASSERT_FALSE(r) << b.text;
    EXPECT_NE(r.error().describe().find("can.battery_v"), std::string::npos);
    EXPECT_NE(r.error().describe().find(b.reason), std::string::npos) << r.error().describe();
  }
}

TEST(SocketCan, SignalsFromTheMappingOverASocketPair) {
  Pair p;
  p.write(0x100, {0x2A, 0x03});                                  // heartbeat 42, state 3
  p.write(0x101, {0x09, 0xC4});                                  // battery 2500 x 0.01 (be)
  p.write(0x18FF0102 | CAN_EFF_FLAG, {0x18, 0xFC, 0xE8, 0x03});  // -1000, 1000
  p.write(0x102, {1, 2});                                        // not mapped
  p.write(0x101, {0x09});                                        // too short for battery
  std::array<hal::CanFrame, 16> frames{};
  auto n = p.bus.receive(frames, 100);
  ASSERT_TRUE(n) << n.error().describe();
  ASSERT_EQ(*n, 5u);
  CanMapping mapping(mapping_specs());
  RobotStatus status;
  for (std::size_t i = 0; i < *n; ++i) mapping.apply(frames[i], status);
  EXPECT_EQ(status.value[0], 42.0);
  EXPECT_EQ(status.value[1], 3.0);
  EXPECT_DOUBLE_EQ(status.value[2], 25.0);
  EXPECT_DOUBLE_EQ(status.value[3], -1.0);
  EXPECT_DOUBLE_EQ(status.value[4], 1.5);
  EXPECT_EQ(status.unmapped_frames, 1u);
  EXPECT_EQ(status.short_frames, 1u);
  const StampNs heard = status.stamp_ns[0];
  EXPECT_TRUE(heartbeat_alive(status, heard + 400'000'000, 500'000'000));
  EXPECT_FALSE(heartbeat_alive(status, heard + 600'000'000, 500'000'000));
  EXPECT_FALSE(heartbeat_alive(RobotStatus{}, heard, 500'000'000));
  EXPECT_EQ(p.bus.counters().frames, 5u);
}

TEST(SocketCan, ErrorFramesAndBusOffAreCounted) {
  Pair p;
  p.write(CAN_ERR_FLAG | CAN_ERR_CRTL, {0, CAN_ERR_CRTL_RX_PASSIVE, 0, 0, 0, 0, 0, 0});
  p.write(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0});
  p.write(CAN_ERR_FLAG | CAN_ERR_ACK | CAN_ERR_PROT, {0, 0, 0, 0, 0, 0, 0, 0});
  std::array<hal::CanFrame, 8> frames{};
  ASSERT_TRUE(p.bus.receive(frames, 100));
  EXPECT_EQ(p.bus.counters().error_frames, 3u);
  EXPECT_EQ(p.bus.counters().bus_off, 1u);
  EXPECT_EQ(p.bus.counters().controller_errors, 1u);
  EXPECT_EQ(p.bus.counters().no_ack, 1u);
  EXPECT_EQ(p.bus.counters().protocol_errors, 1u);
  EXPECT_TRUE(p.bus.bus_off());
  p.write(CAN_ERR_FLAG | CAN_ERR_RESTARTED, {0, 0, 0, 0, 0, 0, 0, 0});
  ASSERT_TRUE(p.bus.receive(frames, 100));
  EXPECT_FALSE(p.bus.bus_off());
  EXPECT_EQ(p.bus.counters().restarts, 1u);
  // A datagram that is not one can_frame is dropped and counted.
  const char junk[5] = {1, 2, 3, 4, 5};
  ASSERT_EQ(::send(p.peer, junk, sizeof(junk), 0), 5);
  auto n = p.bus.receive(frames, 100);
  ASSERT_TRUE(n);
  EXPECT_EQ(*n, 0u);
  EXPECT_EQ(p.bus.counters().bad_frames, 1u);
}

TEST(SocketCan, StatusFrameAtAFixedRate) {
  Pair p;
  StatusFrameSender sender(0x5A0, 100'000'000);  // 10 Hz
  SylvaStatus s{2, 17, 1, 70000};
  int sent = 0;
  // 1 s of ticks every 10 ms, plus one 350 ms stall: one frame for the stall, then re-phased.
  StampNs now = 0;
  for (int i = 0; i < 100; ++i, now += 10'000'000) {
    auto r = sender.tick(p.bus, now, s);
    ASSERT_TRUE(r);
    sent += *r ? 1 : 0;
  }
  EXPECT_EQ(sent, 10);
  now += 350'000'000;
  auto late = sender.tick(p.bus, now, s);
  ASSERT_TRUE(late && *late);
  auto again = sender.tick(p.bus, now + 10'000'000, s);
  ASSERT_TRUE(again);
  EXPECT_FALSE(*again);
  for (int i = 0; i < 11; ++i) {
    const can_frame f = p.read();
    EXPECT_EQ(f.can_id, 0x5A0u);
    ASSERT_EQ(f.can_dlc, 8);
    EXPECT_EQ(f.data[0], 2);
    EXPECT_EQ(f.data[1] | (f.data[2] << 8), 17);
    EXPECT_EQ(f.data[3] | (f.data[4] << 8), 1);
    EXPECT_EQ(f.data[5] | (f.data[6] << 8), 0xFFFF);  // saturated
    EXPECT_EQ(f.data[7], i);                          // rolling counter
  }
  EXPECT_EQ(p.bus.counters().sent, 11u);
}

TEST(Candump, LinesRoundTripAndErrorsNameTheLine) {
  for (const char* line : {"(1436509052.249713) can0 123#DEADBEEF", "(0.000001) vcan1 7FF#",
                           "(1.500000) can0 18FF0102#0102030405060708", "(2.000000) can0 321#R",
                           "(2.000000) can0 321#R4", "(3.000000) can0 20000040#0000000000000000"}) {
    auto r = parse_candump_line(line, 1);
    ASSERT_TRUE(r) << line << ": " << r.error().describe();
    EXPECT_EQ(format_candump_line(r->frame, r->interface), line);
  }
  auto e = parse_candump_line("(1436509052.249713) can0 20000040#00", 1);
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->frame.error);
  EXPECT_EQ(e->frame.id, static_cast<std::uint32_t>(CAN_ERR_BUSOFF));
  auto dotted = parse_candump_line("(1.000000) can0 123#DE.AD.BE.EF", 1);
  ASSERT_TRUE(dotted);
  EXPECT_EQ(dotted->frame.dlc, 4);
  for (const char* bad :
       {"1436509052.249713 can0 123#00", "(1.5) can0 123#00", "(1.000000) can0 12#00",
        "(1.000000) can0 800#00", "(1.000000) can0 123#0", "(1.000000) can0 123#001122334455667788",
        "(1.000000) can0 123#GG", "(1.000000) can0", "(1.000000) can0 123#R9"}) {
    auto r = parse_candump_line(bad, 7);
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.error().describe().find("line 7"), std::string::npos) << r.error().describe();
  }
  auto fd = parse_candump_line("(1.000000) can0 123##1DEADBEEF", 3);
  ASSERT_FALSE(fd);
  EXPECT_EQ(fd.error().code, ErrorCode::kUnsupported);
}

TEST(Candump, ReplayAtRecordedTimingAndFaster) {
  const std::string log =
      "(100.000000) can0 100#2A03\n"
      "(100.100000) can0 101#09C4\n"
      "\n"
      "(100.300000) can0 20000040#0000000000000000\n";
  for (const double speed : {1.0, 4.0}) {
    hal::ManualClock clock(5'000'000'000);
    auto bus = CandumpReplayBus::from_text(log, "test.log", clock, speed);
    ASSERT_TRUE(bus) << bus.error().describe();
    std::array<hal::CanFrame, 8> out{};
    auto n = bus->receive(out, 0);  // starts the replay at clock 5 s: the first frame is due
    ASSERT_TRUE(n);
    EXPECT_EQ(*n, 1u);
    clock.advance_ns(static_cast<StampNs>(99'000'000 / speed));
    EXPECT_EQ(*bus->receive(out, 0), 0u);
    // A lockstep clock: waiting for the next frame advances time to it.
    EXPECT_EQ(*bus->receive(out, 1000), 1u);
    EXPECT_EQ(out[0].id, 0x101u);
    EXPECT_EQ(clock.now_ns(),
              5'000'000'000 + static_cast<StampNs>(std::llround(100'000'000 / speed)));
    EXPECT_EQ(*bus->receive(out, 1000), 1u);
    EXPECT_TRUE(out[0].error);
    EXPECT_TRUE(bus->finished());
    ASSERT_TRUE(bus->send(encode_status_frame(0x5A0, SylvaStatus{}, 0)));
    EXPECT_EQ(bus->sent().size(), 1u);
  }
  hal::ManualClock clock;
  auto bad = CandumpReplayBus::from_text("(1.000000) can0 123#00\n(2.000000) can0 123#0\n", "x.log",
                                         clock);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().describe().find("x.log:line 2"), std::string::npos)
      << bad.error().describe();
}

}  // namespace
}  // namespace sylva::can
