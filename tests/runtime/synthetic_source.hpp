// A synthetic LiDAR + pose source for the runtime tests: real XT32 packets (Xt32Encoder) of a
// sensor standing in a cylindrical room of radius 6 m (every fourth channel), turning at 10 Hz,
// with odometry at 100 Hz moving slowly along x, and optionally a pose-graph update every second.
// Everything is due at once (a lockstep source) unless `pace` is given a clock, so the tests need
// no recording file.
#pragma once

#include <cstring>
#include <span>
#include <vector>

#include "drivers/hal/clock.hpp"
#include "drivers/hal/lidar_source.hpp"
#include "drivers/hal/pose_source.hpp"
#include "drivers/lidar/sensor_model.hpp"
#include "drivers/lidar/xt32_encoder.hpp"

namespace sylva::test {

class SyntheticSource final : public hal::LidarSource, public hal::PoseSource {
 public:
  static constexpr StampNs kStartNs = 1'000'000'000'000;

  /// `revolutions` at 10 Hz. With `clock`, message t is due at clock start + t / speed.
  explicit SyntheticSource(std::uint32_t revolutions, hal::Clock* clock = nullptr,
                           double speed = 1.0)
      : model_(lidar::xt32_nominal_model()),
        encoder_(model_, ReturnMode::kStrongest),
        clock_(clock),
        speed_(speed),
        end_ns_(kStartNs + static_cast<StampNs>(revolutions) * 100'000'000) {
    keyframes_.reserve(64);
  }

  // LidarSource: the packets whose stamps precede the next odometry sample.
  Result<std::size_t> receive(std::span<hal::PacketSlot> out, StampNs) override {
    std::size_t n = 0;
    while (n < out.size() && column_ns_ < end_ns_ && column_ns_ < next_odometry_ns_ &&
           due(column_ns_)) {
      lidar::LidarColumn column;
      column.stamp_ns = column_ns_;
      column.azimuth_deg = azimuth_deg_;
      // Every fourth channel returns: a quarter of a real revolution keeps the tests fast under
      // the sanitizers while every packet still carries points.
      for (std::uint32_t c = 0; c < model_.channel_count; c += 4) {
        column.range_m[c][0] = 6.0f;
        column.intensity[c][0] = 100;
      }
      lidar::EncodedPacket packet;
      if (encoder_.push(column, packet)) {
        hal::PacketSlot& slot = out[n++];
        slot.receive_stamp_ns = packet.stamp_ns;
        slot.size_bytes = static_cast<std::uint32_t>(packet.bytes.size());
        std::memcpy(slot.bytes.data(), packet.bytes.data(), packet.bytes.size());
        ++packets_;
      }
      column_ns_ += model_.column_period_ns;
      azimuth_deg_ += model_.azimuth_step_deg;
      if (azimuth_deg_ >= 360.0) azimuth_deg_ -= 360.0;
    }
    return n;
  }
  [[nodiscard]] hal::LinkState link_state() const noexcept override {
    return ended() ? hal::LinkState::kEnded : hal::LinkState::kUp;
  }
  [[nodiscard]] hal::LidarSourceCounters counters() const noexcept override {
    hal::LidarSourceCounters c;
    c.packets = packets_;
    return c;
  }
  [[nodiscard]] const char* sensor_model() const noexcept override { return "hesai_xt32"; }

  // PoseSource: odometry up to the next packet, and a graph update every second.
  Result<hal::PoseBatch> receive(std::span<StampedPose> odometry, hal::PoseGraphUpdate& graph,
                                 StampNs) override {
    hal::PoseBatch batch;
    while (!graph_pending_ && batch.odometry_count < odometry.size() &&
           (next_odometry_ns_ <= column_ns_ || column_ns_ >= end_ns_) &&
           next_odometry_ns_ <= end_ns_ + 100'000'000 && due(next_odometry_ns_)) {
      StampedPose p;
      p.stamp_ns = next_odometry_ns_;
      p.pose.translation_m.x_m = 0.2 * to_seconds(next_odometry_ns_ - kStartNs);
      odometry[batch.odometry_count++] = p;
      if ((next_odometry_ns_ - kStartNs) % 1'000'000'000 == 0 && graph_updates_) {
        keyframes_.push_back(p);
        graph_pending_ = true;
      }
      next_odometry_ns_ += 10'000'000;
      if (graph_pending_) break;
    }
    if (graph_pending_ && batch.odometry_count == 0) {
      graph_pending_ = false;
      graph.graph_version = ++graph_version_;
      graph.keyframe_count = std::min(keyframes_.size(), graph.keyframes.size());
      std::copy_n(keyframes_.begin(), graph.keyframe_count, graph.keyframes.begin());
      batch.has_graph = true;
    }
    batch.ended = ended();
    return batch;
  }
  [[nodiscard]] hal::PoseSourceCounters pose_counters() const noexcept override { return {}; }

  void enable_graph_updates() { graph_updates_ = true; }
  [[nodiscard]] bool ended() const noexcept {
    return column_ns_ >= end_ns_ && next_odometry_ns_ > end_ns_ + 100'000'000 && !graph_pending_;
  }
  [[nodiscard]] std::uint64_t packets() const noexcept { return packets_; }

 private:
  bool due(StampNs stamp_ns) {
    if (clock_ == nullptr) return true;
    if (!started_) {
      started_ = true;
      clock_start_ns_ = clock_->now_ns();
    }
    return clock_->now_ns() >=
           clock_start_ns_ +
               static_cast<StampNs>(static_cast<double>(stamp_ns - kStartNs) / speed_);
  }

  lidar::SensorModel model_;
  lidar::Xt32Encoder encoder_;
  hal::Clock* clock_;
  double speed_;
  bool started_ = false;
  StampNs clock_start_ns_ = 0;
  StampNs end_ns_;
  StampNs column_ns_ = kStartNs;
  double azimuth_deg_ = 0.0;
  StampNs next_odometry_ns_ = kStartNs;
  std::uint64_t packets_ = 0;
  bool graph_updates_ = false;
  bool graph_pending_ = false;
  std::uint64_t graph_version_ = 0;
  std::vector<StampedPose> keyframes_;
};

}  // namespace sylva::test
