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
  std::int32_t position_port = 8308;  ///< VLP-16 position packets (vlp16 only); 0 = off
  std::int32_t receive_buffer_bytes = 8 * 1024 * 1024;
  double link_timeout_s = 1.0;
  std::int32_t receive_batch_datagrams = 64;  ///< datagrams per recvmmsg call
  /// A sequence jump of more packets than this is a sensor restart, not loss.
  std::int32_t sequence_reset_packets = 100'000;
};

struct PoseInputConfig {
  std::string socket_path = "/run/sylva/poses.sock";  ///< Unix datagram socket of the pose protocol
  std::int32_t udp_port = 0;  ///< > 0: receive the pose protocol on this UDP port instead
  std::string bind_address = "0.0.0.0";  ///< UDP address to bind when udp_port > 0
  std::int32_t receive_buffer_bytes = 1024 * 1024;
  double hold_payload_without_pose_s = 5.0;  ///< then the payload is skipped and counted
};

struct OutputConfig {
  std::string state_directory = "/var/lib/sylva";
  std::string crs = "local";   ///< "local" or "EPSG:nnnn"
  bool export_clouds = true;   ///< write trees.las (the segmented points) with the exports
  double plot_buffer_m = 5.0;  ///< the plot outline: hull of trajectory and trees grown by this
};

/// The robot base's CAN bus (docs/DRIVERS.md). Signal specs: "ID BYTE_OFFSET BYTE_LENGTH le|be u|s
/// SCALE [OFFSET]" (drivers/can/can_mapping.hpp); empty = the signal is not mapped.
struct CanConfig {
  /// SocketCAN interface ("can0"), "unix:/path" (a SOCK_SEQPACKET socket the daemon listens on:
  /// tests, HIL replay) or "candump:/path.log" (a log replayed); empty = no CAN.
  std::string interface;
  std::int32_t status_frame_id = 0x5A0;  ///< sylva's status frame
  double status_period_s = 0.1;
  double heartbeat_timeout_s = 0.5;  ///< no heartbeat for this long = robot base lost
  std::string heartbeat = "0x100 0 1 le u 1";
  std::string state = "0x100 1 1 le u 1";
  std::string battery_v = "0x101 0 2 le u 0.01";
  std::string wheel_left_mps = "0x102 0 2 le s 0.001";
  std::string wheel_right_mps = "0x102 2 2 le s 0.001";
};

/// Status LED, start/stop button and PPS input on a GPIO chip (libgpiod 1.6; docs/DRIVERS.md).
struct GpioConfig {
  std::string chip;            ///< e.g. "gpiochip0"; empty = no GPIO
  std::int32_t led_line = -1;  ///< -1 = none
  std::int32_t button_line = -1;
  std::int32_t pps_line = -1;
  bool led_active_low = false;
  bool button_active_low = true;  ///< a button to ground with a pull-up
  double button_debounce_s = 0.05;
};

/// The live view in the browser during the walk (drivers/http/live_server.hpp, docs/RUNTIME.md).
struct LiveViewConfig {
  bool enabled = false;
  std::string bind_address = "127.0.0.1";  ///< loopback only unless asked otherwise
  std::int32_t port = 8080;                ///< 0 = any free port (printed at start)
  std::int32_t terrain_max_cells = 60;     ///< the coarse terrain grid: at most this many per side
  double trajectory_spacing_m = 0.25;      ///< trajectory points closer than this are thinned
  std::int32_t kept_versions = 64;         ///< snapshots kept for ?version= requests
  double disk_warning_free_mb = 1000.0;    ///< warn when the output folder has less free space
  double linger_s = 0.0;                   ///< keep serving this long after the mission ends
};

struct DriversConfig {
  LidarConfig lidar;
  PoseInputConfig poses;
  CanConfig can;
  GpioConfig gpio;
  OutputConfig output;
  LiveViewConfig live_view;
};

}  // namespace sylva
