// sylva's pose wire protocol, version 1: encode, parse, CRC and fragment reassembly.
#include "drivers/pose/pose_protocol.hpp"

#include <bit>
#include <cstring>
#include <string>

namespace sylva::pose {
namespace {

static_assert(std::endian::native == std::endian::little ||
              std::endian::native == std::endian::big);

void put_u64(std::span<std::byte> b, std::size_t at, std::uint64_t v) {
  for (std::size_t i = 0; i < 8; ++i) b[at + i] = static_cast<std::byte>((v >> (8 * i)) & 0xFFu);
}
void put_u32(std::span<std::byte> b, std::size_t at, std::uint32_t v) {
  for (std::size_t i = 0; i < 4; ++i) b[at + i] = static_cast<std::byte>((v >> (8 * i)) & 0xFFu);
}
void put_u16(std::span<std::byte> b, std::size_t at, std::uint16_t v) {
  b[at] = static_cast<std::byte>(v & 0xFFu);
  b[at + 1] = static_cast<std::byte>((v >> 8) & 0xFFu);
}
void put_f64(std::span<std::byte> b, std::size_t at, double v) {
  put_u64(b, at, std::bit_cast<std::uint64_t>(v));
}
std::uint64_t get_u64(std::span<const std::byte> b, std::size_t at) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(b[at + i]) << (8 * i);
  return v;
}
std::uint32_t get_u32(std::span<const std::byte> b, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(b[at + i]) << (8 * i);
  return v;
}
std::uint16_t get_u16(std::span<const std::byte> b, std::size_t at) {
  return static_cast<std::uint16_t>(static_cast<unsigned>(b[at]) |
                                    (static_cast<unsigned>(b[at + 1]) << 8));
}
double get_f64(std::span<const std::byte> b, std::size_t at) {
  return std::bit_cast<double>(get_u64(b, at));
}

void put_pose(std::span<std::byte> b, std::size_t at, const StampedPose& p) {
  put_u64(b, at, static_cast<std::uint64_t>(p.stamp_ns));
  put_f64(b, at + 8, p.pose.translation_m.x_m);
  put_f64(b, at + 16, p.pose.translation_m.y_m);
  put_f64(b, at + 24, p.pose.translation_m.z_m);
  put_f64(b, at + 32, p.pose.rotation.w);
  put_f64(b, at + 40, p.pose.rotation.x);
  put_f64(b, at + 48, p.pose.rotation.y);
  put_f64(b, at + 56, p.pose.rotation.z);
}
StampedPose get_pose(std::span<const std::byte> b, std::size_t at) {
  StampedPose p;
  p.stamp_ns = static_cast<StampNs>(get_u64(b, at));
  p.pose.translation_m = {get_f64(b, at + 8), get_f64(b, at + 16), get_f64(b, at + 24)};
  p.pose.rotation = {get_f64(b, at + 32), get_f64(b, at + 40), get_f64(b, at + 48),
                     get_f64(b, at + 56)};
  return p;
}

void put_header(std::span<std::byte> b, MessageType type, std::uint32_t payload_bytes,
                std::uint32_t sequence) {
  for (std::size_t i = 0; i < 4; ++i) b[i] = static_cast<std::byte>(kMagic[i]);
  b[4] = static_cast<std::byte>(kVersion);
  b[5] = static_cast<std::byte>(type);
  put_u16(b, 6, 0);
  put_u32(b, 8, payload_bytes);
  put_u32(b, 12, sequence);
}

std::size_t finish(std::span<std::byte> b, std::size_t payload_bytes) {
  const std::size_t body = kHeaderBytes + payload_bytes;
  put_u32(b, body, crc32(b.first(body)));
  return body + kCrcBytes;
}

std::string hex8(std::uint32_t v) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string s = "0x";
  for (int i = 7; i >= 0; --i) s += kHex[(v >> (4 * i)) & 0xFu];
  return s;
}

}  // namespace

std::size_t encode_odometry(const StampedPose& pose, std::uint32_t sequence,
                            std::span<std::byte, kOdometryDatagramBytes> out) noexcept {
  put_header(out, MessageType::kOdometry, kOdometryPayloadBytes, sequence);
  put_pose(out, kHeaderBytes, pose);
  return finish(out, kOdometryPayloadBytes);
}

std::size_t fragment_count(std::size_t keyframe_count) noexcept {
  if (keyframe_count == 0) return 1;
  return (keyframe_count + kMaxKeyframesPerFragment - 1) / kMaxKeyframesPerFragment;
}

std::size_t encode_graph_fragment(std::uint64_t graph_version,
                                  std::span<const StampedPose> keyframes,
                                  std::uint16_t fragment_index, std::uint32_t sequence,
                                  std::span<std::byte> out) noexcept {
  const std::size_t first = static_cast<std::size_t>(fragment_index) * kMaxKeyframesPerFragment;
  const std::size_t n =
      first >= keyframes.size() ? 0 : std::min(kMaxKeyframesPerFragment, keyframes.size() - first);
  const std::size_t payload = kFragmentHeaderBytes + n * kPoseRecordBytes;
  put_header(out, MessageType::kGraphFragment, static_cast<std::uint32_t>(payload), sequence);
  const std::size_t at = kHeaderBytes;
  put_u64(out, at, graph_version);
  put_u32(out, at + 8, static_cast<std::uint32_t>(keyframes.size()));
  put_u16(out, at + 12, fragment_index);
  put_u16(out, at + 14, static_cast<std::uint16_t>(fragment_count(keyframes.size())));
  put_u32(out, at + 16, static_cast<std::uint32_t>(first));
  put_u32(out, at + 20, static_cast<std::uint32_t>(n));
  put_u64(out, at + 24, 0);
  for (std::size_t i = 0; i < n; ++i) {
    put_pose(out, at + kFragmentHeaderBytes + i * kPoseRecordBytes, keyframes[first + i]);
  }
  return finish(out, payload);
}

Result<Message> parse(std::span<const std::byte> d) {
  if (d.size() < kHeaderBytes + kCrcBytes) {
    return fail(ErrorCode::kParse, "pose datagram: size " + std::to_string(d.size()) +
                                       ": expected at least " +
                                       std::to_string(kHeaderBytes + kCrcBytes) + " bytes");
  }
  for (std::size_t i = 0; i < 4; ++i) {
    if (static_cast<std::uint8_t>(d[i]) != kMagic[i]) {
      return fail(ErrorCode::kParse,
                  "pose datagram: magic: expected \"SYPS\", found " + hex8(get_u32(d, 0)));
    }
  }
  const auto version = static_cast<std::uint8_t>(d[4]);
  if (version != kVersion) {
    return fail(ErrorCode::kUnsupported, "pose datagram: version " + std::to_string(version) +
                                             ": this build speaks version 1");
  }
  const std::uint32_t payload = get_u32(d, 8);
  if (static_cast<std::uint64_t>(payload) + kHeaderBytes + kCrcBytes != d.size()) {
    return fail(ErrorCode::kParse, "pose datagram: payload bytes " + std::to_string(payload) +
                                       " do not match the datagram size " +
                                       std::to_string(d.size()));
  }
  const std::size_t body = kHeaderBytes + payload;
  const std::uint32_t stored = get_u32(d, body);
  const std::uint32_t computed = crc32(d.first(body));
  if (stored != computed) {
    return fail(ErrorCode::kParse,
                "pose datagram: CRC " + hex8(stored) + ", computed " + hex8(computed));
  }
  if (get_u16(d, 6) != 0) {
    return fail(ErrorCode::kParse,
                "pose datagram: flags: expected 0, found " + std::to_string(get_u16(d, 6)));
  }
  Message m;
  m.sequence = get_u32(d, 12);
  const auto type = static_cast<std::uint8_t>(d[5]);
  if (type == static_cast<std::uint8_t>(MessageType::kOdometry)) {
    if (payload != kOdometryPayloadBytes) {
      return fail(ErrorCode::kParse, "pose datagram: odometry payload " + std::to_string(payload) +
                                         " bytes: expected 64");
    }
    m.type = MessageType::kOdometry;
    m.odometry = get_pose(d, kHeaderBytes);
    return m;
  }
  if (type != static_cast<std::uint8_t>(MessageType::kGraphFragment)) {
    return fail(ErrorCode::kParse, "pose datagram: type " + std::to_string(type) +
                                       ": expected 1 (odometry) or 2 (graph fragment)");
  }
  if (payload < kFragmentHeaderBytes) {
    return fail(ErrorCode::kParse, "pose datagram: graph fragment payload " +
                                       std::to_string(payload) + " bytes: expected at least 32");
  }
  m.type = MessageType::kGraphFragment;
  GraphFragment& f = m.fragment;
  const std::size_t at = kHeaderBytes;
  f.graph_version = get_u64(d, at);
  f.keyframe_total = get_u32(d, at + 8);
  f.fragment_index = get_u16(d, at + 12);
  f.fragment_count = get_u16(d, at + 14);
  f.first_keyframe = get_u32(d, at + 16);
  f.keyframes_in_fragment = get_u32(d, at + 20);
  // Built only on the error path: parsing a good datagram allocates nothing.
  const auto where = [&f] {
    return "pose datagram: graph " + std::to_string(f.graph_version) + " fragment " +
           std::to_string(f.fragment_index);
  };
  if (static_cast<std::uint64_t>(f.keyframes_in_fragment) * kPoseRecordBytes !=
      payload - kFragmentHeaderBytes) {
    return fail(ErrorCode::kParse, where() + ": " + std::to_string(f.keyframes_in_fragment) +
                                       " keyframes do not fill the payload of " +
                                       std::to_string(payload) + " bytes");
  }
  if (f.keyframes_in_fragment > kMaxKeyframesPerFragment) {
    return fail(ErrorCode::kParse, where() + ": " + std::to_string(f.keyframes_in_fragment) +
                                       " keyframes: at most 21 a fragment");
  }
  if (f.fragment_count == 0 || f.fragment_index >= f.fragment_count ||
      f.fragment_count != fragment_count(f.keyframe_total)) {
    return fail(ErrorCode::kParse, where() + ": fragment count " +
                                       std::to_string(f.fragment_count) + " does not fit " +
                                       std::to_string(f.keyframe_total) +
                                       " keyframes (21 a fragment)");
  }
  const std::uint64_t first =
      static_cast<std::uint64_t>(f.fragment_index) * kMaxKeyframesPerFragment;
  const std::uint64_t expected_n =
      first >= f.keyframe_total
          ? 0
          : std::min<std::uint64_t>(kMaxKeyframesPerFragment, f.keyframe_total - first);
  if (f.first_keyframe != first || f.keyframes_in_fragment != expected_n) {
    return fail(ErrorCode::kParse, where() + ": keyframes " + std::to_string(f.first_keyframe) +
                                       "+" + std::to_string(f.keyframes_in_fragment) +
                                       ": expected " + std::to_string(first) + "+" +
                                       std::to_string(expected_n));
  }
  if (get_u64(d, at + 24) != 0) {
    return fail(ErrorCode::kParse, where() + ": reserved field is not 0");
  }
  f.keyframe_bytes = d.subspan(at + kFragmentHeaderBytes, payload - kFragmentHeaderBytes);
  return m;
}

StampedPose fragment_keyframe(const GraphFragment& fragment, std::size_t i) noexcept {
  return get_pose(fragment.keyframe_bytes, i * kPoseRecordBytes);
}

PoseGraphAssembler::PoseGraphAssembler(std::size_t max_keyframes)
    : keyframes_(max_keyframes), have_(fragment_count(max_keyframes), 0) {}

void PoseGraphAssembler::begin(const GraphFragment& f) {
  if (assembling_) ++counters_.abandoned;
  assembling_ = true;
  version_ = f.graph_version;
  total_ = f.keyframe_total;
  count_ = f.fragment_count;
  received_ = 0;
  std::fill(have_.begin(), have_.begin() + count_, std::uint8_t{0});
}

bool PoseGraphAssembler::would_complete(const GraphFragment& f) const {
  if (f.keyframe_total > keyframes_.size()) return false;
  if (completed_any_ && f.graph_version <= last_completed_version_ &&
      !(assembling_ && f.graph_version == version_)) {
    return false;
  }
  if (!assembling_ || f.graph_version > version_) return f.fragment_count == 1;
  if (f.graph_version < version_ || f.keyframe_total != total_ || f.fragment_count != count_) {
    return false;
  }
  return have_[f.fragment_index] == 0 && received_ + 1 == count_;
}

bool PoseGraphAssembler::add(const GraphFragment& f) {
  ++counters_.fragments;
  if (f.keyframe_total > keyframes_.size()) {
    ++counters_.too_large;
    return false;
  }
  if (completed_any_ && f.graph_version <= last_completed_version_ &&
      !(assembling_ && f.graph_version == version_)) {
    ++counters_.stale_fragments;
    return false;
  }
  if (!assembling_ || f.graph_version > version_) {
    begin(f);
  } else if (f.graph_version < version_) {
    ++counters_.stale_fragments;
    return false;
  } else if (f.keyframe_total != total_ || f.fragment_count != count_) {
    ++counters_.inconsistent;
    return false;
  }
  if (have_[f.fragment_index] != 0) {
    ++counters_.duplicate_fragments;
    return false;
  }
  have_[f.fragment_index] = 1;
  for (std::uint32_t i = 0; i < f.keyframes_in_fragment; ++i) {
    keyframes_[f.first_keyframe + i] = fragment_keyframe(f, i);
  }
  if (++received_ < count_) return false;
  assembling_ = false;
  completed_any_ = true;
  last_completed_version_ = version_;
  ++counters_.graphs;
  return true;
}

}  // namespace sylva::pose
