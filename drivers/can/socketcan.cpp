// SocketCAN back-end: see socketcan.hpp.
#include "drivers/can/socketcan.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include "drivers/net/udp_socket.hpp"

namespace sylva::can {
namespace {

hal::CanFrame from_wire(const can_frame& w, StampNs stamp_ns) {
  hal::CanFrame f;
  f.error = (w.can_id & CAN_ERR_FLAG) != 0;
  f.extended = (w.can_id & CAN_EFF_FLAG) != 0;
  f.remote = (w.can_id & CAN_RTR_FLAG) != 0;
  f.id = f.error      ? (w.can_id & CAN_ERR_MASK)
         : f.extended ? (w.can_id & CAN_EFF_MASK)
                      : (w.can_id & CAN_SFF_MASK);
  f.dlc = w.can_dlc;
  std::memcpy(f.data.data(), w.data, 8);
  f.stamp_ns = stamp_ns;
  return f;
}

}  // namespace

Result<SocketCanBus> SocketCanBus::open(const std::string& interface) {
  const std::string where = "can " + interface;
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) return fail(ErrorCode::kIo, where + ": socket(PF_CAN): " + std::strerror(errno));
  SocketCanBus bus(fd, interface);
  ifreq ifr{};
  if (interface.empty() || interface.size() >= sizeof(ifr.ifr_name)) {
    return fail(ErrorCode::kInvalidArgument, where + ": expected an interface name (e.g. can0)");
  }
  std::memcpy(ifr.ifr_name, interface.c_str(), interface.size() + 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) != 0) {
    return fail(ErrorCode::kIo, where + ": no such interface: " + std::strerror(errno));
  }
  const can_err_mask_t all_errors = CAN_ERR_MASK;
  if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &all_errors, sizeof(all_errors)) != 0) {
    return fail(ErrorCode::kIo, where + ": CAN_RAW_ERR_FILTER: " + std::strerror(errno));
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    return fail(ErrorCode::kIo, where + ": bind: " + std::strerror(errno));
  }
  return bus;
}

SocketCanBus SocketCanBus::adopt(int fd, std::string name) {
  return SocketCanBus(fd, std::move(name));
}

SocketCanBus::SocketCanBus(SocketCanBus&& other) noexcept { *this = std::move(other); }

SocketCanBus& SocketCanBus::operator=(SocketCanBus&& other) noexcept {
  if (this == &other) return *this;
  if (fd_ >= 0) ::close(fd_);
  fd_ = std::exchange(other.fd_, -1);
  name_ = std::move(other.name_);
  counters_ = other.counters_;
  bus_off_ = other.bus_off_;
  return *this;
}

SocketCanBus::~SocketCanBus() {
  if (fd_ >= 0) ::close(fd_);
}

bool count_error_frame(const hal::CanFrame& f, CanCounters& c, bool bus_off) {
  ++c.error_frames;
  if ((f.id & CAN_ERR_BUSOFF) != 0) {
    ++c.bus_off;
    bus_off = true;
  }
  if ((f.id & CAN_ERR_CRTL) != 0) ++c.controller_errors;
  if ((f.id & CAN_ERR_PROT) != 0) ++c.protocol_errors;
  if ((f.id & CAN_ERR_ACK) != 0) ++c.no_ack;
  if ((f.id & CAN_ERR_LOSTARB) != 0) ++c.lost_arbitration;
  if ((f.id & CAN_ERR_TRX) != 0) ++c.transceiver_errors;
  if ((f.id & CAN_ERR_RESTARTED) != 0) {
    ++c.restarts;
    bus_off = false;
  }
  return bus_off;
}

void SocketCanBus::count_error(const hal::CanFrame& f) {
  bus_off_ = count_error_frame(f, counters_, bus_off_);
}

Result<std::size_t> SocketCanBus::receive(std::span<hal::CanFrame> out, int timeout_ms) {
  std::size_t n = 0;
  if (timeout_ms != 0) {
    pollfd p{fd_, POLLIN, 0};
    const int rc = ::poll(&p, 1, timeout_ms);
    if (rc < 0 && errno != EINTR) {
      return fail(ErrorCode::kIo, "can " + name_ + ": poll: " + std::strerror(errno));
    }
    if (rc <= 0) return n;
  }
  while (n < out.size()) {
    can_frame w{};
    const ssize_t got = ::recv(fd_, &w, sizeof(w), MSG_DONTWAIT | MSG_TRUNC);
    if (got < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) break;
      return fail(ErrorCode::kIo, "can " + name_ + ": recv: " + std::strerror(errno));
    }
    if (got == 0) break;  // peer closed (socket pair)
    if (static_cast<std::size_t>(got) != sizeof(w) || w.can_dlc > 8) {
      ++counters_.bad_frames;  // a CAN FD frame or garbage
      continue;
    }
    const hal::CanFrame f = from_wire(w, net::realtime_now_ns());
    if (f.error) {
      count_error(f);
    } else {
      ++counters_.frames;
    }
    out[n++] = f;
  }
  return n;
}

Status SocketCanBus::send(const hal::CanFrame& frame) {
  if (frame.dlc > 8) return fail(ErrorCode::kInvalidArgument, "can " + name_ + ": dlc > 8");
  can_frame w{};
  w.can_id =
      frame.extended ? ((frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (frame.id & CAN_SFF_MASK);
  if (frame.remote) w.can_id |= CAN_RTR_FLAG;
  w.can_dlc = frame.dlc;
  std::memcpy(w.data, frame.data.data(), 8);
  // MSG_NOSIGNAL: a unix peer that went away is an EPIPE to count, not a SIGPIPE that kills.
  const ssize_t sent = ::send(fd_, &w, sizeof(w), MSG_DONTWAIT | MSG_NOSIGNAL);
  if (sent != static_cast<ssize_t>(sizeof(w))) {
    ++counters_.send_failures;
    return fail(ErrorCode::kIo, "can " + name_ + ": send id " + std::to_string(frame.id) + ": " +
                                    (sent < 0 ? std::strerror(errno) : "short write"));
  }
  ++counters_.sent;
  return ok_status();
}

}  // namespace sylva::can
