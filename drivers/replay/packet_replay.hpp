// Hardware-in-the-loop replay, the sending side: a sylva recording (MCAP) or a pcap capture sent
// over real sockets at its recorded timing (or S times faster) - LiDAR packets as UDP datagrams
// to the sensor's address, odometry and pose-graph updates over the pose protocol
// (drivers/pose/pose_protocol.hpp) - so the unchanged daemon receives them through its live
// socket drivers. Timing: message i is sent at start + (t_i - t_0) / speed on the given clock;
// how late each send was is measured and reported.
#pragma once

#include <cstdint>
#include <string>

#include "core/base/result.hpp"
#include "drivers/hal/clock.hpp"

namespace sylva::replay {

struct ReplayTargets {
  std::string lidar_host = "127.0.0.1";
  std::uint16_t lidar_port = 2368;
  /// Pose protocol destination: a UDP port (> 0) on pose_host, or a Unix datagram socket; both
  /// empty/0 = poses are not sent.
  std::string pose_host = "127.0.0.1";
  std::uint16_t pose_port = 0;
  std::string pose_unix_path;
};

struct ReplaySendOptions {
  double speed = 1.0;           ///< > 0
  double max_seconds = -1.0;    ///< stop after this much recorded time; < 0 = all
  std::uint16_t pcap_port = 0;  ///< pcap: only datagrams to this port (0 = every UDP datagram)
};

struct ReplaySendReport {
  std::uint64_t packets = 0;
  std::uint64_t odometry = 0;
  std::uint64_t graph_updates = 0;
  std::uint64_t pose_datagrams = 0;
  std::uint64_t skipped = 0;  ///< other topics, other ports, bad messages
  std::uint64_t refused = 0;  ///< datagrams the destination refused (nobody listening)
  double recorded_s = 0.0;    ///< span of recorded time sent
  double wall_s = 0.0;        ///< how long the sending took
  double max_late_ms = 0.0;   ///< the latest any datagram went out after its due time
};

/// Sends a sylva recording's packets and poses at their log times.
Result<ReplaySendReport> send_recording(const std::string& path, const ReplayTargets& targets,
                                        const ReplaySendOptions& options, hal::Clock& clock);

/// Sends a pcap capture's UDP payloads at their capture times to targets.lidar_port.
Result<ReplaySendReport> send_pcap(const std::string& path, const ReplayTargets& targets,
                                   const ReplaySendOptions& options, hal::Clock& clock);

}  // namespace sylva::replay
