// Hardware-in-the-loop CAN: re-sends a `candump -l` log's frames (data, remote and error frames)
// at their recorded timing to a daemon's `can.interface = "unix:PATH"` socket (a Unix
// SOCK_SEQPACKET socket carrying one struct can_frame per datagram), and reads back what the
// daemon sends on it meanwhile: sylva's status frames (drivers/can/can_mapping.hpp).
#pragma once

#include <cstdint>
#include <string>

#include "core/base/result.hpp"
#include "drivers/can/can_mapping.hpp"
#include "drivers/hal/clock.hpp"

namespace sylva::replay {

struct CanLogSendOptions {
  double speed = 1.0;
  double max_seconds = -1.0;              ///< >= 0: only the first N recorded seconds
  std::uint32_t status_frame_id = 0x5A0;  ///< which received frames are sylva's status
  /// After the last frame, keep reading the daemon's frames this long (wall seconds).
  double linger_s = 0.0;
};

struct CanLogSendReport {
  std::uint64_t frames = 0;         ///< frames sent (error frames included)
  std::uint64_t error_frames = 0;   ///< of which error frames
  std::uint64_t refused = 0;        ///< sends that failed (the daemon's socket full or gone)
  std::uint64_t received = 0;       ///< frames the daemon sent back
  std::uint64_t status_frames = 0;  ///< of which status frames (options.status_frame_id)
  can::SylvaStatus last_status;     ///< the last status frame's contents
  std::uint8_t last_counter = 0;
  double recorded_s = 0.0;
  double wall_s = 0.0;
  double max_late_ms = 0.0;
};

/// Connects to `unix_path` and sends the log at its timing on `clock`, the first frame at once.
Result<CanLogSendReport> send_candump_log(const std::string& log_path, const std::string& unix_path,
                                          const CanLogSendOptions& options, hal::Clock& clock);

}  // namespace sylva::replay
