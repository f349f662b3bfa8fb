// sylva's recording schema: message encoders/decoders and the typed writer and reader.
#include "drivers/mcap/recording.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>

namespace sylva::recording {
namespace {

using mcap::load_u32;
using mcap::load_u64;
using mcap::store_u32;
using mcap::store_u64;

constexpr std::string_view kLidarLayout =
    "sylva.LidarPacket v1: the sensor's UDP payload bytes, unchanged. log_time = receive stamp "
    "(ns since the Unix epoch). Channel metadata: sensor_model.";
constexpr std::string_view kOdometryLayout =
    "sylva.Odometry v1, little-endian, 68 bytes: u32 version=1, i64 stamp_ns, f64 x_m, f64 y_m, "
    "f64 z_m, f64 qw, f64 qx, f64 qy, f64 qz (T_map_base, Hamilton quaternion).";
constexpr std::string_view kPoseGraphLayout =
    "sylva.PoseGraph v1, little-endian: u32 version=1, u32 keyframe_count, u64 graph_version, "
    "then keyframe_count x (i64 stamp_ns, f64 x_m, f64 y_m, f64 z_m, f64 qw, f64 qx, f64 qy, "
    "f64 qz); 16 + 64 * keyframe_count bytes.";

void store_f64(std::byte* p, double v) noexcept { store_u64(p, std::bit_cast<std::uint64_t>(v)); }
double load_f64(const std::byte* p) noexcept { return std::bit_cast<double>(load_u64(p)); }

void encode_pose(const StampedPose& pose, std::byte* p) noexcept {
  store_u64(p, static_cast<std::uint64_t>(pose.stamp_ns));
  const Pose& q = pose.pose;
  const double values[7] = {q.translation_m.x_m, q.translation_m.y_m, q.translation_m.z_m,
                            q.rotation.w,        q.rotation.x,        q.rotation.y,
                            q.rotation.z};
  for (int i = 0; i < 7; ++i) store_f64(p + 8 + 8 * i, values[i]);
}

StampedPose decode_pose(const std::byte* p) noexcept {
  StampedPose pose;
  pose.stamp_ns = static_cast<StampNs>(load_u64(p));
  pose.pose.translation_m = {load_f64(p + 8), load_f64(p + 16), load_f64(p + 24)};
  pose.pose.rotation = {load_f64(p + 32), load_f64(p + 40), load_f64(p + 48), load_f64(p + 56)};
  return pose;
}

Status check_stamp(StampNs stamp_ns, std::string_view topic) {
  if (stamp_ns < 0) {
    return fail(ErrorCode::kInvalidArgument, std::string(topic) + ": stamp " +
                                                 std::to_string(stamp_ns) +
                                                 " ns is before the epoch (MCAP times are u64)");
  }
  return ok_status();
}

}  // namespace

void encode_odometry(const StampedPose& pose, std::span<std::byte, kOdometryBytes> out) noexcept {
  store_u32(out.data(), kLayoutVersion);
  encode_pose(pose, out.data() + 4);
}

Result<StampedPose> decode_odometry(std::span<const std::byte> bytes) {
  if (bytes.size() != kOdometryBytes) {
    return fail(ErrorCode::kParse, "odometry message of " + std::to_string(bytes.size()) +
                                       " bytes, expected " + std::to_string(kOdometryBytes));
  }
  const std::uint32_t version = load_u32(bytes.data());
  if (version != kLayoutVersion) {
    return fail(ErrorCode::kParse,
                "odometry layout version " + std::to_string(version) + ", expected 1");
  }
  return decode_pose(bytes.data() + 4);
}

void encode_pose_graph(std::uint64_t graph_version, std::span<const StampedPose> keyframes,
                       std::span<std::byte> out) noexcept {
  store_u32(out.data(), kLayoutVersion);
  store_u32(out.data() + 4, static_cast<std::uint32_t>(keyframes.size()));
  store_u64(out.data() + 8, graph_version);
  for (std::size_t i = 0; i < keyframes.size(); ++i) {
    encode_pose(keyframes[i], out.data() + kPoseGraphHeaderBytes + kPoseBytes * i);
  }
}

Status decode_pose_graph(std::span<const std::byte> bytes, std::uint64_t& graph_version,
                         std::vector<StampedPose>& keyframes) {
  if (bytes.size() < kPoseGraphHeaderBytes) {
    return fail(ErrorCode::kParse, "pose-graph message of " + std::to_string(bytes.size()) +
                                       " bytes, shorter than its 16-byte header");
  }
  const std::uint32_t version = load_u32(bytes.data());
  if (version != kLayoutVersion) {
    return fail(ErrorCode::kParse,
                "pose-graph layout version " + std::to_string(version) + ", expected 1");
  }
  const std::uint32_t count = load_u32(bytes.data() + 4);
  if (bytes.size() != pose_graph_bytes(count)) {
    return fail(ErrorCode::kParse, "pose-graph message of " + std::to_string(bytes.size()) +
                                       " bytes for " + std::to_string(count) +
                                       " keyframes, expected " +
                                       std::to_string(pose_graph_bytes(count)));
  }
  graph_version = load_u64(bytes.data() + 8);
  keyframes.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    keyframes[i] = decode_pose(bytes.data() + kPoseGraphHeaderBytes + kPoseBytes * i);
  }
  return ok_status();
}

// ---- RecordingWriter -----------------------------------------------------------------------

Status RecordingWriter::open(const std::string& path, const RecordingWriterOptions& options) {
  mcap::WriterOptions mcap_options = options.mcap;
  mcap_options.profile = std::string(kProfile);
  if (Status s = mcap_.open(path, mcap_options); !s) return s;
  auto add = [&](std::string_view schema_name, std::string_view layout, std::string_view topic,
                 const mcap::KeyValues& metadata) -> Result<std::uint16_t> {
    auto schema = mcap_.add_schema(schema_name, kSchemaEncoding, mcap::as_bytes(layout));
    if (!schema) return std::move(schema).error();
    return mcap_.add_channel(*schema, topic, kMessageEncoding, metadata);
  };
  auto lidar = add("sylva.LidarPacket.v1", kLidarLayout, kTopicLidarPackets,
                   {{"sensor_model", options.sensor_model}});
  if (!lidar) return std::move(lidar).error();
  auto odometry = add("sylva.Odometry.v1", kOdometryLayout, kTopicOdometry, {});
  if (!odometry) return std::move(odometry).error();
  auto graph = add("sylva.PoseGraph.v1", kPoseGraphLayout, kTopicPoseGraph, {});
  if (!graph) return std::move(graph).error();
  lidar_channel_ = *lidar;
  odometry_channel_ = *odometry;
  pose_graph_channel_ = *graph;
  lidar_sequence_ = odometry_sequence_ = pose_graph_sequence_ = 0;
  last_log_time_ns_ = 0;
  out_of_order_ = 0;
  pose_graph_buffer_.resize(pose_graph_bytes(options.pose_graph_capacity_keyframes));
  return ok_status();
}

Status RecordingWriter::write_sensor_calibration(std::string_view model,
                                                 std::string_view calibration_csv) {
  return mcap_.write_metadata(
      kMetadataSensorCalibration,
      {{"model", std::string(model)}, {"calibration_csv", std::string(calibration_csv)}});
}

Status RecordingWriter::write_scenario(std::string_view scenario_toml, std::uint64_t seed) {
  return mcap_.write_metadata(kMetadataScenario, {{"scenario_toml", std::string(scenario_toml)},
                                                  {"seed", std::to_string(seed)}});
}

Status RecordingWriter::write(std::uint16_t channel_id, std::uint32_t& sequence,
                              StampNs log_time_ns, std::span<const std::byte> data) {
  if (log_time_ns < last_log_time_ns_) ++out_of_order_;
  last_log_time_ns_ = std::max(last_log_time_ns_, log_time_ns);
  const auto t = static_cast<std::uint64_t>(log_time_ns);
  return mcap_.write_message(mcap::MessageHeader{channel_id, sequence++, t, t}, data);
}

Status RecordingWriter::write_lidar_packet(StampNs stamp_ns, std::span<const std::byte> payload) {
  if (Status s = check_stamp(stamp_ns, kTopicLidarPackets); !s) return s;
  return write(lidar_channel_, lidar_sequence_, stamp_ns, payload);
}

Status RecordingWriter::write_odometry(const StampedPose& pose) {
  if (Status s = check_stamp(pose.stamp_ns, kTopicOdometry); !s) return s;
  std::array<std::byte, kOdometryBytes> bytes{};
  encode_odometry(pose, bytes);
  return write(odometry_channel_, odometry_sequence_, pose.stamp_ns, bytes);
}

Status RecordingWriter::write_pose_graph(std::uint64_t graph_version,
                                         std::span<const StampedPose> keyframes,
                                         StampNs log_time_ns) {
  if (keyframes.size() > 0xFFFFFFFFu) {
    return fail(ErrorCode::kCapacity, "/pose_graph: more than 2^32 keyframes");
  }
  if (log_time_ns < 0) {
    log_time_ns = 0;
    for (const StampedPose& k : keyframes) log_time_ns = std::max(log_time_ns, k.stamp_ns);
  }
  if (Status s = check_stamp(log_time_ns, kTopicPoseGraph); !s) return s;
  const std::size_t bytes = pose_graph_bytes(keyframes.size());
  if (pose_graph_buffer_.size() < bytes) pose_graph_buffer_.resize(bytes);
  const std::span<std::byte> out(pose_graph_buffer_.data(), bytes);
  encode_pose_graph(graph_version, keyframes, out);
  return write(pose_graph_channel_, pose_graph_sequence_, log_time_ns, out);
}

// ---- RecordingReader -----------------------------------------------------------------------

Status RecordingReader::open(const std::string& path, const mcap::ReaderOptions& options,
                             ReadOrder order) {
  return start(order, [&](mcap::McapReader& r) { return r.open_file(path, options); });
}

Status RecordingReader::open_bytes(std::span<const std::byte> bytes, std::string name,
                                   const mcap::ReaderOptions& options, ReadOrder order) {
  return start(order, [&](mcap::McapReader& r) { return r.open_bytes(bytes, name, options); });
}

Status RecordingReader::start(ReadOrder order,
                              const std::function<Status(mcap::McapReader&)>& open_mcap) {
  mcap_ = std::make_unique<mcap::McapReader>();
  index_.clear();
  index_.shrink_to_fit();
  next_entry_ = 0;
  scanned_messages_ = 0;
  reread_offset_ = 0;
  scan_error_.reset();
  bad_.clear();
  bad_count_ = 0;
  out_of_order_ = 0;
  last_log_time_ns_ = 0;
  any_message_ = false;
  ordered_ = false;
  if (Status s = open_mcap(*mcap_); !s) return s;
  if (order == ReadOrder::kFile) return ok_status();

  // The scan: the order, the end state, and where the messages start. A file already in
  // log-time order (what the recorder and the simulator write) is then re-read from its first
  // message record by record, holding nothing per message; only a file with messages out of
  // order gets the index, from a second scan sized by the first.
  mcap::MessageView m;
  std::uint64_t messages = 0;
  while (true) {
    auto got = mcap_->next_message(m);
    if (!got) {
      scan_error_ = std::move(got).error();
      break;
    }
    if (!*got) break;
    if (m.in_chunk) {  // chunked messages have no offset of their own: read in file order
      mcap_ = std::make_unique<mcap::McapReader>();
      scan_error_.reset();
      out_of_order_ = 0;
      last_log_time_ns_ = 0;
      any_message_ = false;
      return open_mcap(*mcap_);
    }
    if (messages == 0) reread_offset_ = m.file_offset;
    ++messages;
    note_order(m);
  }
  scanned_messages_ = messages;
  ordered_ = true;
  if (out_of_order_ == 0) return ok_status();
  // Out of order: the offsets of all messages, sorted by log time. The second scan reads what
  // the first did (a scan error ends both at the same message).
  auto indexer = std::make_unique<mcap::McapReader>();
  if (Status s = open_mcap(*indexer); !s) return s;
  index_.reserve(messages);
  while (index_.size() < messages) {
    auto got = indexer->next_message(m);
    if (!got) {
      scan_error_ = std::move(got).error();
      break;
    }
    if (!*got) break;
    index_.push_back(IndexEntry{m.log_time_ns, m.file_offset, m.index});
  }
  if (index_.size() < messages) {
    // The file changed between the scans: hand out what the second found, then say so.
    scanned_messages_ = index_.size();
    if (!scan_error_) {
      scan_error_ = Error{ErrorCode::kIo, mcap_->source_name() + ": the second scan found " +
                                              std::to_string(index_.size()) + " of the " +
                                              std::to_string(messages) + " messages of the first"};
    }
  }
  std::stable_sort(index_.begin(), index_.end(), [](const IndexEntry& a, const IndexEntry& b) {
    return a.log_time_ns < b.log_time_ns;
  });
  return ok_status();
}

void RecordingReader::note_bad(const mcap::MessageView& message, std::string reason) {
  ++bad_count_;
  if (bad_.size() < kMaxBadMessagesKept) {
    bad_.push_back(BadMessage{message.index, message.channel->topic, std::move(reason)});
  }
}

void RecordingReader::note_order(const mcap::MessageView& message) {
  if (any_message_ && message.log_time_ns < last_log_time_ns_) ++out_of_order_;
  any_message_ = true;
  last_log_time_ns_ = std::max(last_log_time_ns_, message.log_time_ns);
}

Result<std::optional<RecordingMessage>> RecordingReader::next() {
  mcap::MessageView m;
  while (true) {
    if (ordered_) {
      if (next_entry_ >= scanned_messages_) {
        if (scan_error_) return *scan_error_;
        return std::optional<RecordingMessage>{};
      }
      if (index_.empty()) {  // in order: the next message record after the last one
        auto got = mcap_->reread_next_message(reread_offset_, next_entry_, m);
        if (!got) return std::move(got).error();
        if (!*got) {
          return fail(ErrorCode::kIo, mcap_->source_name() + ": message " +
                                          std::to_string(next_entry_) +
                                          " is no longer where the scan at open found it");
        }
        ++next_entry_;
      } else {
        const IndexEntry& entry = index_[next_entry_++];
        if (Status s = mcap_->read_message_at(entry.offset, entry.index, m); !s) {
          return std::move(s).error();
        }
      }
    } else {
      auto got = mcap_->next_message(m);
      if (!got) return std::move(got).error();
      if (!*got) return std::optional<RecordingMessage>{};
      note_order(m);
    }
    if (auto decoded = decode(m)) return decoded;
  }
}

std::optional<RecordingMessage> RecordingReader::decode(const mcap::MessageView& m) {
  const std::string_view topic = m.channel->topic;
  const auto log_time = static_cast<StampNs>(m.log_time_ns);
  const bool ours = m.channel->message_encoding == kMessageEncoding;
  if (ours && topic == kTopicLidarPackets) {
    if (m.data.empty()) {
      note_bad(m, "empty LiDAR packet");
      return std::nullopt;
    }
    return LidarPacketMessage{log_time, m.data};
  }
  if (ours && topic == kTopicOdometry) {
    auto pose = decode_odometry(m.data);
    if (!pose) {
      note_bad(m, pose.error().message);
      return std::nullopt;
    }
    return OdometryMessage{*pose};
  }
  if (ours && topic == kTopicPoseGraph) {
    std::uint64_t graph_version = 0;
    if (Status s = decode_pose_graph(m.data, graph_version, keyframes_); !s) {
      note_bad(m, s.error().message);
      return std::nullopt;
    }
    return PoseGraphMessage{log_time, graph_version, std::span<const StampedPose>(keyframes_)};
  }
  return OtherMessage{topic, log_time, m.data};
}

Result<SensorCalibration> RecordingReader::sensor_calibration() {
  auto record = mcap_->read_metadata(kMetadataSensorCalibration);
  if (!record) return std::move(record).error();
  SensorCalibration out;
  const auto model = record->values.find("model");
  const auto csv = record->values.find("calibration_csv");
  if (model == record->values.end() || csv == record->values.end()) {
    return fail(ErrorCode::kParse, mcap_->source_name() +
                                       ": metadata 'sensor_calibration': expected keys model and "
                                       "calibration_csv");
  }
  out.model = model->second;
  out.calibration_csv = csv->second;
  return out;
}

Result<Scenario> RecordingReader::scenario() {
  auto record = mcap_->read_metadata(kMetadataScenario);
  if (!record) return std::move(record).error();
  const auto toml = record->values.find("scenario_toml");
  const auto seed = record->values.find("seed");
  if (toml == record->values.end() || seed == record->values.end()) {
    return fail(ErrorCode::kParse, mcap_->source_name() +
                                       ": metadata 'scenario': expected keys scenario_toml and "
                                       "seed");
  }
  Scenario out;
  out.scenario_toml = toml->second;
  const std::string& text = seed->second;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out.seed);
  if (ec != std::errc{} || end != text.data() + text.size()) {
    return fail(ErrorCode::kParse, mcap_->source_name() +
                                       ": metadata 'scenario': seed: expected an unsigned "
                                       "integer, found '" +
                                       text + "'");
  }
  return out;
}

std::string RecordingReader::sensor_model() const {
  for (const auto& [id, channel] : mcap_->channels()) {
    if (channel.topic == kTopicLidarPackets) {
      const auto it = channel.metadata.find("sensor_model");
      return it == channel.metadata.end() ? std::string() : it->second;
    }
  }
  return {};
}

}  // namespace sylva::recording
