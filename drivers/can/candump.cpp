// candump -l log parsing and replay: see candump.hpp.
#include "drivers/can/candump.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace sylva::can {
namespace {

constexpr std::uint32_t kErrFlag = 0x20000000u;  // CAN_ERR_FLAG in linux/can.h

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

Error bad(std::size_t line, const std::string& what) {
  return fail(ErrorCode::kParse, "line " + std::to_string(line) + ": " + what);
}

}  // namespace

Result<CandumpRecord> parse_candump_line(std::string_view s, std::size_t line) {
  while (!s.empty() && (s.back() == '\r' || s.back() == '\n' || s.back() == ' '))
    s.remove_suffix(1);
  CandumpRecord r;
  if (s.size() < 3 || s[0] != '(') return bad(line, "expected \"(SECONDS.MICROS) IFACE ID#DATA\"");
  const auto close = s.find(')');
  if (close == std::string_view::npos) return bad(line, "timestamp: no closing ')'");
  const std::string_view stamp = s.substr(1, close - 1);
  const auto dot = stamp.find('.');
  if (dot == std::string_view::npos || dot == 0 || stamp.size() - dot - 1 != 6) {
    return bad(line, "timestamp: expected SECONDS.MICROSECONDS (6 digits), found \"" +
                         std::string(stamp) + "\"");
  }
  std::int64_t sec = 0, usec = 0;
  for (std::size_t i = 0; i < stamp.size(); ++i) {
    if (i == dot) continue;
    const char c = stamp[i];
    if (c < '0' || c > '9') {
      return bad(line, "timestamp: expected digits, found \"" + std::string(stamp) + "\"");
    }
    // Found by fuzzing: more digits overflowed the nanosecond stamp. 4e9 s is the year 2096.
    if (i < dot && sec >= 400'000'000) {
      return bad(line, "timestamp: seconds out of range (at most 3999999999), found \"" +
                           std::string(stamp) + "\"");
    }
    if (i < dot)
      sec = sec * 10 + (c - '0');
    else
      usec = usec * 10 + (c - '0');
  }
  r.stamp_ns = sec * 1'000'000'000 + usec * 1000;
  std::string_view rest = s.substr(close + 1);
  if (rest.empty() || rest[0] != ' ') return bad(line, "expected a space after the timestamp");
  rest.remove_prefix(1);
  const auto space = rest.find(' ');
  if (space == std::string_view::npos || space == 0) return bad(line, "expected \"IFACE ID#DATA\"");
  r.interface = rest.substr(0, space);
  std::string_view frame = rest.substr(space + 1);
  const auto hash = frame.find('#');
  if (hash == std::string_view::npos)
    return bad(line, "frame: expected ID#DATA, found \"" + std::string(frame) + "\"");
  const std::string_view id = frame.substr(0, hash);
  std::string_view data = frame.substr(hash + 1);
  if (!data.empty() && data[0] == '#') {
    return fail(ErrorCode::kUnsupported,
                "line " + std::to_string(line) + ": a CAN FD frame (##): classic CAN only");
  }
  if (id.size() != 3 && id.size() != 8) {
    return bad(line, "frame id: expected 3 (standard) or 8 (extended) hex digits, found \"" +
                         std::string(id) + "\"");
  }
  std::uint32_t v = 0;
  for (const char c : id) {
    const int d = hex_digit(c);
    if (d < 0) return bad(line, "frame id: not hex: \"" + std::string(id) + "\"");
    v = (v << 4) | static_cast<std::uint32_t>(d);
  }
  hal::CanFrame& f = r.frame;
  f.stamp_ns = r.stamp_ns;
  if (id.size() == 3) {
    if (v > 0x7FF) return bad(line, "standard frame id above 0x7FF: \"" + std::string(id) + "\"");
    f.id = v;
  } else {
    f.error = (v & kErrFlag) != 0;
    f.extended = !f.error;
    if ((v & 0xC0000000u) != 0)
      return bad(line,
                 "extended frame id above 0x1FFFFFFF with flags: \"" + std::string(id) + "\"");
    f.id = v & 0x1FFFFFFFu;
  }
  if (!data.empty() && (data[0] == 'R' || data[0] == 'r')) {
    f.remote = true;
    if (data.size() == 2 && data[1] >= '0' && data[1] <= '8')
      f.dlc = static_cast<std::uint8_t>(data[1] - '0');
    else if (data.size() != 1)
      return bad(line, "remote frame: expected R or R0..R8");
    return r;
  }
  std::size_t n = 0;
  for (std::size_t i = 0; i < data.size();) {
    if (data[i] == '.') {
      ++i;
      continue;
    }
    if (i + 1 >= data.size()) return bad(line, "data: odd number of hex digits");
    const int hi = hex_digit(data[i]), lo = hex_digit(data[i + 1]);
    if (hi < 0 || lo < 0) return bad(line, "data: not hex: \"" + std::string(data) + "\"");
    if (n == 8) return bad(line, "data: more than 8 bytes");
    f.data[n++] = static_cast<std::uint8_t>(hi * 16 + lo);
    i += 2;
  }
  f.dlc = static_cast<std::uint8_t>(n);
  return r;
}

std::string format_candump_line(const hal::CanFrame& f, std::string_view interface) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  const std::int64_t sec = f.stamp_ns / 1'000'000'000;
  const std::int64_t usec = (f.stamp_ns % 1'000'000'000) / 1000;
  char stamp[48];
  std::snprintf(stamp, sizeof(stamp), "(%lld.%06lld) ", static_cast<long long>(sec),
                static_cast<long long>(usec));
  std::string s(stamp);
  s.append(interface);
  s.push_back(' ');
  const bool eight = f.extended || f.error;
  const std::uint32_t id = f.error ? (f.id | kErrFlag) : f.id;
  for (int i = eight ? 7 : 2; i >= 0; --i) s += kHex[(id >> (4 * i)) & 0xF];
  s += '#';
  if (f.remote) {
    s += 'R';
    if (f.dlc > 0) s += static_cast<char>('0' + f.dlc);
    return s;
  }
  for (std::size_t i = 0; i < f.dlc && i < 8; ++i) {
    s += kHex[f.data[i] >> 4];
    s += kHex[f.data[i] & 0xF];
  }
  return s;
}

Result<CandumpReplayBus> CandumpReplayBus::from_text(std::string_view text, const std::string& name,
                                                     hal::Clock& clock, double speed) {
  if (!(speed > 0.0)) return fail(ErrorCode::kInvalidArgument, name + ": replay speed must be > 0");
  CandumpReplayBus bus(clock, speed);
  std::size_t line = 0, at = 0;
  while (at < text.size()) {
    auto end = text.find('\n', at);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view l = text.substr(at, end - at);
    at = end + 1;
    ++line;
    if (l.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    auto rec = parse_candump_line(l, line);
    if (!rec) {
      Error e = std::move(rec).error();
      e.message = name + ":" + e.message;
      return e;
    }
    bus.frames_.push_back(rec->frame);
  }
  bus.sent_.reserve(1024);
  return bus;
}

Result<CandumpReplayBus> CandumpReplayBus::open(const std::string& path, hal::Clock& clock,
                                                double speed) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorCode::kIo, path + ": cannot open");
  std::ostringstream text;
  text << in.rdbuf();
  return from_text(text.str(), path, clock, speed);
}

Result<std::size_t> CandumpReplayBus::receive(std::span<hal::CanFrame> out, int timeout_ms) {
  std::size_t n = 0;
  if (frames_.empty()) return n;
  if (!started_) {
    started_ = true;
    start_clock_ns_ = clock_->now_ns();
  }
  const StampNs log0 = frames_.front().stamp_ns;
  auto due_ns = [&](const hal::CanFrame& f) {
    return start_clock_ns_ +
           static_cast<StampNs>(std::llround(static_cast<double>(f.stamp_ns - log0) / speed_));
  };
  if (next_ < frames_.size() && timeout_ms != 0) {
    const StampNs due = due_ns(frames_[next_]);
    const StampNs limit = timeout_ms < 0 ? due : clock_->now_ns() + StampNs{timeout_ms} * 1'000'000;
    if (due > clock_->now_ns()) clock_->sleep_until_ns(due < limit ? due : limit);
  }
  const StampNs now = clock_->now_ns();
  while (n < out.size() && next_ < frames_.size() && due_ns(frames_[next_]) <= now) {
    out[n++] = frames_[next_++];
  }
  return n;
}

Status CandumpReplayBus::send(const hal::CanFrame& frame) {
  sent_.push_back(frame);
  return ok_status();
}

}  // namespace sylva::can
