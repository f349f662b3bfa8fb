// The daemon's peripherals (rt/pipeline/peripherals.hpp) over a socketpair CAN bus and the fake
// GPIO, on a manual clock: status frames at the configured rate, mapped signals, heartbeat loss,
// error frames and bus-off, the button's stop, the LED following the state, PPS, and the unix:
// back-end's listening socket.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <vector>

#include "drivers/gpio/fake_gpio.hpp"
#include "rt/pipeline/peripherals.hpp"

namespace sylva {
namespace {

constexpr StampNs kMs = 1'000'000;

/// The far end of the bus: sends wire frames, reads what sylva sent.
struct Peer {
  int fd = -1;
  ~Peer() {
    if (fd >= 0) ::close(fd);
  }
  void send(std::uint32_t can_id, std::vector<std::uint8_t> data) const {
    can_frame w{};
    w.can_id = can_id;
    w.can_dlc = static_cast<std::uint8_t>(data.size());
    if (!data.empty()) std::memcpy(w.data, data.data(), data.size());
    ASSERT_EQ(::send(fd, &w, sizeof(w), 0), static_cast<ssize_t>(sizeof(w)));
  }
  std::vector<can_frame> drain() const {
    std::vector<can_frame> out;
    can_frame w{};
    while (::recv(fd, &w, sizeof(w), MSG_DONTWAIT) == static_cast<ssize_t>(sizeof(w))) {
      out.push_back(w);
    }
    return out;
  }
};

struct Rig {
  hal::ManualClock clock{1'000 * kMs};
  DriversConfig config;
  Peer peer;
  gpio::FakeGpio* gpio = nullptr;  // owned by the peripherals
  std::unique_ptr<Peripherals> p;

  Rig() {
    config.can.status_period_s = 0.1;
    config.can.heartbeat_timeout_s = 0.5;
    config.gpio.led_line = 3;
    config.gpio.button_line = 4;
    config.gpio.pps_line = 5;
    config.gpio.button_active_low = false;
    config.gpio.button_debounce_s = 0.05;
    config.lidar.link_timeout_s = 1.0;
  }
  void make(bool with_gpio = true, bool with_can = true) {
    std::unique_ptr<hal::CanBus> bus;
    if (with_can) {
      int fds[2];
      ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET, 0, fds), 0);
      peer.fd = fds[1];
      bus = std::make_unique<can::SocketCanBus>(can::SocketCanBus::adopt(fds[0], "test"));
    }
    std::unique_ptr<hal::Gpio> g;
    if (with_gpio) {
      auto fake = std::make_unique<gpio::FakeGpio>();
      gpio = fake.get();
      g = std::move(fake);
    }
    auto made = Peripherals::create(config, std::move(bus), std::move(g), clock);
    ASSERT_TRUE(made) << made.error().describe();
    p = std::move(*made);
  }
};

PeripheralInputs running_inputs(std::uint64_t packets = 0) {
  PeripheralInputs in;
  in.running = true;
  in.packets = packets;
  in.payloads = 7;
  in.deadline_misses = 2;
  in.trees_reconstructed = 300;
  return in;
}

TEST(Peripherals, StatusFramesAtTheConfiguredRateOnTheClock) {
  Rig rig;
  rig.make(false, true);
  std::uint64_t packets = 0;
  // 2 s of 20 ms polls: 0.1 s period -> 20 frames (the first at once), not one per poll.
  for (int i = 0; i < 100; ++i) {
    (void)rig.p->poll(running_inputs(++packets));
    rig.clock.advance_ns(20 * kMs);
  }
  const std::vector<can_frame> got = rig.peer.drain();
  ASSERT_EQ(got.size(), 20U);
  EXPECT_EQ(rig.p->counters().status_sent, 20U);
  const can_frame& f = got.back();
  EXPECT_EQ(f.can_id, 0x5A0U);
  EXPECT_EQ(f.can_dlc, 8);
  EXPECT_EQ(f.data[0], static_cast<std::uint8_t>(gpio::PipelineState::kRunning));
  EXPECT_EQ(f.data[1] | (f.data[2] << 8), 7);
  EXPECT_EQ(f.data[3] | (f.data[4] << 8), 2);
  EXPECT_EQ(f.data[5] | (f.data[6] << 8), 300);
  EXPECT_EQ(f.data[7], 19);  // rolling counter
  // A slower period: 0.5 s -> 4 frames in the same 2 s.
  Rig slow;
  slow.config.can.status_period_s = 0.5;
  slow.make(false, true);
  for (int i = 0; i < 100; ++i) {
    (void)slow.p->poll(running_inputs(++packets));
    slow.clock.advance_ns(20 * kMs);
  }
  EXPECT_EQ(slow.peer.drain().size(), 4U);
}

TEST(Peripherals, MappedSignalsDecodedAndFramesCounted) {
  Rig rig;
  rig.make(false, true);
  rig.peer.send(0x100, {1, 3});                    // heartbeat 1, state 3
  rig.peer.send(0x101, {0x2C, 0x01});              // battery 300 x 0.01 = 3.00 V
  rig.peer.send(0x102, {0x18, 0xFC, 0xE8, 0x03});  // wheels -1000, 1000 x 0.001
  rig.peer.send(0x333, {1, 2, 3});                 // nobody's
  rig.peer.send(0x101, {0x2C});                    // too short for the battery
  rig.peer.send(0x100 | CAN_RTR_FLAG, {});         // remote
  (void)rig.p->poll(running_inputs(1));
  const PeripheralCounters& c = rig.p->counters();
  EXPECT_EQ(c.can.frames, 6U);
  EXPECT_EQ(c.mapped, 3U);
  EXPECT_EQ(c.unmapped, 1U);
  EXPECT_EQ(c.short_frames, 1U);
  EXPECT_EQ(c.remote, 1U);
  const can::RobotStatus& r = rig.p->robot();
  EXPECT_DOUBLE_EQ(r.value[static_cast<std::size_t>(can::RobotSignal::kHeartbeat)], 1.0);
  EXPECT_DOUBLE_EQ(r.value[static_cast<std::size_t>(can::RobotSignal::kState)], 3.0);
  EXPECT_NEAR(r.value[static_cast<std::size_t>(can::RobotSignal::kBatteryV)], 3.0, 1e-12);
  EXPECT_NEAR(r.value[static_cast<std::size_t>(can::RobotSignal::kWheelLeftMps)], -1.0, 1e-12);
  EXPECT_NEAR(r.value[static_cast<std::size_t>(can::RobotSignal::kWheelRightMps)], 1.0, 1e-12);
  EXPECT_TRUE(rig.p->heartbeat_alive());
}

TEST(Peripherals, HeartbeatLossDetectedCountedOncePerLoss) {
  Rig rig;
  rig.make(false, true);
  std::uint64_t packets = 0;
  // No heartbeat yet: waiting for the robot base is not a loss.
  for (int i = 0; i < 50; ++i) {
    (void)rig.p->poll(running_inputs(++packets));
    rig.clock.advance_ns(20 * kMs);
  }
  EXPECT_EQ(rig.p->counters().heartbeat_losses, 0U);
  EXPECT_EQ(rig.p->state(), gpio::PipelineState::kRunning);
  // Heartbeats every 100 ms for 1 s: alive.
  for (int i = 0; i < 50; ++i) {
    if (i % 5 == 0) rig.peer.send(0x100, {1, 0});
    (void)rig.p->poll(running_inputs(++packets));
    rig.clock.advance_ns(20 * kMs);
  }
  EXPECT_TRUE(rig.p->heartbeat_alive());
  EXPECT_EQ(rig.p->counters().heartbeat_losses, 0U);
  // Silence for 0.4 s: within can.heartbeat_timeout_s = 0.5 s.
  for (int i = 0; i < 15; ++i) {
    (void)rig.p->poll(running_inputs(++packets));
    rig.clock.advance_ns(20 * kMs);
  }
  EXPECT_TRUE(rig.p->heartbeat_alive());
  // 2 s more: one loss, not one per poll; the state is fault.
  for (int i = 0; i < 100; ++i) {
    (void)rig.p->poll(running_inputs(++packets));
    rig.clock.advance_ns(20 * kMs);
  }
  EXPECT_FALSE(rig.p->heartbeat_alive());
  EXPECT_EQ(rig.p->counters().heartbeat_losses, 1U);
  EXPECT_EQ(rig.p->state(), gpio::PipelineState::kFault);
  // Back, then lost again: two losses.
  rig.peer.send(0x100, {1, 0});
  (void)rig.p->poll(running_inputs(++packets));
  EXPECT_TRUE(rig.p->heartbeat_alive());
  EXPECT_EQ(rig.p->state(), gpio::PipelineState::kRunning);
  rig.clock.advance_ns(600 * kMs);
  (void)rig.p->poll(running_inputs(++packets));
  EXPECT_EQ(rig.p->counters().heartbeat_losses, 2U);
}

TEST(Peripherals, ErrorFramesByClassAndBusOff) {
  Rig rig;
  rig.make(false, true);
  rig.peer.send(CAN_ERR_FLAG | CAN_ERR_PROT, {0, 0, 0, 0, 0, 0, 0, 0});
  rig.peer.send(CAN_ERR_FLAG | CAN_ERR_CRTL | CAN_ERR_ACK, {0, 0, 0, 0, 0, 0, 0, 0});
  rig.peer.send(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0});
  (void)rig.p->poll(running_inputs(1));
  const PeripheralCounters& c = rig.p->counters();
  EXPECT_EQ(c.can.error_frames, 3U);
  EXPECT_EQ(c.can.protocol_errors, 1U);
  EXPECT_EQ(c.can.controller_errors, 1U);
  EXPECT_EQ(c.can.no_ack, 1U);
  EXPECT_EQ(c.can.bus_off, 1U);
  EXPECT_EQ(c.can.frames, 0U);  // error frames are not data frames
  EXPECT_TRUE(rig.p->bus_off());
  EXPECT_EQ(rig.p->state(), gpio::PipelineState::kFault);
  rig.peer.send(CAN_ERR_FLAG | CAN_ERR_RESTARTED, {0, 0, 0, 0, 0, 0, 0, 0});
  (void)rig.p->poll(running_inputs(2));
  EXPECT_FALSE(rig.p->bus_off());
  EXPECT_EQ(rig.p->counters().can.restarts, 1U);
  EXPECT_EQ(rig.p->state(), gpio::PipelineState::kRunning);
}

TEST(Peripherals, DebouncedButtonPressRequestsStop) {
  Rig rig;
  rig.make(true, false);
  std::uint64_t packets = 0;
  StampNs t = rig.clock.now_ns();
  // Contact bounce: 10 ms pulses, each shorter than the 50 ms debounce.
  for (int i = 0; i < 3; ++i) {
    rig.gpio->drive_input(4, true, t);
    rig.gpio->drive_input(4, false, t + 10 * kMs);
    t += 20 * kMs;
    rig.clock.set_ns(t);
    EXPECT_FALSE(rig.p->poll(running_inputs(++packets)).stop);
  }
  EXPECT_EQ(rig.p->counters().button_presses, 0U);
  // A real press: held 100 ms. Not a stop before the debounce time, a stop once after it.
  rig.gpio->drive_input(4, true, t);
  rig.clock.set_ns(t + 30 * kMs);
  EXPECT_FALSE(rig.p->poll(running_inputs(++packets)).stop);
  rig.clock.set_ns(t + 60 * kMs);
  EXPECT_TRUE(rig.p->poll(running_inputs(++packets)).stop);
  rig.clock.set_ns(t + 100 * kMs);
  EXPECT_FALSE(rig.p->poll(running_inputs(++packets)).stop);
  rig.gpio->drive_input(4, false, t + 100 * kMs);
  rig.clock.set_ns(t + 160 * kMs);
  EXPECT_FALSE(rig.p->poll(running_inputs(++packets)).stop);  // the release acts on nothing
  EXPECT_EQ(rig.p->counters().button_presses, 1U);
  EXPECT_EQ(rig.p->counters().button_stops, 1U);
  EXPECT_GE(rig.p->counters().button_bounces, 3U);
  // A press while the mission is already stopping is ignored.
  PeripheralInputs stopping = running_inputs(++packets);
  stopping.stopping = true;
  rig.gpio->drive_input(4, true, t + 200 * kMs);
  rig.clock.set_ns(t + 300 * kMs);
  EXPECT_FALSE(rig.p->poll(stopping).stop);
  EXPECT_EQ(rig.p->counters().button_presses, 2U);
  EXPECT_EQ(rig.p->counters().button_stops, 1U);
}

TEST(Peripherals, LedFollowsThePipelineState) {
  Rig rig;
  rig.make(true, false);
  // Starting: 5 Hz blink (100 ms on, 100 ms off).
  PeripheralInputs in;
  std::vector<bool> lit;
  for (int i = 0; i < 20; ++i) {
    (void)rig.p->poll(in);
    lit.push_back(rig.gpio->level(3));
    rig.clock.advance_ns(50 * kMs);
  }
  EXPECT_EQ(rig.p->state(), gpio::PipelineState::kStarting);
  int changes = 0;
  for (std::size_t i = 1; i < lit.size(); ++i) changes += lit[i] != lit[i - 1] ? 1 : 0;
  EXPECT_GE(changes, 8);  // blinking
  // Running with packets flowing: steady on.
  std::uint64_t packets = 0;
  for (int i = 0; i < 50; ++i) {
    (void)rig.p->poll(running_inputs(++packets));
    EXPECT_TRUE(rig.gpio->level(3)) << i;
    rig.clock.advance_ns(20 * kMs);
  }
  EXPECT_EQ(rig.p->state(), gpio::PipelineState::kRunning);
  const std::uint64_t writes = rig.p->counters().led_writes;
  // Degraded: double flash, so the LED goes off within the second.
  PeripheralInputs degraded = running_inputs(++packets);
  degraded.degraded = true;
  bool went_off = false;
  for (int i = 0; i < 50; ++i) {
    degraded.packets = ++packets;
    (void)rig.p->poll(degraded);
    went_off = went_off || !rig.gpio->level(3);
    rig.clock.advance_ns(20 * kMs);
  }
  EXPECT_EQ(rig.p->state(), gpio::PipelineState::kDegraded);
  EXPECT_TRUE(went_off);
  EXPECT_GT(rig.p->counters().led_writes, writes);
  // No packet for longer than lidar.link_timeout_s: idle (a short flash per 2 s).
  for (int i = 0; i < 60; ++i) {
    (void)rig.p->poll(running_inputs(packets));
    rig.clock.advance_ns(20 * kMs);
  }
  EXPECT_EQ(rig.p->state(), gpio::PipelineState::kIdle);
  PeripheralInputs stopping = running_inputs(packets);
  stopping.stopping = true;
  (void)rig.p->poll(stopping);
  EXPECT_EQ(rig.p->state(), gpio::PipelineState::kStopping);
}

TEST(Peripherals, PpsEdgesLockTheClockOffset) {
  Rig rig;
  rig.config.gpio.button_line = -1;  // inputs active high: PPS pulses are rising edges
  rig.make(true, false);
  // A clock 3 ms ahead of the pulse's whole seconds.
  for (int s = 10; s < 20; ++s) {
    const StampNs edge = StampNs{s} * 1'000'000'000 + 3 * kMs;
    rig.gpio->drive_input(5, true, edge);
    rig.gpio->drive_input(5, false, edge + 100 * kMs);
    rig.clock.set_ns(edge + 200 * kMs);
    (void)rig.p->poll(running_inputs(static_cast<std::uint64_t>(s)));
  }
  EXPECT_EQ(rig.p->counters().pps_pulses, 10U);
  EXPECT_TRUE(rig.p->pps().locked);
  EXPECT_NEAR(rig.p->pps().offset_ns, 3e6, 1e3);
}

TEST(Peripherals, ActiveLowInputsTakePpsFromFallingLogicalEdges) {
  Rig rig;
  rig.config.gpio.button_active_low = true;  // shared flag: PPS arrives inverted
  rig.make(true, false);
  for (int s = 10; s < 16; ++s) {
    const StampNs edge = StampNs{s} * 1'000'000'000;
    rig.gpio->drive_input(5, true, edge - 900 * kMs);  // logical high = electrical low
    rig.gpio->drive_input(5, false, edge);             // the electrical rising edge
    rig.clock.set_ns(edge + 10 * kMs);
    (void)rig.p->poll(running_inputs(static_cast<std::uint64_t>(s)));
  }
  EXPECT_EQ(rig.p->counters().pps_pulses, 6U);
  EXPECT_NEAR(rig.p->pps().offset_ns, 0.0, 1e3);
}

TEST(Peripherals, BadSignalSpecNamesTheKey) {
  Rig rig;
  rig.config.can.battery_v = "0x101 0 9 le u 1";
  auto made = Peripherals::create(rig.config, nullptr, nullptr, rig.clock);
  ASSERT_FALSE(made);
  EXPECT_NE(made.error().message.find("can.battery_v"), std::string::npos) << made.error().message;
}

TEST(Peripherals, UnixInterfaceListensAcceptsAndReplies) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("sylva_can_" + std::to_string(::getpid())))
          .string();
  hal::ManualClock clock{1'000 * kMs};
  DriversConfig config;
  config.can.interface = "unix:" + path;
  auto opened = Peripherals::open(config, clock);
  ASSERT_TRUE(opened) << opened.error().describe();
  Peripherals& p = **opened;
  EXPECT_EQ(p.description(), "can unix:" + path);
  (void)p.poll(running_inputs(1));  // nobody connected: nothing sent, nothing fails
  EXPECT_EQ(p.counters().status_sent, 0U);
  for (int round = 0; round < 2; ++round) {
    Peer peer;
    peer.fd = ::socket(AF_UNIX, SOCK_SEQPACKET, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    ASSERT_EQ(::connect(peer.fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)), 0);
    peer.send(0x100, {1, 2});
    peer.send(0x444, {1});
    (void)p.poll(running_inputs(2));
    clock.advance_ns(100 * kMs);  // a status period
    (void)p.poll(running_inputs(3));
    EXPECT_EQ(p.counters().peers, static_cast<std::uint64_t>(round + 1));
    EXPECT_EQ(p.counters().can.frames, static_cast<std::uint64_t>(2 * (round + 1)));
    EXPECT_EQ(p.counters().unmapped, static_cast<std::uint64_t>(round + 1));
    const std::vector<can_frame> status = peer.drain();
    ASSERT_GE(status.size(), 1U);
    EXPECT_EQ(status[0].can_id, 0x5A0U);
    // The peer leaves; the next poll drops it and a new one is accepted.
    ::close(peer.fd);
    peer.fd = -1;
    clock.advance_ns(20 * kMs);
    (void)p.poll(running_inputs(4));
  }
  opened->reset();
  EXPECT_FALSE(std::filesystem::exists(path));  // the socket file goes with the peripherals
}

TEST(Peripherals, OpenErrorsNameTheKeyAndTheDevice) {
  hal::ManualClock clock;
  DriversConfig config;
  config.can.interface = "unix:/nonexistent-dir/can.sock";
  auto a = Peripherals::open(config, clock);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("can.interface = \"unix:/nonexistent-dir/can.sock\""),
            std::string::npos)
      << a.error().message;
  config.can.interface = "candump:/nonexistent.log";
  auto b = Peripherals::open(config, clock);
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("can.interface = \"candump:/nonexistent.log\""),
            std::string::npos);
  config.can.interface = "";
  config.gpio.chip = "sylva-no-such-chip";
  auto c = Peripherals::open(config, clock);
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("gpio.chip = \"sylva-no-such-chip\""), std::string::npos);
}

TEST(Peripherals, CandumpInterfaceReplaysTheLogOnTheClock) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("sylva_can_" + std::to_string(::getpid()) + ".log"))
                               .string();
  {
    FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs(
        "(100.000000) can0 100#0102\n(100.500000) can0 101#2C01\n"
        "(101.000000) can0 20000040#0000000000000000\n",
        f);
    std::fclose(f);
  }
  hal::ManualClock clock{1'000 * kMs};
  DriversConfig config;
  config.can.interface = "candump:" + path;
  auto opened = Peripherals::open(config, clock);
  ASSERT_TRUE(opened) << opened.error().describe();
  Peripherals& p = **opened;
  (void)p.poll(running_inputs(1));
  EXPECT_EQ(p.counters().can.frames, 1U);
  clock.advance_ns(600 * kMs);
  (void)p.poll(running_inputs(2));
  EXPECT_EQ(p.counters().can.frames, 2U);
  EXPECT_EQ(p.counters().can.bus_off, 0U);
  clock.advance_ns(500 * kMs);
  (void)p.poll(running_inputs(3));
  EXPECT_EQ(p.counters().can.bus_off, 1U);
  EXPECT_EQ(p.counters().status_sent, 3U);  // to the replay bus, which records them
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace sylva

namespace sylva {
namespace {

// A status frame sent to a unix peer that has just gone must be a counted failure, not a SIGPIPE
// that kills the daemon (SocketCanBus::send uses MSG_NOSIGNAL). Default SIGPIPE disposition here.
TEST(Peripherals, SendingToAClosedPeerIsAFailureNotASigpipe) {
  int fds[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET, 0, fds), 0);
  can::SocketCanBus bus = can::SocketCanBus::adopt(fds[0], "pair");
  ::close(fds[1]);
  hal::CanFrame f;
  f.id = 0x5A0;
  f.dlc = 8;
  const Status s = bus.send(f);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("Broken pipe"), std::string::npos) << s.error().message;
  EXPECT_EQ(bus.counters().send_failures, 1U);
}

}  // namespace
}  // namespace sylva

namespace sylva {
namespace {

// A GPIO error after the unix: CAN socket was bound leaves no socket file behind.
TEST(Peripherals, AFailedOpenRemovesTheUnixSocketFile) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("sylva_can_gpio_" + std::to_string(::getpid())))
          .string();
  hal::ManualClock clock;
  DriversConfig config;
  config.can.interface = "unix:" + path;
  config.gpio.chip = "sylva-no-such-chip";
  auto opened = Peripherals::open(config, clock);
  ASSERT_FALSE(opened);
  EXPECT_NE(opened.error().message.find("gpio.chip"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(path));
}

}  // namespace
}  // namespace sylva
