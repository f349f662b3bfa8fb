// sylva's recording schema on top of MCAP: channel topics, message byte layouts, metadata records,
// and a typed RecordingWriter / RecordingReader pair (used by `sylva simulate`, `sylva process
// --recording`, `sylva replay` and the daemon's replay).
//
// Every sylva message is little-endian with fixed-width fields, message encoding "sylva-le"; the
// Schema record of each channel (encoding "sylva-layout", name "sylva.<Type>.v<N>") carries the
// layout as text so a recording documents itself. Layouts (docs/MCAP.md has the tables):
//   /lidar/packets  raw UDP payload bytes, unchanged; log_time = receive stamp (ns); the channel
//                   metadata names the sensor model ("sensor_model").
//   /odometry       u32 version = 1, i64 stamp_ns, f64 x_m y_m z_m qw qx qy qz        (68 bytes)
//   /pose_graph     u32 version = 1, u32 keyframe_count, u64 graph_version, then per keyframe
//                   i64 stamp_ns, f64 x_m y_m z_m qw qx qy qz             (16 + 64 * count bytes)
//   /can/frames, /gpio/events  reserved topics: read back as OtherMessage, no typed writer yet.
// Metadata records: "sensor_calibration" {model, calibration_csv}; "scenario" {scenario_toml,
// seed}.
//
// A message whose size or version does not match its topic's layout is not fatal: the reader
// counts it, keeps its index, topic and reason (bad_messages()), and moves on.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "core/base/result.hpp"
#include "core/base/types.hpp"
#include "drivers/mcap/mcap_reader.hpp"
#include "drivers/mcap/mcap_writer.hpp"

namespace sylva::recording {

inline constexpr std::string_view kTopicLidarPackets = "/lidar/packets";
inline constexpr std::string_view kTopicOdometry = "/odometry";
inline constexpr std::string_view kTopicPoseGraph = "/pose_graph";
inline constexpr std::string_view kTopicCanFrames = "/can/frames";    ///< reserved
inline constexpr std::string_view kTopicGpioEvents = "/gpio/events";  ///< reserved

inline constexpr std::string_view kMessageEncoding = "sylva-le";
inline constexpr std::string_view kSchemaEncoding = "sylva-layout";
inline constexpr std::string_view kProfile = "sylva";
inline constexpr std::uint32_t kLayoutVersion = 1;

inline constexpr std::size_t kPoseBytes = 8 + 7 * 8;  ///< i64 stamp + 7 doubles
inline constexpr std::size_t kOdometryBytes = 4 + kPoseBytes;
inline constexpr std::size_t kPoseGraphHeaderBytes = 4 + 4 + 8;

inline constexpr std::string_view kMetadataSensorCalibration = "sensor_calibration";
inline constexpr std::string_view kMetadataScenario = "scenario";

/// Encodes one odometry message (kOdometryBytes).
void encode_odometry(const StampedPose& pose, std::span<std::byte, kOdometryBytes> out) noexcept;
/// Decodes one odometry message; kParse naming the size or version that is wrong.
Result<StampedPose> decode_odometry(std::span<const std::byte> bytes);
/// Bytes of a pose-graph message with `keyframe_count` keyframes.
constexpr std::size_t pose_graph_bytes(std::size_t keyframe_count) noexcept {
  return kPoseGraphHeaderBytes + kPoseBytes * keyframe_count;
}
/// Encodes a pose-graph update into `out` (pose_graph_bytes(keyframes.size()) bytes).
void encode_pose_graph(std::uint64_t graph_version, std::span<const StampedPose> keyframes,
                       std::span<std::byte> out) noexcept;
/// Decodes a pose-graph update into `keyframes` (reused; grows only beyond its capacity).
Status decode_pose_graph(std::span<const std::byte> bytes, std::uint64_t& graph_version,
                         std::vector<StampedPose>& keyframes);

struct LidarPacketMessage {
  StampNs stamp_ns = 0;                ///< receive stamp (the message's log time)
  std::span<const std::byte> payload;  ///< valid until the next RecordingReader::next()
};
struct OdometryMessage {
  StampedPose pose{};
};
struct PoseGraphMessage {
  StampNs log_time_ns = 0;
  std::uint64_t graph_version = 0;
  std::span<const StampedPose> keyframes;  ///< valid until the next RecordingReader::next()
};
/// A message on a reserved or unknown topic, handed on undecoded.
struct OtherMessage {
  std::string_view topic;
  StampNs log_time_ns = 0;
  std::span<const std::byte> data;
};
using RecordingMessage =
    std::variant<LidarPacketMessage, OdometryMessage, PoseGraphMessage, OtherMessage>;

struct SensorCalibration {
  std::string model;
  std::string calibration_csv;
};
struct Scenario {
  std::string scenario_toml;
  std::uint64_t seed = 0;
};

struct RecordingWriterOptions {
  std::string sensor_model = "hesai_xt32";           ///< goes into the /lidar/packets channel
  std::size_t pose_graph_capacity_keyframes = 4096;  ///< encode buffer sized at open()
  mcap::WriterOptions mcap{};
};

/// Writes a sylva recording. Messages are written in call order; log_time is the message's own
/// stamp, so feed them in time order (an earlier stamp than the last one is written anyway and
/// counted in out_of_order_writes()). write_lidar_packet and write_odometry allocate nothing;
/// write_pose_graph allocates only for graphs beyond pose_graph_capacity_keyframes.
class RecordingWriter {
 public:
  Status open(const std::string& path, const RecordingWriterOptions& options = {});
  Status write_sensor_calibration(std::string_view model, std::string_view calibration_csv);
  Status write_scenario(std::string_view scenario_toml, std::uint64_t seed);
  Status write_lidar_packet(StampNs stamp_ns, std::span<const std::byte> payload);
  Status write_odometry(const StampedPose& pose);
  /// One pose-graph update; its log time is `log_time_ns`, or the newest keyframe stamp if < 0.
  Status write_pose_graph(std::uint64_t graph_version, std::span<const StampedPose> keyframes,
                          StampNs log_time_ns = -1);
  Status flush() { return mcap_.flush(); }
  Status close() { return mcap_.close(); }

  [[nodiscard]] std::uint64_t out_of_order_writes() const noexcept { return out_of_order_; }
  [[nodiscard]] std::uint64_t message_count() const noexcept { return mcap_.message_count(); }
  [[nodiscard]] const mcap::McapWriter& mcap() const noexcept { return mcap_; }

 private:
  Status write(std::uint16_t channel_id, std::uint32_t& sequence, StampNs log_time_ns,
               std::span<const std::byte> data);

  mcap::McapWriter mcap_;
  std::uint16_t lidar_channel_ = 0;
  std::uint16_t odometry_channel_ = 0;
  std::uint16_t pose_graph_channel_ = 0;
  std::uint32_t lidar_sequence_ = 0;
  std::uint32_t odometry_sequence_ = 0;
  std::uint32_t pose_graph_sequence_ = 0;
  StampNs last_log_time_ns_ = 0;
  std::uint64_t out_of_order_ = 0;
  std::vector<std::byte> pose_graph_buffer_;
};

/// A message that did not match its topic's layout (skipped, not fatal).
struct BadMessage {
  std::uint64_t index = 0;  ///< position among the file's messages
  std::string topic;
  std::string reason;
};

/// In which order RecordingReader hands out messages.
enum class ReadOrder : std::uint8_t {
  kLogTime,  ///< sorted by log time (stable: equal stamps keep file order); indexes at open()
  kFile,     ///< as stored; no index, nothing held per message
};

/// Reads a sylva recording message by message, in log-time order by default.
///
/// kLogTime scans the file once at open(); the scan also tells, before the first message,
/// whether the recording is complete or truncated. A file already in log-time order (what
/// RecordingWriter and the simulator write) is then re-read record by record from its first
/// message, holding nothing per message; a file with messages out of order is scanned a second
/// time for an index of 24 bytes per message (log time, offset, index), sorted, and each message
/// is re-read by offset. Either way through the reader's window. A recording that uses chunks
/// falls back to file order (ordered() is false). kFile streams with no per-message state.
/// Either way next() allocates nothing per message once started.
class RecordingReader {
 public:
  static constexpr std::size_t kMaxBadMessagesKept = 64;

  Status open(const std::string& path, const mcap::ReaderOptions& options = {},
              ReadOrder order = ReadOrder::kLogTime);
  Status open_bytes(std::span<const std::byte> bytes, std::string name,
                    const mcap::ReaderOptions& options = {}, ReadOrder order = ReadOrder::kLogTime);

  /// The next message; std::nullopt at the end (then end_state()/truncation() say how it ended).
  /// Errors only for a corrupt file (McapReader); bad messages are skipped and counted. With
  /// kLogTime, an error met by the scan at open() is returned after every message before it.
  Result<std::optional<RecordingMessage>> next();

  /// Sizes the pose-graph keyframe buffer up front, so that next() allocates nothing for updates
  /// of up to `count` keyframes (the runtime's replay calls this with memory.max_keyframes).
  void reserve_keyframes(std::size_t count) { keyframes_.reserve(count); }
  /// The "sensor_calibration" metadata record.
  Result<SensorCalibration> sensor_calibration();
  /// The "scenario" metadata record.
  Result<Scenario> scenario();
  /// The sensor model in the /lidar/packets channel metadata ("" until the channel is seen).
  [[nodiscard]] std::string sensor_model() const;

  [[nodiscard]] mcap::EndState end_state() const noexcept { return mcap_->end_state(); }
  [[nodiscard]] const mcap::Truncation& truncation() const noexcept { return mcap_->truncation(); }
  [[nodiscard]] std::uint64_t bad_message_count() const noexcept { return bad_count_; }
  /// The first kMaxBadMessagesKept bad messages.
  [[nodiscard]] const std::vector<BadMessage>& bad_messages() const noexcept { return bad_; }
  /// Messages stored with an earlier log time than the one before them in the file.
  [[nodiscard]] std::uint64_t out_of_order_count() const noexcept { return out_of_order_; }
  /// Whether messages come out in log-time order (kLogTime and no chunks).
  [[nodiscard]] bool ordered() const noexcept { return ordered_; }
  /// Messages in the log-time index: 0 for a file that was already in order (or kFile).
  [[nodiscard]] std::size_t indexed_messages() const noexcept { return index_.size(); }
  [[nodiscard]] mcap::McapReader& mcap() noexcept { return *mcap_; }

 private:
  struct IndexEntry {
    std::uint64_t log_time_ns;
    std::uint64_t offset;
    std::uint64_t index;
  };
  Status start(ReadOrder order, const std::function<Status(mcap::McapReader&)>& open_mcap);
  void note_bad(const mcap::MessageView& message, std::string reason);
  void note_order(const mcap::MessageView& message);
  std::optional<RecordingMessage> decode(const mcap::MessageView& message);

  std::unique_ptr<mcap::McapReader> mcap_ = std::make_unique<mcap::McapReader>();
  bool ordered_ = false;
  std::vector<IndexEntry> index_;  // out-of-order files only
  std::size_t next_entry_ = 0;     // messages handed out so far (kLogTime)
  std::uint64_t scanned_messages_ = 0;
  std::uint64_t reread_offset_ = 0;  // in-order files: where the next message record starts
  std::optional<Error> scan_error_;
  std::vector<StampedPose> keyframes_;
  std::vector<BadMessage> bad_;
  std::uint64_t bad_count_ = 0;
  std::uint64_t out_of_order_ = 0;
  std::uint64_t last_log_time_ns_ = 0;
  bool any_message_ = false;
};

}  // namespace sylva::recording
