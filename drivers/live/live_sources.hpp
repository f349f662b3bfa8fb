// The live back-ends of the HAL built from the drivers' configuration ([lidar], [poses]): what
// `sylva run` with sources.backend = "live" hands to the runtime instead of the recording replay.
#pragma once

#include <memory>

#include "core/base/result.hpp"
#include "drivers/drivers_config.hpp"
#include "drivers/hal/clock.hpp"
#include "drivers/lidar/udp_lidar_source.hpp"
#include "drivers/pose/udp_pose_source.hpp"

namespace sylva::live {

struct LiveSources {
  std::unique_ptr<lidar::UdpLidarSource> lidar;
  std::unique_ptr<pose::UdpPoseSource> poses;
  lidar::SensorModel model;  ///< the sensor model and calibration the packets are decoded with
};

/// Binds the LiDAR data port and the pose socket (UDP port or Unix socket) of `config`.
/// `max_keyframes`: the largest pose graph accepted (the runtime's memory.max_keyframes).
Result<LiveSources> open_live_sources(const DriversConfig& config, std::size_t max_keyframes,
                                      const hal::Clock& monotonic_clock);

}  // namespace sylva::live
