// candump log -> unix CAN socket: see can_log_replay.hpp.
#include "drivers/replay/can_log_replay.hpp"

#include <linux/can.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>

#include "drivers/can/candump.hpp"
#include "drivers/can/socketcan.hpp"

namespace sylva::replay {
namespace {

/// The wire form of a frame, error frames included (SocketCanBus::send sends data frames only).
can_frame to_wire(const hal::CanFrame& f) {
  can_frame w{};
  if (f.error) {
    w.can_id = (f.id & CAN_ERR_MASK) | CAN_ERR_FLAG;
  } else if (f.extended) {
    w.can_id = (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
  } else {
    w.can_id = f.id & CAN_SFF_MASK;
  }
  if (f.remote) w.can_id |= CAN_RTR_FLAG;
  w.can_dlc = f.dlc;
  std::memcpy(w.data, f.data.data(), 8);
  return w;
}

}  // namespace

Result<CanLogSendReport> send_candump_log(const std::string& log_path, const std::string& unix_path,
                                          const CanLogSendOptions& options, hal::Clock& clock) {
  auto log = can::CandumpReplayBus::open(log_path, clock, options.speed);
  if (!log) return std::move(log).error();
  sockaddr_un addr{};
  if (unix_path.empty() || unix_path.size() >= sizeof(addr.sun_path)) {
    return fail(ErrorCode::kInvalidArgument, "--can-unix: expected a socket path");
  }
  const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(ErrorCode::kIo, std::string("socket: ") + std::strerror(errno));
  // The bus owns fd from here (closed on every return); sends go on the raw fd (error frames).
  can::SocketCanBus bus = can::SocketCanBus::adopt(fd, "unix:" + unix_path);
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, unix_path.c_str(), unix_path.size() + 1);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    return fail(ErrorCode::kIo,
                "unix " + unix_path + ": connect: " + std::strerror(errno) +
                    " (is `sylva run` listening with can.interface = \"unix:" + unix_path + "\"?)");
  }
  CanLogSendReport report;
  std::array<hal::CanFrame, 64> batch{};
  auto read_back = [&]() -> Status {
    for (;;) {
      auto got = bus.receive(batch, 0);
      if (!got) return std::move(got).error();
      for (std::size_t i = 0; i < *got; ++i) {
        const hal::CanFrame& f = batch[i];
        ++report.received;
        if (f.error || f.remote || f.id != options.status_frame_id || f.dlc < 8) continue;
        ++report.status_frames;
        report.last_status.state = f.data[0];
        report.last_status.payloads = static_cast<std::uint32_t>(f.data[1] | (f.data[2] << 8));
        report.last_status.deadline_misses =
            static_cast<std::uint32_t>(f.data[3] | (f.data[4] << 8));
        report.last_status.trees = static_cast<std::uint32_t>(f.data[5] | (f.data[6] << 8));
        report.last_counter = f.data[7];
      }
      if (*got < batch.size()) return ok_status();
    }
  };
  const StampNs start_ns = clock.now_ns();
  bool have_first = false;
  StampNs first_log_ns = 0, last_log_ns = 0;
  bool done = false;
  while (!done && !log->finished()) {
    auto got = log->receive(batch, 20);  // waits up to 20 ms for the next frame's time
    if (!got) return std::move(got).error();
    const StampNs now_ns = clock.now_ns();
    const std::size_t n = *got;
    // Copy out before read_back() reuses the batch.
    std::array<hal::CanFrame, 64> due = batch;
    for (std::size_t i = 0; i < n; ++i) {
      const hal::CanFrame& f = due[i];
      if (!have_first) {
        have_first = true;
        first_log_ns = f.stamp_ns;
      }
      const double recorded_s = to_seconds(f.stamp_ns - first_log_ns);
      if (options.max_seconds >= 0.0 && recorded_s > options.max_seconds) {
        done = true;
        break;
      }
      last_log_ns = f.stamp_ns;
      const double due_ms = static_cast<double>(start_ns) / 1e6 + recorded_s * 1e3 / options.speed;
      const double late_ms = static_cast<double>(now_ns) / 1e6 - due_ms;
      if (late_ms > report.max_late_ms) report.max_late_ms = late_ms;
      const can_frame w = to_wire(f);
      if (::send(fd, &w, sizeof(w), MSG_NOSIGNAL) != static_cast<ssize_t>(sizeof(w))) {
        ++report.refused;
        if (errno == EPIPE || errno == ECONNRESET) {
          return fail(ErrorCode::kIo, "unix " + unix_path + ": the daemon closed the socket");
        }
        continue;
      }
      ++report.frames;
      if (f.error) ++report.error_frames;
    }
    if (auto s = read_back(); !s) return std::move(s).error();
  }
  const StampNs linger_end = clock.now_ns() + from_seconds(options.linger_s);
  while (clock.now_ns() < linger_end) {
    clock.sleep_until_ns(std::min(linger_end, clock.now_ns() + 20'000'000));
    if (auto s = read_back(); !s) return std::move(s).error();
  }
  if (auto s = read_back(); !s) return std::move(s).error();
  report.recorded_s = to_seconds(last_log_ns - first_log_ns);
  report.wall_s = to_seconds(clock.now_ns() - start_ns);
  return report;
}

}  // namespace sylva::replay
