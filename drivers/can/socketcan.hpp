// The SocketCAN back-end of hal::CanBus: a raw CAN socket (PF_CAN, CAN_RAW) bound to an interface,
// receiving error frames too (CAN_RAW_ERR_FILTER = every class), which it counts by class (bus-off,
// controller, protocol, no ACK, ...). The same code runs over any file descriptor that carries
// whole `struct can_frame`s per read, which is how the tests drive it (socketpair SOCK_SEQPACKET).
#pragma once

#include <cstdint>
#include <string>

#include "drivers/hal/can_bus.hpp"

namespace sylva::can {

struct CanCounters {
  std::uint64_t frames = 0;  ///< data and remote frames received
  std::uint64_t sent = 0;
  std::uint64_t send_failures = 0;  ///< the bus refused a frame (ENOBUFS: tx queue full, bus-off)
  std::uint64_t error_frames = 0;
  std::uint64_t bus_off = 0;
  std::uint64_t controller_errors = 0;  ///< CAN_ERR_CRTL: error passive/warning, overflows
  std::uint64_t protocol_errors = 0;    ///< CAN_ERR_PROT
  std::uint64_t no_ack = 0;             ///< CAN_ERR_ACK
  std::uint64_t lost_arbitration = 0;
  std::uint64_t transceiver_errors = 0;
  std::uint64_t restarts = 0;    ///< CAN_ERR_RESTARTED: the controller came back
  std::uint64_t bad_frames = 0;  ///< a read that was not one can_frame, or dlc > 8: dropped
};

/// Counts one error frame (its id holds the CAN_ERR_* class bits) in `counters`; returns the
/// bus-off state after it, given the one before (bus-off sets it, a restart clears it). Shared by
/// SocketCanBus and the daemon's peripherals, which count error frames from any back-end.
bool count_error_frame(const hal::CanFrame& frame, CanCounters& counters, bool bus_off);

class SocketCanBus final : public hal::CanBus {
 public:
  /// Opens a raw CAN socket on `interface` (e.g. "can0") with every error class enabled.
  static Result<SocketCanBus> open(const std::string& interface);
  /// Takes ownership of `fd`, a socket that carries one struct can_frame per datagram.
  static SocketCanBus adopt(int fd, std::string name);

  SocketCanBus(SocketCanBus&& other) noexcept;
  SocketCanBus& operator=(SocketCanBus&& other) noexcept;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;
  ~SocketCanBus() override;

  Result<std::size_t> receive(std::span<hal::CanFrame> out, int timeout_ms) override;
  Status send(const hal::CanFrame& frame) override;

  [[nodiscard]] const CanCounters& counters() const { return counters_; }
  /// Whether the last error frame said bus-off and no restart has been seen since.
  [[nodiscard]] bool bus_off() const { return bus_off_; }

 private:
  SocketCanBus(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}
  void count_error(const hal::CanFrame& frame);

  int fd_ = -1;
  std::string name_;
  CanCounters counters_;
  bool bus_off_ = false;
};

}  // namespace sylva::can
