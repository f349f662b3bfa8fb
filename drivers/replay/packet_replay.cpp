// Hardware-in-the-loop replay over sockets: see packet_replay.hpp.
#include "drivers/replay/packet_replay.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <variant>
#include <vector>

#include "drivers/lidar/pcap.hpp"
#include "drivers/mcap/recording.hpp"
#include "drivers/net/udp_socket.hpp"
#include "drivers/pose/pose_protocol.hpp"

namespace sylva::replay {
namespace {

// Paces sends on `clock`: due(t) = start + (t - t0) / speed; tracks the worst lateness.
class Pacer {
 public:
  Pacer(hal::Clock& clock, double speed) : clock_(&clock), speed_(speed) {}
  void wait(StampNs t_ns) {
    if (!started_) {
      started_ = true;
      t0_ = t_ns;
      start_ = clock_->now_ns();
    }
    const StampNs due =
        start_ + static_cast<StampNs>(std::llround(static_cast<double>(t_ns - t0_) / speed_));
    clock_->sleep_until_ns(due);
    const StampNs late = clock_->now_ns() - due;
    max_late_ns_ = std::max(max_late_ns_, late);
    last_ = t_ns;
  }
  [[nodiscard]] double recorded_s() const {
    return started_ ? static_cast<double>(last_ - t0_) * 1e-9 : 0.0;
  }
  [[nodiscard]] double wall_s() const {
    return started_ ? static_cast<double>(clock_->now_ns() - start_) * 1e-9 : 0.0;
  }
  [[nodiscard]] double max_late_ms() const { return static_cast<double>(max_late_ns_) * 1e-6; }
  [[nodiscard]] bool past(StampNs t_ns, double max_seconds) const {
    return started_ && max_seconds >= 0.0 && static_cast<double>(t_ns - t0_) * 1e-9 > max_seconds;
  }

 private:
  hal::Clock* clock_;
  double speed_;
  bool started_ = false;
  StampNs t0_ = 0, start_ = 0, last_ = 0;
  StampNs max_late_ns_ = 0;
};

Status check_options(const ReplaySendOptions& options) {
  if (!(options.speed > 0.0)) {
    return fail(ErrorCode::kInvalidArgument,
                "replay: speed must be > 0, found " + std::to_string(options.speed));
  }
  return ok_status();
}

}  // namespace

Result<ReplaySendReport> send_recording(const std::string& path, const ReplayTargets& targets,
                                        const ReplaySendOptions& options, hal::Clock& clock) {
  if (Status s = check_options(options); !s) return std::move(s).error();
  recording::RecordingReader reader;
  if (Status s = reader.open(path); !s) return std::move(s).error();
  auto lidar = net::UdpSender::open(targets.lidar_host, targets.lidar_port);
  if (!lidar) return std::move(lidar).error();
  std::optional<net::UdpSender> poses;
  if (targets.pose_port > 0 || !targets.pose_unix_path.empty()) {
    auto p = targets.pose_unix_path.empty()
                 ? net::UdpSender::open(targets.pose_host, targets.pose_port)
                 : net::UdpSender::open_unix(targets.pose_unix_path);
    if (!p) return std::move(p).error();
    poses.emplace(std::move(*p));
  }
  ReplaySendReport report;
  Pacer pacer(clock, options.speed);
  std::array<std::byte, pose::kOdometryDatagramBytes> odometry{};
  std::vector<std::byte> fragment(pose::kMaxDatagramBytes);
  std::uint32_t pose_sequence = 0;
  for (;;) {
    auto next = reader.next();
    if (!next) return std::move(next).error();
    if (!next->has_value()) break;
    const recording::RecordingMessage& m = **next;
    if (const auto* packet = std::get_if<recording::LidarPacketMessage>(&m)) {
      if (pacer.past(packet->stamp_ns, options.max_seconds)) break;
      pacer.wait(packet->stamp_ns);
      if (Status s = lidar->send(packet->payload); !s) return std::move(s).error();
      ++report.packets;
    } else if (const auto* odo = std::get_if<recording::OdometryMessage>(&m)) {
      if (!poses) {
        ++report.skipped;
        continue;
      }
      if (pacer.past(odo->pose.stamp_ns, options.max_seconds)) break;
      pacer.wait(odo->pose.stamp_ns);
      pose::encode_odometry(odo->pose, pose_sequence++, odometry);
      if (Status s = poses->send(odometry); !s) return std::move(s).error();
      ++report.odometry;
      ++report.pose_datagrams;
    } else if (const auto* graph = std::get_if<recording::PoseGraphMessage>(&m)) {
      if (!poses) {
        ++report.skipped;
        continue;
      }
      if (pacer.past(graph->log_time_ns, options.max_seconds)) break;
      pacer.wait(graph->log_time_ns);
      const std::size_t fragments = pose::fragment_count(graph->keyframes.size());
      if (fragments > 65535) {
        return fail(ErrorCode::kCapacity, path + ": pose graph " +
                                              std::to_string(graph->graph_version) +
                                              " has more keyframes than the protocol carries");
      }
      for (std::size_t f = 0; f < fragments; ++f) {
        const std::size_t n =
            pose::encode_graph_fragment(graph->graph_version, graph->keyframes,
                                        static_cast<std::uint16_t>(f), pose_sequence++, fragment);
        if (Status s = poses->send(std::span(fragment).first(n)); !s) return std::move(s).error();
        ++report.pose_datagrams;
      }
      ++report.graph_updates;
    } else {
      ++report.skipped;
    }
  }
  report.refused = lidar->refused() + (poses ? poses->refused() : 0);
  report.recorded_s = pacer.recorded_s();
  report.wall_s = pacer.wall_s();
  report.max_late_ms = pacer.max_late_ms();
  return report;
}

Result<ReplaySendReport> send_pcap(const std::string& path, const ReplayTargets& targets,
                                   const ReplaySendOptions& options, hal::Clock& clock) {
  if (Status s = check_options(options); !s) return std::move(s).error();
  auto file = lidar::read_pcap(path);
  if (!file) return std::move(file).error();
  auto lidar = net::UdpSender::open(targets.lidar_host, targets.lidar_port);
  if (!lidar) return std::move(lidar).error();
  ReplaySendReport report;
  Pacer pacer(clock, options.speed);
  for (const lidar::PcapPacket& p : file->packets) {
    if (options.pcap_port != 0 && p.dst_port != options.pcap_port) {
      ++report.skipped;
      continue;
    }
    if (pacer.past(p.stamp_ns, options.max_seconds)) break;
    pacer.wait(p.stamp_ns);
    if (Status s = lidar->send(p.payload); !s) return std::move(s).error();
    ++report.packets;
  }
  report.refused = lidar->refused();
  report.recorded_s = pacer.recorded_s();
  report.wall_s = pacer.wall_s();
  report.max_late_ms = pacer.max_late_ms();
  return report;
}

}  // namespace sylva::replay
