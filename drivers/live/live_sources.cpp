// Live HAL back-ends from the configuration: see live_sources.hpp.
#include "drivers/live/live_sources.hpp"

#include <fstream>
#include <sstream>

namespace sylva::live {
namespace {

// The error of a socket that could not be opened, prefixed with the keys that name it.
Error with_keys(Error e, const std::string& keys) {
  e.message = keys + ": " + e.message;
  return e;
}

}  // namespace

Result<LiveSources> open_live_sources(const DriversConfig& config, std::size_t max_keyframes,
                                      const hal::Clock& monotonic_clock) {
  LiveSources out;
  const LidarConfig& l = config.lidar;
  if (l.model == LidarModel::kHesaiXt32) {
    if (l.calibration_file.empty()) {
      out.model = lidar::xt32_nominal_model();
    } else {
      auto m = lidar::xt32_model_from_csv(l.calibration_file);
      if (!m) return with_keys(std::move(m).error(), "lidar.calibration_file");
      out.model = *m;
      std::ifstream in(l.calibration_file);
      std::ostringstream text;
      text << in.rdbuf();
      out.calibration_csv = text.str();
    }
  } else {
    out.model = lidar::vlp16_model();
  }
  lidar::LidarUdpOptions lo;
  lo.model = out.model;
  lo.decode.return_mode = l.return_mode;
  lo.socket.bind_address = l.bind_address;
  lo.socket.port = static_cast<std::uint16_t>(l.data_port);
  lo.socket.receive_buffer_bytes = l.receive_buffer_bytes;
  lo.socket.batch_datagrams = static_cast<std::uint32_t>(l.receive_batch_datagrams);
  lo.link_timeout_s = l.link_timeout_s;
  lo.sequence_reset_threshold = static_cast<std::uint64_t>(l.sequence_reset_packets);
  auto lidar_source = lidar::UdpLidarSource::open(lo, monotonic_clock);
  if (!lidar_source) {
    return with_keys(std::move(lidar_source).error(),
                     "lidar.bind_address:lidar.data_port = " + l.bind_address + ":" +
                         std::to_string(l.data_port));
  }
  out.lidar = std::move(*lidar_source);
  // VLP-16 position packets on their own port (lidar.position_port; 0 = off; not for the XT32).
  std::string position;
  if (l.model == LidarModel::kVelodyneVlp16 && l.position_port > 0) {
    net::UdpReceiverOptions ps;
    ps.bind_address = l.bind_address;
    ps.port = static_cast<std::uint16_t>(l.position_port);
    auto receiver = lidar::Vlp16PositionReceiver::open(ps);
    if (!receiver) {
      return with_keys(std::move(receiver).error(),
                       "lidar.bind_address:lidar.position_port = " + l.bind_address + ":" +
                           std::to_string(l.position_port));
    }
    position = ", position udp " + l.bind_address + ":" + std::to_string((*receiver)->port());
    out.lidar->attach_position_receiver(std::move(*receiver));
  }

  const PoseInputConfig& p = config.poses;
  pose::PoseReceiverOptions po;
  std::string pose_keys;
  if (p.udp_port > 0) {
    po.bind_address = p.bind_address;
    po.port = static_cast<std::uint16_t>(p.udp_port);
    pose_keys =
        "poses.bind_address:poses.udp_port = " + p.bind_address + ":" + std::to_string(p.udp_port);
  } else {
    po.unix_path = p.socket_path;
    pose_keys = "poses.socket_path = \"" + p.socket_path + "\" (poses.udp_port = 0)";
  }
  po.receive_buffer_bytes = p.receive_buffer_bytes;
  po.max_keyframes = max_keyframes;
  auto pose_source = pose::UdpPoseSource::open(po);
  if (!pose_source) return with_keys(std::move(pose_source).error(), pose_keys);
  out.poses = std::move(*pose_source);
  out.description =
      "lidar udp " + l.bind_address + ":" + std::to_string(out.lidar->port()) + " (" +
      out.lidar->sensor_model() + ")" + position + ", poses " +
      (p.udp_port > 0 ? "udp " + p.bind_address + ":" + std::to_string(out.poses->port())
                      : "unix " + p.socket_path);
  return out;
}

// --- IdleEnd ----------------------------------------------------------------------------------

IdleEnd::IdleEnd(hal::LidarSource& lidar, hal::PoseSource& poses, const hal::Clock& clock,
                 double idle_end_s)
    : inner_lidar_(&lidar),
      inner_poses_(&poses),
      clock_(&clock),
      idle_end_ns_(idle_end_s > 0.0 ? from_seconds(idle_end_s) : 0) {}

void IdleEnd::activity(bool received) {
  const StampNs now = clock_->now_ns();
  if (received) {
    started_ = true;
    last_activity_ns_ = now;
  } else if (started_ && idle_end_ns_ > 0 && now - last_activity_ns_ >= idle_end_ns_) {
    ended_ = true;
  }
}

Result<std::size_t> IdleEnd::Lidar::receive(std::span<hal::PacketSlot> out, StampNs timeout_ns) {
  if (owner_->ended_) return std::size_t{0};
  auto got = owner_->inner_lidar_->receive(out, timeout_ns);
  if (got) owner_->activity(*got > 0);
  return got;
}

hal::LinkState IdleEnd::Lidar::link_state() const noexcept {
  return owner_->ended_ ? hal::LinkState::kEnded : owner_->inner_lidar_->link_state();
}

hal::LidarSourceCounters IdleEnd::Lidar::counters() const noexcept {
  return owner_->inner_lidar_->counters();
}

const char* IdleEnd::Lidar::sensor_model() const noexcept {
  return owner_->inner_lidar_->sensor_model();
}

Result<hal::PoseBatch> IdleEnd::Poses::receive(std::span<StampedPose> odometry,
                                               hal::PoseGraphUpdate& graph, StampNs timeout_ns) {
  if (owner_->ended_) {
    hal::PoseBatch end;
    end.ended = true;
    return end;
  }
  auto batch = owner_->inner_poses_->receive(odometry, graph, timeout_ns);
  if (!batch) return batch;
  owner_->activity(batch->odometry_count > 0 || batch->has_graph);
  // The end is only reported with an empty batch, so nothing received is lost with it.
  if (owner_->ended_ && batch->odometry_count == 0 && !batch->has_graph) batch->ended = true;
  return batch;
}

hal::PoseSourceCounters IdleEnd::Poses::pose_counters() const noexcept {
  return owner_->inner_poses_->pose_counters();
}

}  // namespace sylva::live
