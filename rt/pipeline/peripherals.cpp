// The daemon's CAN bus and GPIO: see peripherals.hpp.
#include "rt/pipeline/peripherals.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "drivers/can/candump.hpp"
#include "drivers/gpio/gpiod_chip.hpp"

namespace sylva {
namespace {

constexpr std::string_view kUnixPrefix = "unix:";
constexpr std::string_view kCandumpPrefix = "candump:";
constexpr int kMaxBatchesPerPoll =
    16;  // 1024 frames per 20 ms poll: above a saturated 1 Mbit/s bus

std::string quoted_key(const char* key, const std::string& value) {
  return std::string(key) + " = \"" + value + "\"";
}

/// A listening Unix SOCK_SEQPACKET socket at `path` (a stale socket file is replaced).
Result<int> listen_unix(const std::string& path) {
  sockaddr_un addr{};
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    return fail(ErrorCode::kInvalidArgument, "unix socket path empty or longer than " +
                                                 std::to_string(sizeof(addr.sun_path) - 1) +
                                                 " bytes");
  }
  const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(ErrorCode::kIo, std::string("socket: ") + std::strerror(errno));
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0 && S_ISSOCK(st.st_mode)) ::unlink(path.c_str());
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::listen(fd, 1) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    return fail(ErrorCode::kIo, "unix " + path + ": bind: " + why);
  }
  return fd;
}

}  // namespace

gpio::PipelineState pipeline_state(const PeripheralInputs& in, bool can_fault, bool packets_stale) {
  using gpio::PipelineState;
  if (!in.running) return PipelineState::kStarting;
  if (in.stopping) return PipelineState::kStopping;
  if (can_fault) return PipelineState::kFault;
  if (in.degraded) return PipelineState::kDegraded;
  if (packets_stale) return PipelineState::kIdle;
  return PipelineState::kRunning;
}

Result<std::unique_ptr<Peripherals>> Peripherals::create(const DriversConfig& config,
                                                         std::unique_ptr<hal::CanBus> can,
                                                         std::unique_ptr<hal::Gpio> gpio,
                                                         hal::Clock& clock) {
  std::unique_ptr<Peripherals> p(new Peripherals(clock));
  p->can_config_ = config.can;
  p->gpio_config_ = config.gpio;
  const CanConfig& c = config.can;
  const std::array<std::pair<const char*, const std::string*>, can::kRobotSignalCount> specs{{
      {"can.heartbeat", &c.heartbeat},
      {"can.state", &c.state},
      {"can.battery_v", &c.battery_v},
      {"can.wheel_left_mps", &c.wheel_left_mps},
      {"can.wheel_right_mps", &c.wheel_right_mps},
  }};
  std::array<can::SignalSpec, can::kRobotSignalCount> parsed{};
  for (std::size_t i = 0; i < specs.size(); ++i) {
    auto spec = can::parse_signal_spec(*specs[i].second, specs[i].first);
    if (!spec) return std::move(spec).error();
    parsed[i] = *spec;
  }
  p->mapping_ = can::CanMapping(parsed);
  p->heartbeat_mapped_ = parsed[static_cast<std::size_t>(can::RobotSignal::kHeartbeat)].enabled;
  p->status_sender_.emplace(static_cast<std::uint32_t>(c.status_frame_id),
                            from_seconds(c.status_period_s));
  p->can_ = std::move(can);
  p->socket_bus_ = dynamic_cast<can::SocketCanBus*>(p->can_.get());
  p->gpio_ = std::move(gpio);
  const GpioConfig& g = config.gpio;
  p->inputs_active_low_ = g.button_line >= 0 ? g.button_active_low : false;
  if (p->gpio_ && g.led_line >= 0) p->led_.emplace(static_cast<std::uint32_t>(g.led_line));
  if (p->gpio_ && g.button_line >= 0) {
    p->button_.emplace(static_cast<std::uint32_t>(g.button_line),
                       from_seconds(g.button_debounce_s));
  }
  p->idle_after_ns_ = from_seconds(config.lidar.link_timeout_s);
  p->last_packet_change_ns_ = clock.now_ns();
  return p;
}

Result<std::unique_ptr<Peripherals>> Peripherals::open(const DriversConfig& config,
                                                       hal::Clock& clock) {
  const std::string& interface = config.can.interface;
  std::unique_ptr<hal::CanBus> bus;
  int listen_fd = -1;
  std::string what;
  if (interface.rfind(kUnixPrefix, 0) == 0) {
    const std::string path = interface.substr(kUnixPrefix.size());
    auto fd = listen_unix(path);
    if (!fd) {
      return fail(fd.error().code,
                  quoted_key("can.interface", interface) + ": " + fd.error().message);
    }
    listen_fd = *fd;
    what = "can " + interface;
  } else if (interface.rfind(kCandumpPrefix, 0) == 0) {
    auto replay = can::CandumpReplayBus::open(interface.substr(kCandumpPrefix.size()), clock, 1.0);
    if (!replay) {
      return fail(replay.error().code,
                  quoted_key("can.interface", interface) + ": " + replay.error().message);
    }
    what = "can " + interface + " (" + std::to_string(replay->size()) + " frames)";
    bus = std::make_unique<can::CandumpReplayBus>(std::move(*replay));
  } else if (!interface.empty()) {
    auto socket = can::SocketCanBus::open(interface);
    if (!socket) {
      return fail(socket.error().code,
                  quoted_key("can.interface", interface) + ": " + socket.error().message);
    }
    what = "can " + interface;
    bus = std::make_unique<can::SocketCanBus>(std::move(*socket));
  }
  std::unique_ptr<hal::Gpio> chip;
  const GpioConfig& g = config.gpio;
  if (!g.chip.empty()) {
    gpio::GpiodLines lines;
    if (g.led_line >= 0) lines.outputs.push_back(static_cast<std::uint32_t>(g.led_line));
    if (g.button_line >= 0) lines.edge_inputs.push_back(static_cast<std::uint32_t>(g.button_line));
    if (g.pps_line >= 0) lines.edge_inputs.push_back(static_cast<std::uint32_t>(g.pps_line));
    lines.outputs_active_low = g.led_active_low;
    lines.inputs_active_low = g.button_line >= 0 ? g.button_active_low : false;
    auto opened = gpio::GpiodChip::open(g.chip, lines);
    if (!opened) {
      if (listen_fd >= 0) {
        ::close(listen_fd);
        ::unlink(interface.substr(kUnixPrefix.size()).c_str());
      }
      return fail(opened.error().code,
                  quoted_key("gpio.chip", g.chip) + ": " + opened.error().message);
    }
    chip = std::move(*opened);
    auto line = [](std::int32_t n) { return n >= 0 ? std::to_string(n) : std::string("-"); };
    what += std::string(what.empty() ? "" : ", ") + "gpio " + g.chip + " (led " + line(g.led_line) +
            ", button " + line(g.button_line) + ", pps " + line(g.pps_line) + ")";
  }
  auto p = create(config, std::move(bus), std::move(chip), clock);
  if (!p) {
    if (listen_fd >= 0) {
      ::close(listen_fd);
      ::unlink(interface.substr(kUnixPrefix.size()).c_str());
    }
    return p;
  }
  (*p)->listen_fd_ = listen_fd;
  if (listen_fd >= 0) (*p)->unix_path_ = interface.substr(kUnixPrefix.size());
  (*p)->description_ = what;
  return p;
}

Peripherals::~Peripherals() {
  can_.reset();
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    ::unlink(unix_path_.c_str());
  }
}

void Peripherals::note_error(const std::string& message) {
  if (message != last_error_) std::fprintf(stderr, "sylva: peripherals: %s\n", message.c_str());
  last_error_ = message;
}

void Peripherals::accept_peer() {
  const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
  if (fd < 0) {
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      note_error("can unix:" + unix_path_ + ": accept: " + std::strerror(errno));
    }
    return;
  }
  auto bus = std::make_unique<can::SocketCanBus>(
      can::SocketCanBus::adopt(fd, "unix:" + unix_path_ + " peer"));
  socket_bus_ = bus.get();
  peer_fd_ = fd;
  can_ = std::move(bus);
  ++counters_.peers;
  std::fprintf(stderr, "sylva: can: unix:%s: a peer connected\n", unix_path_.c_str());
}

void Peripherals::poll_can(StampNs now_ns) {
  for (int batch = 0; batch < kMaxBatchesPerPoll; ++batch) {
    auto got = can_->receive(frames_, 0);
    if (!got) {
      ++counters_.receive_errors;
      note_error(got.error().message);
      break;
    }
    for (std::size_t i = 0; i < *got; ++i) {
      const hal::CanFrame& f = frames_[i];
      if (f.error) {
        const bool was_off = bus_off_;
        bus_off_ = can::count_error_frame(f, counters_.can, bus_off_);
        if (bus_off_ && !was_off) {
          std::fprintf(stderr, "sylva: can: warning: bus-off (error frame class 0x%x)\n",
                       static_cast<unsigned>(f.id));
        } else if (!bus_off_ && was_off) {
          std::fprintf(stderr, "sylva: can: the controller restarted after bus-off\n");
        }
        continue;
      }
      ++counters_.can.frames;
      if (f.remote) {
        ++counters_.remote;
        continue;
      }
      const std::uint64_t unmapped = robot_.unmapped_frames, short_frames = robot_.short_frames;
      const auto hb = static_cast<std::size_t>(can::RobotSignal::kHeartbeat);
      const std::uint64_t heartbeats = robot_.updates[hb];
      mapping_.apply(f, robot_);
      if (robot_.unmapped_frames != unmapped) {
        ++counters_.unmapped;
      } else if (robot_.short_frames != short_frames) {
        ++counters_.short_frames;
      } else {
        ++counters_.mapped;
      }
      if (robot_.updates[hb] != heartbeats) {
        if (!heartbeat_alive_ && heartbeat_seen_) {
          std::fprintf(stderr, "sylva: can: robot base heartbeat back after %.3f s\n",
                       to_seconds(now_ns - last_heartbeat_ns_));
        }
        heartbeat_seen_ = true;
        heartbeat_alive_ = true;
        last_heartbeat_ns_ = now_ns;
      }
    }
    if (*got < frames_.size()) break;
  }
  if (socket_bus_ != nullptr) {
    counters_.can.bad_frames = closed_peer_bad_frames_ + socket_bus_->counters().bad_frames;
  }
  if (peer_fd_ >= 0) {
    // A unix peer that closed: drop it and accept the next one.
    pollfd p{peer_fd_, POLLIN, 0};
    char byte = 0;
    if (::poll(&p, 1, 0) > 0 && (p.revents & (POLLHUP | POLLERR)) != 0 &&
        ::recv(peer_fd_, &byte, 1, MSG_PEEK | MSG_DONTWAIT) <= 0) {
      std::fprintf(stderr, "sylva: can: unix:%s: the peer closed\n", unix_path_.c_str());
      closed_peer_bad_frames_ = counters_.can.bad_frames;
      can_.reset();
      socket_bus_ = nullptr;
      peer_fd_ = -1;
    }
  }
}

void Peripherals::poll_gpio(StampNs now_ns, const PeripheralInputs& inputs,
                            PeripheralActions& actions) {
  const GpioConfig& g = gpio_config_;
  for (int batch = 0; batch < kMaxBatchesPerPoll; ++batch) {
    auto got = gpio_->wait_events(events_, 0);
    if (!got) {
      ++counters_.gpio_errors;
      note_error(got.error().message);
      break;
    }
    for (std::size_t i = 0; i < *got; ++i) {
      const hal::GpioEvent& e = events_[i];
      if (button_ && static_cast<std::int32_t>(e.line) == g.button_line) button_->on_event(e);
      // The inputs share one active-low flag (the button's): PPS pulses are electrical rising
      // edges, so under an active-low request they arrive as logical falling ones.
      const hal::Edge pps_edge = inputs_active_low_ ? hal::Edge::kFalling : hal::Edge::kRising;
      if (static_cast<std::int32_t>(e.line) == g.pps_line && e.edge == pps_edge) {
        pps_.pulse(e.stamp_ns);
      }
    }
    if (*got < events_.size()) break;
  }
  if (button_) {
    if (button_->poll(now_ns)) {
      // Any press stops a running mission (the daemon's mission starts when the daemon does).
      if (inputs.running && !inputs.stopping) {
        actions.stop = true;
        ++counters_.button_stops;
        std::fprintf(stderr, "sylva: gpio: mission button pressed: stopping the mission\n");
      } else {
        std::fprintf(stderr, "sylva: gpio: mission button pressed while %s: ignored\n",
                     gpio::to_string(state_));
      }
    }
    counters_.button_presses = button_->presses();
    counters_.button_bounces = button_->bounces();
  }
  if (led_) {
    if (Status s = led_->update(*gpio_, state_, now_ns); !s) {
      ++counters_.gpio_errors;
      note_error(s.error().message);
    }
    counters_.led_writes = led_->writes();
  }
  counters_.pps_pulses = pps_.pulses();
  counters_.pps_outliers = pps_.outliers();
  counters_.pps_missed = pps_.missed();
}

PeripheralActions Peripherals::poll(const PeripheralInputs& inputs) {
  PeripheralActions actions;
  const StampNs now_ns = clock_->now_ns();
  if (listen_fd_ >= 0 && !can_) accept_peer();
  if (can_) poll_can(now_ns);
  if (heartbeat_mapped_ && heartbeat_seen_ && heartbeat_alive_ &&
      now_ns - last_heartbeat_ns_ > from_seconds(can_config_.heartbeat_timeout_s)) {
    heartbeat_alive_ = false;
    ++counters_.heartbeat_losses;
    std::fprintf(stderr,
                 "sylva: can: warning: robot base heartbeat lost: none for %g s "
                 "(can.heartbeat_timeout_s)\n",
                 can_config_.heartbeat_timeout_s);
  }
  if (inputs.packets != last_packets_) {
    last_packets_ = inputs.packets;
    last_packet_change_ns_ = now_ns;
  }
  const bool stale = now_ns - last_packet_change_ns_ > idle_after_ns_;
  const bool can_fault = bus_off_ || (heartbeat_seen_ && !heartbeat_alive_);
  state_ = pipeline_state(inputs, can_fault, stale);
  if (can_) {
    can::SylvaStatus status;
    status.state = static_cast<std::uint8_t>(state_);
    status.payloads = static_cast<std::uint32_t>(std::min<std::uint64_t>(inputs.payloads, 0xFFFF));
    status.deadline_misses =
        static_cast<std::uint32_t>(std::min<std::uint64_t>(inputs.deadline_misses, 0xFFFF));
    status.trees = inputs.trees_reconstructed;
    auto sent = status_sender_->tick(*can_, now_ns, status);
    if (!sent) note_error(sent.error().message);
  }
  counters_.status_sent = status_sender_->sent();
  counters_.status_failures = status_sender_->failures();
  if (gpio_) poll_gpio(now_ns, inputs, actions);
  return actions;
}

PeripheralInputs peripheral_inputs(const Runtime& runtime, bool stopping) {
  const RuntimeStatus status = runtime.status();
  PeripheralInputs in;
  in.running = true;
  in.stopping = stopping || runtime.ingest_done() || runtime.finished();
  in.packets = status.packets;
  in.payloads = status.payloads;
  in.deadline_misses = status.deadline_misses;
  in.trees_reconstructed = status.trees_reconstructed;
  in.degraded = status.level != rt::DegradeLevel::kNormal;
  return in;
}

void print_peripheral_counters(const char* who, const Peripherals& p) {
  const PeripheralCounters& c = p.counters();
  auto u = [](std::uint64_t v) { return static_cast<unsigned long long>(v); };
  if (p.has_can()) {
    std::printf(
        "  %s can: %llu frames: %llu mapped, %llu unmapped, %llu short, %llu remote; %llu bad; "
        "%llu error frames: %llu bus-off, %llu controller, %llu protocol, %llu no-ack, %llu lost "
        "arbitration, %llu transceiver, %llu restarts; %llu heartbeat losses; %llu status frames "
        "sent, %llu refused\n",
        who, u(c.can.frames), u(c.mapped), u(c.unmapped), u(c.short_frames), u(c.remote),
        u(c.can.bad_frames), u(c.can.error_frames), u(c.can.bus_off), u(c.can.controller_errors),
        u(c.can.protocol_errors), u(c.can.no_ack), u(c.can.lost_arbitration),
        u(c.can.transceiver_errors), u(c.can.restarts), u(c.heartbeat_losses), u(c.status_sent),
        u(c.status_failures));
    const can::RobotStatus& r = p.robot();
    std::printf("  %s can: robot base:", who);
    for (std::size_t i = 0; i < can::kRobotSignalCount; ++i) {
      std::printf("%s %s %g (%llu updates)", i ? "," : "",
                  can::to_string(static_cast<can::RobotSignal>(i)), r.value[i], u(r.updates[i]));
    }
    std::printf("\n");
  }
  if (p.has_gpio()) {
    const gpio::PpsEstimate& pps = p.pps();
    std::printf(
        "  %s gpio: %llu button presses (%llu bounces, %llu stops), %llu led writes, %llu errors; "
        "pps %llu pulses (%llu outliers, %llu missed), %s, offset %.0f ns, rate %.3f ppm\n",
        who, u(c.button_presses), u(c.button_bounces), u(c.button_stops), u(c.led_writes),
        u(c.gpio_errors), u(c.pps_pulses), u(c.pps_outliers), u(c.pps_missed),
        pps.locked ? "locked" : "not locked", pps.offset_ns, pps.rate_ppm);
  }
}

}  // namespace sylva
