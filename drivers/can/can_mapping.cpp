// CAN signal mapping and sylva's status frame: see can_mapping.hpp.
#include "drivers/can/can_mapping.hpp"

#include <charconv>
#include <cmath>
#include <vector>

namespace sylva::can {
namespace {

std::vector<std::string_view> split_words(std::string_view text) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < text.size() && text[i] != ' ' && text[i] != '\t') ++i;
    if (i > start) words.push_back(text.substr(start, i - start));
  }
  return words;
}

bool parse_uint(std::string_view w, std::uint64_t& v) {
  int base = 10;
  if (w.size() > 2 && w[0] == '0' && (w[1] == 'x' || w[1] == 'X')) {
    w.remove_prefix(2);
    base = 16;
  }
  if (w.empty()) return false;
  const auto [end, ec] = std::from_chars(w.data(), w.data() + w.size(), v, base);
  return ec == std::errc() && end == w.data() + w.size();
}

bool parse_double(std::string_view w, double& v) {
  if (w.empty()) return false;
  const auto [end, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
  return ec == std::errc() && end == w.data() + w.size() && std::isfinite(v);
}

}  // namespace

const char* to_string(RobotSignal signal) {
  switch (signal) {
    case RobotSignal::kHeartbeat:
      return "heartbeat";
    case RobotSignal::kState:
      return "state";
    case RobotSignal::kBatteryV:
      return "battery_v";
    case RobotSignal::kWheelLeftMps:
      return "wheel_left_mps";
    case RobotSignal::kWheelRightMps:
      return "wheel_right_mps";
  }
  return "?";
}

Result<SignalSpec> parse_signal_spec(std::string_view text, const std::string& what) {
  SignalSpec s;
  const auto w = split_words(text);
  if (w.empty()) return s;  // disabled
  const std::string expected = "expected \"ID BYTE_OFFSET BYTE_LENGTH le|be u|s SCALE [OFFSET]\"";
  if (w.size() != 6 && w.size() != 7) {
    return fail(ErrorCode::kConfig, what + ": " + expected + ", found " + std::to_string(w.size()) +
                                        " words in \"" + std::string(text) + "\"");
  }
  std::uint64_t id = 0, offset = 0, length = 0;
  if (!parse_uint(w[0], id) || id > 0x1FFFFFFF) {
    return fail(ErrorCode::kConfig,
                what + ": frame id: expected 0 .. 0x1FFFFFFF, found \"" + std::string(w[0]) + "\"");
  }
  if (!parse_uint(w[1], offset) || offset > 7) {
    return fail(ErrorCode::kConfig,
                what + ": byte offset: expected 0 .. 7, found \"" + std::string(w[1]) + "\"");
  }
  if (!parse_uint(w[2], length) || length < 1 || length > 8 || offset + length > 8) {
    return fail(ErrorCode::kConfig,
                what + ": byte length: expected 1 .. " + std::to_string(8 - offset) + " (offset " +
                    std::to_string(offset) + "), found \"" + std::string(w[2]) + "\"");
  }
  if (w[3] != "le" && w[3] != "be") {
    return fail(ErrorCode::kConfig,
                what + ": endianness: expected le or be, found \"" + std::string(w[3]) + "\"");
  }
  if (w[4] != "u" && w[4] != "s") {
    return fail(ErrorCode::kConfig,
                what + ": signedness: expected u or s, found \"" + std::string(w[4]) + "\"");
  }
  if (!parse_double(w[5], s.scale)) {
    return fail(ErrorCode::kConfig,
                what + ": scale: expected a number, found \"" + std::string(w[5]) + "\"");
  }
  if (w.size() == 7 && !parse_double(w[6], s.offset)) {
    return fail(ErrorCode::kConfig,
                what + ": offset: expected a number, found \"" + std::string(w[6]) + "\"");
  }
  s.enabled = true;
  s.frame_id = static_cast<std::uint32_t>(id);
  s.extended = id > 0x7FF;
  s.byte_offset = static_cast<std::uint8_t>(offset);
  s.byte_length = static_cast<std::uint8_t>(length);
  s.little_endian = w[3] == "le";
  s.is_signed = w[4] == "s";
  return s;
}

bool extract_signal(const SignalSpec& spec, const hal::CanFrame& frame, double& value) {
  if (!spec.enabled || frame.error || frame.remote || frame.id != spec.frame_id ||
      frame.extended != spec.extended) {
    return false;
  }
  if (static_cast<unsigned>(spec.byte_offset) + spec.byte_length > frame.dlc) return false;
  std::uint64_t raw = 0;
  for (std::size_t i = 0; i < spec.byte_length; ++i) {
    const std::size_t byte =
        spec.little_endian ? spec.byte_offset + i : spec.byte_offset + spec.byte_length - 1 - i;
    raw |= static_cast<std::uint64_t>(frame.data[byte]) << (8 * i);
  }
  const unsigned bits = 8u * spec.byte_length;
  if (spec.is_signed && bits < 64 && (raw >> (bits - 1)) != 0) {
    raw |= ~std::uint64_t{0} << bits;  // sign-extend
  }
  const double r = spec.is_signed ? static_cast<double>(static_cast<std::int64_t>(raw))
                                  : static_cast<double>(raw);
  value = r * spec.scale + spec.offset;
  return true;
}

void CanMapping::apply(const hal::CanFrame& frame, RobotStatus& status) const {
  if (frame.error || frame.remote) return;
  bool matched = false, short_frame = false;
  for (std::size_t i = 0; i < kRobotSignalCount; ++i) {
    double v = 0.0;
    if (extract_signal(specs_[i], frame, v)) {
      status.value[i] = v;
      status.stamp_ns[i] = frame.stamp_ns;
      ++status.updates[i];
      matched = true;
    } else if (specs_[i].enabled && frame.id == specs_[i].frame_id &&
               frame.extended == specs_[i].extended) {
      short_frame = true;
    }
  }
  if (short_frame)
    ++status.short_frames;
  else if (!matched)
    ++status.unmapped_frames;
}

hal::CanFrame encode_status_frame(std::uint32_t frame_id, const SylvaStatus& s,
                                  std::uint8_t counter) {
  hal::CanFrame f;
  f.id = frame_id;
  f.extended = frame_id > 0x7FF;
  f.dlc = 8;
  auto sat16 = [](std::uint32_t v) { return static_cast<std::uint16_t>(v > 0xFFFF ? 0xFFFF : v); };
  const std::uint16_t payloads = sat16(s.payloads), misses = sat16(s.deadline_misses),
                      trees = sat16(s.trees);
  f.data = {s.state,
            static_cast<std::uint8_t>(payloads & 0xFF),
            static_cast<std::uint8_t>(payloads >> 8),
            static_cast<std::uint8_t>(misses & 0xFF),
            static_cast<std::uint8_t>(misses >> 8),
            static_cast<std::uint8_t>(trees & 0xFF),
            static_cast<std::uint8_t>(trees >> 8),
            counter};
  return f;
}

Result<bool> StatusFrameSender::tick(hal::CanBus& bus, StampNs now_ns, const SylvaStatus& status) {
  if (!started_) {
    started_ = true;
    next_ns_ = now_ns;
  }
  if (now_ns < next_ns_) return false;
  next_ns_ += period_ns_;
  if (next_ns_ <= now_ns) next_ns_ = now_ns + period_ns_;  // late: re-phase, no catch-up burst
  Status s = bus.send(encode_status_frame(frame_id_, status, counter_++));
  if (!s) {
    ++failures_;
    return std::move(s).error();
  }
  ++sent_;
  return true;
}

}  // namespace sylva::can
