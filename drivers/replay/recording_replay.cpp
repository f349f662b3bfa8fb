// Replay of a sylva recording through the HAL (see recording_replay.hpp).
#include "drivers/replay/recording_replay.hpp"

#include <algorithm>
#include <cstring>

namespace sylva::replay {

using recording::LidarPacketMessage;
using recording::OdometryMessage;
using recording::PoseGraphMessage;

class RecordingReplay::Lidar final : public hal::LidarSource {
 public:
  explicit Lidar(RecordingReplay& replay) : replay_(replay) {}

  Result<std::size_t> receive(std::span<hal::PacketSlot> out, StampNs timeout_ns) override {
    std::size_t n = 0;
    while (n < out.size()) {
      if (replay_.kind_ != Kind::kPacket) break;  // the end, or a pose message comes first
      // Only the first packet of a batch may wait; later ones go in if they are already due.
      if (!replay_.wait_due(n == 0 ? timeout_ns : 0)) break;
      const auto& packet = std::get<LidarPacketMessage>(*replay_.current_);
      hal::PacketSlot& slot = out[n++];
      const std::size_t size = std::min(packet.payload.size(), hal::kMaxPacketBytes);
      slot.receive_stamp_ns = packet.stamp_ns;
      slot.size_bytes = static_cast<std::uint32_t>(size);
      slot.truncated = size < packet.payload.size();
      std::memcpy(slot.bytes.data(), packet.payload.data(), size);
      ++counters_.packets;
      counters_.bytes += size;
      if (slot.truncated) ++counters_.truncated_packets;
      replay_.fetch();
    }
    if (replay_.error_ && !error_reported_) {
      error_reported_ = true;
      ++counters_.receive_errors;
      if (n == 0) return *replay_.error_;
    }
    state_ = replay_.ended_ ? hal::LinkState::kEnded : (n > 0 ? hal::LinkState::kUp : state_);
    return n;
  }
  [[nodiscard]] hal::LinkState link_state() const noexcept override { return state_; }
  [[nodiscard]] hal::LidarSourceCounters counters() const noexcept override { return counters_; }
  [[nodiscard]] const char* sensor_model() const noexcept override {
    return replay_.sensor_model_.c_str();
  }

 private:
  RecordingReplay& replay_;
  hal::LidarSourceCounters counters_{};
  hal::LinkState state_ = hal::LinkState::kUnknown;
  bool error_reported_ = false;
};

class RecordingReplay::Poses final : public hal::PoseSource {
 public:
  explicit Poses(RecordingReplay& replay) : replay_(replay) {}

  Result<hal::PoseBatch> receive(std::span<StampedPose> odometry, hal::PoseGraphUpdate& graph,
                                 StampNs timeout_ns) override {
    hal::PoseBatch batch;
    graph.keyframe_count = 0;
    graph.truncated_keyframes = 0;
    bool first = true;
    for (;;) {
      if (replay_.kind_ == Kind::kOdometry) {
        if (batch.odometry_count == odometry.size()) break;
        if (!replay_.wait_due(first ? timeout_ns : 0)) break;
        odometry[batch.odometry_count++] = std::get<OdometryMessage>(*replay_.current_).pose;
        ++counters_.odometry;
      } else if (replay_.kind_ == Kind::kGraph) {
        // A graph update ends the batch; one that follows odometry waits for the next call.
        if (batch.odometry_count > 0) break;
        if (!replay_.wait_due(first ? timeout_ns : 0)) break;
        const auto& g = std::get<PoseGraphMessage>(*replay_.current_);
        graph.graph_version = g.graph_version;
        graph.log_time_ns = g.log_time_ns;
        const std::size_t count = std::min(g.keyframes.size(), graph.keyframes.size());
        std::copy_n(g.keyframes.begin(), count, graph.keyframes.begin());
        graph.keyframe_count = count;
        graph.truncated_keyframes = g.keyframes.size() - count;
        if (graph.truncated_keyframes > 0) ++counters_.truncated_updates;
        ++counters_.graph_updates;
        batch.has_graph = true;
        replay_.fetch();
        break;
      } else {
        break;  // the end, or a packet comes first
      }
      first = false;
      replay_.fetch();
    }
    counters_.bad_messages = replay_.report_.bad_messages;
    batch.ended = replay_.ended_;
    return batch;
  }
  [[nodiscard]] hal::PoseSourceCounters counters() const noexcept override { return counters_; }

 private:
  RecordingReplay& replay_;
  hal::PoseSourceCounters counters_{};
};

RecordingReplay::RecordingReplay()
    : lidar_(std::make_unique<Lidar>(*this)), poses_(std::make_unique<Poses>(*this)) {}
RecordingReplay::~RecordingReplay() = default;

hal::LidarSource& RecordingReplay::lidar() noexcept { return *lidar_; }
hal::PoseSource& RecordingReplay::poses() noexcept { return *poses_; }

Status RecordingReplay::open(const std::string& path, hal::Clock& clock,
                             const ReplayOptions& options) {
  if (!(options.speed >= 0.0)) {
    return fail(ErrorCode::kInvalidArgument,
                path + ": replay speed must be >= 0 (0 = lockstep), found " +
                    std::to_string(options.speed));
  }
  clock_ = &clock;
  options_ = options;
  if (auto s = reader_.open(path); !s) return s;
  // Metadata first: reading it may move the reader's window, which the current message points into.
  std::string calibration_model;
  if (auto calibration = reader_.sensor_calibration(); calibration) {
    calibration_csv_ = calibration->calibration_csv;
    calibration_model = calibration->model;
  }
  fetch();  // the first message names the sensor model of its channel
  sensor_model_ = reader_.sensor_model();
  if (sensor_model_.empty()) sensor_model_ = calibration_model;
  return {};
}

void RecordingReplay::fetch() {
  for (;;) {
    auto next = reader_.next();
    report_.bad_messages = reader_.bad_message_count();
    if (!next) {
      error_ = std::move(next).error();
      break;
    }
    if (!next->has_value()) break;
    ++report_.messages;
    current_ = std::move(**next);
    if (std::holds_alternative<LidarPacketMessage>(*current_)) {
      kind_ = Kind::kPacket;
    } else if (std::holds_alternative<OdometryMessage>(*current_)) {
      kind_ = Kind::kOdometry;
    } else if (std::holds_alternative<PoseGraphMessage>(*current_)) {
      kind_ = Kind::kGraph;
    } else {
      continue;  // reserved topics (CAN, GPIO): no back-end consumes them yet
    }
    const StampNs t = current_log_time();
    if (report_.messages == 1) report_.first_log_time_ns = t;
    report_.last_log_time_ns = std::max(report_.last_log_time_ns, t);
    return;
  }
  current_.reset();
  kind_ = Kind::kNone;
  ended_ = true;
  if (reader_.end_state() == mcap::EndState::kTruncated) {
    report_.truncated = true;
    report_.truncation = reader_.truncation().describe();
  }
}

StampNs RecordingReplay::current_log_time() const noexcept {
  switch (kind_) {
    case Kind::kPacket:
      return std::get<LidarPacketMessage>(*current_).stamp_ns;
    case Kind::kOdometry:
      return std::get<OdometryMessage>(*current_).pose.stamp_ns;
    case Kind::kGraph:
      return std::get<PoseGraphMessage>(*current_).log_time_ns;
    case Kind::kNone:
      break;
  }
  return 0;
}

StampNs RecordingReplay::due_ns(StampNs log_time_ns) {
  if (!started_) {
    started_ = true;
    clock_start_ns_ = clock_->now_ns();
    log_start_ns_ = log_time_ns;
  }
  if (lockstep()) return clock_start_ns_;
  const double offset_s = to_seconds(log_time_ns - log_start_ns_) / options_.speed;
  return clock_start_ns_ + from_seconds(std::max(0.0, offset_s));
}

bool RecordingReplay::wait_due(StampNs timeout_ns) {
  const StampNs due = due_ns(current_log_time());
  if (lockstep()) return true;
  const StampNs now = clock_->now_ns();
  if (now >= due) return true;
  if (timeout_ns <= 0) return false;
  const StampNs until = std::min(due, now + timeout_ns);
  clock_->sleep_until_ns(until);
  return clock_->now_ns() >= due;
}

}  // namespace sylva::replay
