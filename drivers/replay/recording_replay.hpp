// The replay back-ends of the HAL: a sylva recording (MCAP) played back as a hal::LidarSource and a
// hal::PoseSource, paced by a hal::Clock.
//
// One RecordingReplay reads the file once, in log-time order, and hands each message to the source
// of its kind. A LidarSource batch ends before the next odometry or pose-graph message and a
// PoseSource batch before the next packet, so a thread that polls the two in turn (the runtime's
// ingest thread) sees every message in exactly the recorded order - the replay is deterministic and
// matches `sylva process` on the same file. Pacing: the first message is due at the first
// receive(); message i at that instant + (log_time_i - log_time_0) / speed. speed = 0 means
// lockstep: every message is due at once and the runtime applies back-pressure instead of dropping
// (only a replay can wait; live data cannot). Both sources must be used from one thread.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "core/base/result.hpp"
#include "drivers/hal/clock.hpp"
#include "drivers/hal/lidar_source.hpp"
#include "drivers/hal/pose_source.hpp"
#include "drivers/mcap/recording.hpp"

namespace sylva::replay {

struct ReplayOptions {
  double speed = 1.0;  ///< 1 = real time, S = S times faster, 0 = lockstep (as fast as consumed)
};

/// How the replay ended (for the run report).
struct ReplayReport {
  std::uint64_t messages = 0;
  std::uint64_t bad_messages = 0;
  bool truncated = false;
  std::string truncation;  ///< the reader's description when truncated
  StampNs first_log_time_ns = 0;
  StampNs last_log_time_ns = 0;
};

class RecordingReplay {
 public:
  RecordingReplay();
  ~RecordingReplay();
  RecordingReplay(const RecordingReplay&) = delete;
  RecordingReplay& operator=(const RecordingReplay&) = delete;

  /// Opens `path` (indexes it in log-time order); `clock` must outlive this object.
  Status open(const std::string& path, hal::Clock& clock, const ReplayOptions& options = {});

  [[nodiscard]] hal::LidarSource& lidar() noexcept;
  [[nodiscard]] hal::PoseSource& poses() noexcept;

  /// The recording's sensor model ("hesai_xt32", "velodyne_vlp16", ...).
  [[nodiscard]] const std::string& sensor_model() const noexcept { return sensor_model_; }
  /// XT32 calibration CSV stored in the recording ("" when none).
  [[nodiscard]] const std::string& calibration_csv() const noexcept { return calibration_csv_; }
  [[nodiscard]] bool lockstep() const noexcept { return options_.speed <= 0.0; }
  [[nodiscard]] bool ended() const noexcept { return ended_; }
  [[nodiscard]] const ReplayReport& report() const noexcept { return report_; }
  /// An error met while reading (a corrupt file); the sources report it once, then end.
  [[nodiscard]] const std::optional<Error>& error() const noexcept { return error_; }

 private:
  class Lidar;
  class Poses;
  enum class Kind : std::uint8_t { kNone, kPacket, kOdometry, kGraph };
  // Makes current_ the next message (skipping reserved topics); kNone at the end.
  void fetch();
  [[nodiscard]] StampNs due_ns(StampNs log_time_ns);
  // Waits until the current message is due or `timeout_ns` has passed; true when it is due.
  bool wait_due(StampNs timeout_ns);
  [[nodiscard]] StampNs current_log_time() const noexcept;

  recording::RecordingReader reader_;
  hal::Clock* clock_ = nullptr;
  ReplayOptions options_{};
  std::string sensor_model_;
  std::string calibration_csv_;
  std::optional<recording::RecordingMessage> current_;
  Kind kind_ = Kind::kNone;
  bool started_ = false;
  bool ended_ = false;
  StampNs clock_start_ns_ = 0;
  StampNs log_start_ns_ = 0;
  ReplayReport report_{};
  std::optional<Error> error_;
  std::unique_ptr<Lidar> lidar_;
  std::unique_ptr<Poses> poses_;
};

}  // namespace sylva::replay
