// Live HAL back-ends from the configuration: see live_sources.hpp.
#include "drivers/live/live_sources.hpp"

namespace sylva::live {

Result<LiveSources> open_live_sources(const DriversConfig& config, std::size_t max_keyframes,
                                      const hal::Clock& monotonic_clock) {
  LiveSources out;
  const LidarConfig& l = config.lidar;
  if (l.model == LidarModel::kHesaiXt32) {
    if (l.calibration_file.empty()) {
      out.model = lidar::xt32_nominal_model();
    } else {
      auto m = lidar::xt32_model_from_csv(l.calibration_file);
      if (!m) return std::move(m).error();
      out.model = *m;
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
  if (!lidar_source) return std::move(lidar_source).error();
  out.lidar = std::move(*lidar_source);

  const PoseInputConfig& p = config.poses;
  pose::PoseReceiverOptions po;
  if (p.udp_port > 0) {
    po.bind_address = p.bind_address;
    po.port = static_cast<std::uint16_t>(p.udp_port);
  } else {
    po.unix_path = p.socket_path;
  }
  po.receive_buffer_bytes = p.receive_buffer_bytes;
  po.max_keyframes = max_keyframes;
  auto pose_source = pose::UdpPoseSource::open(po);
  if (!pose_source) return std::move(pose_source).error();
  out.poses = std::move(*pose_source);
  return out;
}

}  // namespace sylva::live
