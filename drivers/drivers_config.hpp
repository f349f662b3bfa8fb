// Parameters of the sensor and robot adapters behind the HAL. Plain structs.
#pragma once

#include <cstdint>
#include <string>

namespace sylva {

enum class LidarModel : std::uint8_t { kHesaiXt32, kVelodyneVlp16 };
enum class ReturnMode : std::uint8_t { kStrongest, kLast, kDual };

struct LidarConfig {
  LidarModel model = LidarModel::kHesaiXt32;
  ReturnMode return_mode = ReturnMode::kStrongest;
  std::string calibration_file;  ///< XT32 angle correction CSV; empty = built-in table
  std::string bind_address = "0.0.0.0";
  std::int32_t data_port = 2368;
  std::int32_t position_port = 8308;  ///< VLP-16 position packets
  std::int32_t receive_buffer_bytes = 8 * 1024 * 1024;
  double link_timeout_s = 1.0;
};

struct PoseInputConfig {
  std::string socket_path = "/run/sylva/poses.sock";  ///< Unix datagram socket of the pose protocol
  double hold_payload_without_pose_s = 5.0;           ///< then the payload is skipped and counted
};

struct OutputConfig {
  std::string state_directory = "/var/lib/sylva";
  std::string crs = "local";  ///< "local" or "EPSG:nnnn"
  std::string live_view_address = "127.0.0.1";
  std::int32_t live_view_port = 8080;
  bool export_clouds = true;   ///< write trees.las (the segmented points) with the exports
  double plot_buffer_m = 5.0;  ///< the plot outline: hull of trajectory and trees grown by this
};

struct DriversConfig {
  LidarConfig lidar;
  PoseInputConfig poses;
  OutputConfig output;
};

}  // namespace sylva
