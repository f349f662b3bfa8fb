// `candump -l` logs: the line parser, and a hal::CanBus back-end that replays a log at its
// recorded timing on a hal::Clock (any speed), recording what is sent to it.
//
// A log line (can-utils' log format): "(SECONDS.MICROS) IFACE FRAME", FRAME being
//   III#DATA   standard id (3 hex digits), DATA 0..8 bytes as hex pairs ('.' separators allowed)
//   IIIIIIII#DATA  extended id (8 hex digits); error frames have CAN_ERR_FLAG (0x20000000) set
//   III#R[len] a remote frame
// CAN FD lines ("##") are valid logs but unsupported here (classic CAN only): kUnsupported.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/result.hpp"
#include "drivers/hal/can_bus.hpp"
#include "drivers/hal/clock.hpp"

namespace sylva::can {

struct CandumpRecord {
  StampNs stamp_ns = 0;
  std::string_view interface;  ///< views the line
  hal::CanFrame frame;
};

/// Parses one log line; `line_number` names it in errors.
Result<CandumpRecord> parse_candump_line(std::string_view line, std::size_t line_number = 0);

/// Formats a frame as a log line (the inverse of parse_candump_line).
std::string format_candump_line(const hal::CanFrame& frame, std::string_view interface);

class CandumpReplayBus final : public hal::CanBus {
 public:
  /// Reads the whole log; a malformed line fails naming the file and line. Empty lines skipped.
  static Result<CandumpReplayBus> open(const std::string& path, hal::Clock& clock,
                                       double speed = 1.0);
  /// The same from text.
  static Result<CandumpReplayBus> from_text(std::string_view text, const std::string& name,
                                            hal::Clock& clock, double speed = 1.0);

  /// Frames whose recorded time (relative to the first, divided by speed) has come on the clock
  /// since the first receive(); waits up to timeout_ms for the next one.
  Result<std::size_t> receive(std::span<hal::CanFrame> out, int timeout_ms) override;
  /// Records the frame (tests read sent()).
  Status send(const hal::CanFrame& frame) override;

  [[nodiscard]] bool finished() const { return next_ >= frames_.size(); }
  [[nodiscard]] std::size_t size() const { return frames_.size(); }
  [[nodiscard]] const std::vector<hal::CanFrame>& sent() const { return sent_; }

 private:
  CandumpReplayBus(hal::Clock& clock, double speed) : clock_(&clock), speed_(speed) {}

  hal::Clock* clock_;
  double speed_;
  std::vector<hal::CanFrame> frames_;
  std::size_t next_ = 0;
  bool started_ = false;
  StampNs start_clock_ns_ = 0;
  std::vector<hal::CanFrame> sent_;
};

}  // namespace sylva::can
