// Feeding a Mission from a recording or a registered cloud (see recording_input.hpp).
#include "rt/pipeline/recording_input.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <sstream>

#include "core/geometry/pose_math.hpp"
#include "drivers/io/point_cloud_io.hpp"
#include "drivers/io/tum.hpp"
#include "drivers/lidar/revolution_assembler.hpp"
#include "drivers/lidar/sensor_model.hpp"
#include "drivers/lidar/vlp16_packet.hpp"
#include "drivers/lidar/xt32_packet.hpp"
#include "drivers/mcap/recording.hpp"

namespace sylva {
namespace {

using recording::LidarPacketMessage;
using recording::OdometryMessage;
using recording::PoseGraphMessage;
using recording::RecordingMessage;
using recording::RecordingReader;

struct PendingScan {
  ScanHeader header{};
  std::vector<LidarPoint> points;
  StampNs last_point_ns = 0;
};

}  // namespace

Result<RecordingReport> process_recording(const std::string& path, Mission& mission,
                                          const ProgressFn& progress) {
  RecordingReader reader;
  if (auto s = reader.open(path); !s) return std::move(s).error();
  RecordingReport report;
  report.sensor_model = reader.sensor_model();
  const bool vlp16 = report.sensor_model.find("vlp16") != std::string::npos ||
                     report.sensor_model.find("velodyne") != std::string::npos;
  lidar::SensorModel model = vlp16 ? lidar::vlp16_model() : lidar::xt32_nominal_model();
  if (!vlp16) {
    if (auto calibration = reader.sensor_calibration();
        calibration && !calibration->calibration_csv.empty()) {
      auto parsed = lidar::xt32_model_from_csv_text(calibration->calibration_csv,
                                                    path + ": sensor_calibration");
      if (!parsed) return std::move(parsed).error();
      model = *parsed;
    }
  }
  lidar::DecodeOptions options;
  options.return_mode = ReturnMode::kStrongest;
  options.min_range_m = model.min_range_m;
  options.max_range_m = model.max_range_m;
  lidar::RevolutionAssembler assembler(131'072);
  lidar::PacketPoints packet_points;
  std::deque<PendingScan> pending;
  StampNs latest_odometry_ns = std::numeric_limits<StampNs>::min();

  const auto release = [&](bool all) {
    while (!pending.empty() && (all || pending.front().last_point_ns <= latest_odometry_ns)) {
      mission.add_scan(pending.front().header, pending.front().points);
      pending.pop_front();
    }
  };
  const auto on_scan = [&](const lidar::Scan& scan) {
    ++report.scans;
    PendingScan p;
    p.header = scan.header;
    p.points = scan.points;
    p.last_point_ns = scan.header.stamp_ns;
    for (const LidarPoint& q : scan.points) {
      p.last_point_ns = std::max(p.last_point_ns, scan.header.stamp_ns + q.time_offset_ns);
    }
    pending.push_back(std::move(p));
    release(false);
  };

  for (;;) {
    auto next = reader.next();
    if (!next) return std::move(next).error();
    if (!next->has_value()) break;
    ++report.messages;
    if (progress && report.messages % 5000 == 0) progress(report.messages, 0);
    const RecordingMessage& message = **next;
    if (const auto* packet = std::get_if<LidarPacketMessage>(&message)) {
      ++report.packets;
      if (report.first_stamp_ns == 0) report.first_stamp_ns = packet->stamp_ns;
      report.last_stamp_ns = packet->stamp_ns;
      Status decoded;
      if (vlp16) {
        auto parsed = lidar::parse_vlp16(packet->payload, report.packets - 1);
        decoded =
            parsed ? lidar::decode_vlp16(*parsed, packet->stamp_ns, model, options, packet_points)
                   : Status(std::move(parsed).error());
      } else {
        auto parsed = lidar::parse_xt32(packet->payload, report.packets - 1);
        decoded = parsed ? lidar::decode_xt32(*parsed, model, options, packet_points)
                         : Status(std::move(parsed).error());
      }
      if (!decoded) {
        ++report.bad_packets;
        continue;
      }
      assembler.add(packet_points, on_scan);
    } else if (const auto* odometry = std::get_if<OdometryMessage>(&message)) {
      ++report.odometry;
      mission.add_odometry(odometry->pose);
      latest_odometry_ns = std::max(latest_odometry_ns, odometry->pose.stamp_ns);
      release(false);
    } else if (const auto* graph = std::get_if<PoseGraphMessage>(&message)) {
      ++report.pose_graph_updates;
      mission.add_pose_graph(graph->graph_version, graph->keyframes);
    }
  }
  assembler.flush(on_scan);
  release(true);
  report.lost_packets = assembler.counters().lost_packets;
  report.bad_messages = reader.bad_message_count();
  if (reader.end_state() == mcap::EndState::kTruncated) {
    report.truncated = true;
    report.truncation = reader.truncation().describe();
  }
  mission.finish();
  return report;
}

Result<CloudReport> process_cloud(const std::string& cloud_path, const std::string& trajectory_path,
                                  const SylvaConfig& config, Mission& mission) {
  auto cloud = io::read_point_cloud(cloud_path);
  if (!cloud) return std::move(cloud).error();
  CloudReport report;
  report.points = cloud->points.size();
  report.non_finite = cloud->non_finite_count;
  report.offset_m = cloud->offset_m;
  report.format = cloud->format;
  std::vector<Point3f> finite;
  finite.reserve(cloud->points.size());
  for (const Point3f& p : cloud->points) {
    if (std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.z_m)) finite.push_back(p);
  }
  if (trajectory_path.empty()) {
    // One static scan: the sensor frame is the cloud frame (minus the offset), z up.
    report.payloads = 1;
    mission.add_registered_payload(1, Pose{}, finite, {});
    mission.finish();
    return report;
  }
  auto trajectory = io::read_tum(trajectory_path);
  if (!trajectory) return std::move(trajectory).error();
  if (trajectory->size() < 2) {
    return fail(ErrorCode::kInvalidArgument,
                trajectory_path + ": a trajectory needs at least 2 poses");
  }
  // The trajectory is in the cloud's frame: shift it by the same offset.
  for (StampedPose& p : *trajectory) {
    p.pose.translation_m.x_m -= cloud->offset_m.x_m;
    p.pose.translation_m.y_m -= cloud->offset_m.y_m;
    p.pose.translation_m.z_m -= cloud->offset_m.z_m;
  }
  const double payload_m = config.method.payload.path_length_m;
  const double crop_m = config.method.payload.range_crop_m;
  std::size_t begin = 0;
  double walked = 0.0;
  for (std::size_t i = 1; i <= trajectory->size(); ++i) {
    if (i < trajectory->size()) {
      const Point3d& a = (*trajectory)[i - 1].pose.translation_m;
      const Point3d& b = (*trajectory)[i].pose.translation_m;
      walked += std::hypot(b.x_m - a.x_m, b.y_m - a.y_m, b.z_m - a.z_m);
      if (walked < payload_m) continue;
    }
    const std::size_t end = std::min(i, trajectory->size() - 1);
    const std::size_t centre = (begin + end) / 2;
    const StampedPose& c = (*trajectory)[centre];
    const Eigen::Isometry3d sensor_from_map = to_isometry(c.pose).inverse();
    std::vector<Point3f> points;
    for (const Point3f& p : finite) {
      const double dx = p.x_m - c.pose.translation_m.x_m, dy = p.y_m - c.pose.translation_m.y_m;
      if (dx * dx + dy * dy > crop_m * crop_m) continue;
      const Eigen::Vector3d s = sensor_from_map * Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
      points.push_back(
          {static_cast<float>(s.x()), static_cast<float>(s.y()), static_cast<float>(s.z())});
    }
    std::vector<Point3f> path;
    double next_sample = 0.0, along = 0.0;
    for (std::size_t k = begin; k <= end; ++k) {
      if (k > begin) {
        const Point3d& a = (*trajectory)[k - 1].pose.translation_m;
        const Point3d& b = (*trajectory)[k].pose.translation_m;
        along += std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
      }
      if (along + 1e-9 < next_sample) continue;
      const Point3d& t = (*trajectory)[k].pose.translation_m;
      const Eigen::Vector3d s = sensor_from_map * Eigen::Vector3d(t.x_m, t.y_m, t.z_m);
      path.push_back(
          {static_cast<float>(s.x()), static_cast<float>(s.y()), static_cast<float>(s.z())});
      next_sample += 1.0;
    }
    mission.add_odometry(c);
    mission.add_registered_payload(c.stamp_ns, c.pose, points, path);
    ++report.payloads;
    begin = end;
    walked = 0.0;
    if (i == trajectory->size()) break;
  }
  mission.finish();
  return report;
}

}  // namespace sylva
