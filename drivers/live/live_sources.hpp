// The live back-ends of the HAL built from the drivers' configuration ([lidar], [poses]): what
// `sylva run` with sources.backend = "live" hands to the runtime instead of the recording replay.
#pragma once

#include <memory>
#include <string>

#include "core/base/result.hpp"
#include "drivers/drivers_config.hpp"
#include "drivers/hal/clock.hpp"
#include "drivers/hal/lidar_source.hpp"
#include "drivers/hal/pose_source.hpp"
#include "drivers/lidar/udp_lidar_source.hpp"
#include "drivers/pose/udp_pose_source.hpp"

namespace sylva::live {

struct LiveSources {
  std::unique_ptr<lidar::UdpLidarSource> lidar;
  std::unique_ptr<pose::UdpPoseSource> poses;
  lidar::SensorModel model;     ///< the sensor model and calibration the packets are decoded with
  std::string calibration_csv;  ///< text of lidar.calibration_file (empty: the nominal table)
  /// "lidar udp ADDR:PORT (xt32)[, position udp ADDR:PORT], poses udp ADDR:PORT" (bound ports)
  std::string description;
};

/// Binds the LiDAR data port and the pose socket (UDP port or Unix socket) of `config`. An error
/// names the configuration keys of the socket that failed (e.g. `lidar.bind_address:
/// lidar.data_port = 0.0.0.0:2368: ... bind: Address already in use`).
/// `max_keyframes`: the largest pose graph accepted (the runtime's memory.max_keyframes).
/// For the VLP-16, also lidar.position_port unless 0 (LiveSources::lidar->position_receiver()).
Result<LiveSources> open_live_sources(const DriversConfig& config, std::size_t max_keyframes,
                                      const hal::Clock& monotonic_clock);

/// Ends a live mission after `idle_end_s` without anything received: a LiDAR source and a pose
/// source that pass through to the wrapped ones until neither has delivered a packet, an odometry
/// sample or a graph update for `idle_end_s` (counted from the first thing received, so a daemon
/// started before its sensor waits), then report the end (LinkState::kEnded, PoseBatch::ended)
/// like a finite replay does. 0 = never. Both are called from one thread (the runtime's ingest).
class IdleEnd {
 public:
  IdleEnd(hal::LidarSource& lidar, hal::PoseSource& poses, const hal::Clock& clock,
          double idle_end_s);
  IdleEnd(const IdleEnd&) = delete;
  IdleEnd& operator=(const IdleEnd&) = delete;

  [[nodiscard]] hal::LidarSource& lidar() noexcept { return lidar_; }
  [[nodiscard]] hal::PoseSource& poses() noexcept { return poses_; }
  [[nodiscard]] bool ended() const noexcept { return ended_; }

 private:
  class Lidar final : public hal::LidarSource {
   public:
    explicit Lidar(IdleEnd& owner) : owner_(&owner) {}
    Result<std::size_t> receive(std::span<hal::PacketSlot> out, StampNs timeout_ns) override;
    [[nodiscard]] hal::LinkState link_state() const noexcept override;
    [[nodiscard]] hal::LidarSourceCounters counters() const noexcept override;
    [[nodiscard]] const char* sensor_model() const noexcept override;

   private:
    IdleEnd* owner_;
  };
  class Poses final : public hal::PoseSource {
   public:
    explicit Poses(IdleEnd& owner) : owner_(&owner) {}
    Result<hal::PoseBatch> receive(std::span<StampedPose> odometry, hal::PoseGraphUpdate& graph,
                                   StampNs timeout_ns) override;
    [[nodiscard]] hal::PoseSourceCounters pose_counters() const noexcept override;

   private:
    IdleEnd* owner_;
  };
  void activity(bool received);

  hal::LidarSource* inner_lidar_;
  hal::PoseSource* inner_poses_;
  const hal::Clock* clock_;
  StampNs idle_end_ns_;
  StampNs last_activity_ns_ = 0;
  bool started_ = false;
  bool ended_ = false;
  Lidar lidar_{*this};
  Poses poses_{*this};
};

}  // namespace sylva::live
