// From CAN frames to named robot signals (heartbeat, state, battery, wheel odometry), by a
// mapping the configuration gives as one text spec per signal:
//
//   "ID BYTE_OFFSET BYTE_LENGTH le|be u|s SCALE [OFFSET]"   e.g. "0x101 0 2 le u 0.01"
//
// ID is the frame identifier (decimal or 0x hex; above 0x7FF it is an extended id), the value's
// bytes are BYTE_LENGTH (1..8) bytes from BYTE_OFFSET, little (le) or big (be) endian, unsigned
// (u) or two's-complement signed (s); value = raw x SCALE + OFFSET. An empty spec disables the
// signal. And sylva's own status frame, sent at a fixed rate (StatusFrameSender). Pure.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/base/result.hpp"
#include "drivers/hal/can_bus.hpp"

namespace sylva::can {

struct SignalSpec {
  bool enabled = false;
  std::uint32_t frame_id = 0;
  bool extended = false;
  std::uint8_t byte_offset = 0;
  std::uint8_t byte_length = 1;
  bool little_endian = true;
  bool is_signed = false;
  double scale = 1.0;
  double offset = 0.0;
};

/// Parses a signal spec (see the header comment); `what` names it in errors (the config key).
Result<SignalSpec> parse_signal_spec(std::string_view text, const std::string& what);

/// The signal's value in `frame`, or nothing when the frame is not its frame or too short.
bool extract_signal(const SignalSpec& spec, const hal::CanFrame& frame, double& value);

enum class RobotSignal : std::uint8_t {
  kHeartbeat,
  kState,
  kBatteryV,
  kWheelLeftMps,
  kWheelRightMps
};
inline constexpr std::size_t kRobotSignalCount = 5;
const char* to_string(RobotSignal signal);

/// The latest value of each robot signal, its stamp, and the frames that matched nothing.
struct RobotStatus {
  std::array<double, kRobotSignalCount> value{};
  std::array<StampNs, kRobotSignalCount> stamp_ns{};
  std::array<std::uint64_t, kRobotSignalCount> updates{};
  std::uint64_t unmapped_frames = 0;
  std::uint64_t short_frames = 0;  ///< a mapped id whose dlc is too short for the signal
};

/// Whether the robot base's heartbeat was received within `timeout_ns` (can.heartbeat_timeout_s)
/// before `now_ns`, on the clock of the frames' stamps.
inline bool heartbeat_alive(const RobotStatus& status, StampNs now_ns, StampNs timeout_ns) {
  const auto i = static_cast<std::size_t>(RobotSignal::kHeartbeat);
  return status.updates[i] > 0 && now_ns - status.stamp_ns[i] <= timeout_ns;
}

class CanMapping {
 public:
  CanMapping() = default;
  explicit CanMapping(const std::array<SignalSpec, kRobotSignalCount>& specs) : specs_(specs) {}

  /// Applies one received data frame to `status` (error and remote frames are ignored).
  void apply(const hal::CanFrame& frame, RobotStatus& status) const;

  [[nodiscard]] const std::array<SignalSpec, kRobotSignalCount>& specs() const { return specs_; }

 private:
  std::array<SignalSpec, kRobotSignalCount> specs_{};
};

/// sylva's status frame (8 bytes, little endian): state u8, payloads completed u16, deadline misses
/// u16, trees reconstructed u16, rolling counter u8.
struct SylvaStatus {
  std::uint8_t state = 0;
  std::uint32_t payloads = 0;
  std::uint32_t deadline_misses = 0;
  std::uint32_t trees = 0;
};

hal::CanFrame encode_status_frame(std::uint32_t frame_id, const SylvaStatus& status,
                                  std::uint8_t counter);

/// Sends the status frame every `period_ns` on the clock the caller passes to tick(); a late tick
/// sends once and re-phases (no burst of catch-up frames).
class StatusFrameSender {
 public:
  StatusFrameSender(std::uint32_t frame_id, StampNs period_ns)
      : frame_id_(frame_id), period_ns_(period_ns) {}

  /// Sends when due; returns whether it sent.
  Result<bool> tick(hal::CanBus& bus, StampNs now_ns, const SylvaStatus& status);

  [[nodiscard]] std::uint64_t sent() const { return sent_; }
  [[nodiscard]] std::uint64_t failures() const { return failures_; }

 private:
  std::uint32_t frame_id_;
  StampNs period_ns_;
  bool started_ = false;
  StampNs next_ns_ = 0;
  std::uint8_t counter_ = 0;
  std::uint64_t sent_ = 0;
  std::uint64_t failures_ = 0;
};

}  // namespace sylva::can
