// hal::CanBus: the robot base's CAN bus as the pipeline sees it (classic CAN 2.0 frames), whatever
// carries them: SocketCAN (drivers/can/socketcan.hpp), a candump log replay
// (drivers/can/candump.hpp) or a test's socket pair. Virtual per batch of frames.
#pragma once

#include <array>
#include <cstdint>
#include <span>

#include "core/base/result.hpp"
#include "core/base/types.hpp"

namespace sylva::hal {

struct CanFrame {
  std::uint32_t id = 0;  ///< 11-bit or (extended) 29-bit identifier; error class for error frames
  bool extended = false;
  bool remote = false;   ///< RTR
  bool error = false;    ///< an error frame (SocketCAN CAN_ERR_FLAG): id holds the error class
  std::uint8_t dlc = 0;  ///< 0..8
  std::array<std::uint8_t, 8> data{};
  StampNs stamp_ns = 0;  ///< receive time (CLOCK_REALTIME) or the log's time
};

class CanBus {
 public:
  virtual ~CanBus() = default;
  /// Waits up to `timeout_ms` (0: do not wait) and fills `out` with the frames that arrived;
  /// returns how many. No allocation.
  virtual Result<std::size_t> receive(std::span<CanFrame> out, int timeout_ms) = 0;
  /// Sends one frame.
  virtual Status send(const CanFrame& frame) = 0;
};

}  // namespace sylva::hal
