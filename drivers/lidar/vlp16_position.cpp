// Velodyne VLP-16 position packet parser (see vlp16_position.hpp for the layout).
#include "drivers/lidar/vlp16_position.hpp"

#include <cmath>
#include <string>

#include "drivers/lidar/wire.hpp"

namespace sylva::lidar {
namespace {

constexpr double kKnotToMps = 1852.0 / 3600.0;
constexpr std::size_t kMaxFields = 24;

bool is_digit(char c) { return c >= '0' && c <= '9'; }
unsigned digit(char c) { return static_cast<unsigned>(c - '0'); }

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

std::string quoted(std::string_view s) {
  std::string q;
  q.reserve(s.size() + 2);
  q.push_back('"');
  q.append(s);
  q.push_back('"');
  return q;
}

/// Up to 18 fraction digits as a number below 1 (more digits are read but ignored).
bool fraction(std::string_view s, double& value) {
  std::uint64_t f = 0;
  double scale = 1.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!is_digit(s[i])) return false;
    if (i < 18) {
      f = f * 10 + digit(s[i]);
      scale *= 10.0;
    }
  }
  value = static_cast<double>(f) / scale;
  return true;
}

/// DIGITS[.DIGITS]: the value and the number of digits before the point.
bool decimal(std::string_view s, double& value, std::size_t& int_digits) {
  std::size_t i = 0;
  double x = 0.0;
  while (i < s.size() && is_digit(s[i])) x = x * 10.0 + digit(s[i++]);
  int_digits = i;
  if (i == 0) return false;
  double f = 0.0;
  if (i < s.size() && (s[i] != '.' || !fraction(s.substr(i + 1), f))) return false;
  value = x + f;
  return std::isfinite(value);
}

/// The fields of one sentence and the error prefix that names them.
class Sentence {
 public:
  Sentence(std::string_view address, std::span<const std::string_view> fields,
           const char* const* names)
      : address_(address), fields_(fields), names_(names) {}

  [[nodiscard]] std::string_view operator[](std::size_t i) const {
    return i < fields_.size() ? fields_[i] : std::string_view{};
  }
  [[nodiscard]] std::string_view address() const { return address_; }
  [[nodiscard]] Error bad(std::size_t i, const std::string& expected) const {
    return fail(ErrorCode::kParse, "NMEA $" + std::string(address_) + " field " +
                                       std::to_string(i) + " (" + names_[i] + ") " +
                                       quoted((*this)[i]) + ": expected " + expected);
  }

  /// hhmmss[.s...]; empty = no time.
  Status time(std::size_t i, NmeaFix& fix) const {
    const std::string_view s = (*this)[i];
    if (s.empty()) return {};
    bool ok = s.size() >= 6;
    for (std::size_t k = 0; ok && k < 6; ++k) ok = is_digit(s[k]);
    double frac = 0.0;
    if (ok && s.size() > 6) ok = s[6] == '.' && fraction(s.substr(7), frac);
    if (ok) {
      fix.hour = digit(s[0]) * 10 + digit(s[1]);
      fix.minute = digit(s[2]) * 10 + digit(s[3]);
      const unsigned whole = digit(s[4]) * 10 + digit(s[5]);
      fix.second = whole + frac;
      ok = fix.hour < 24 && fix.minute < 60 && whole <= 60;  // 60: a leap second
    }
    if (!ok) return bad(i, "hhmmss[.sss] UTC (hour below 24, minute below 60, second up to 60)");
    fix.has_time = true;
    return {};
  }

  /// (d)ddmm.mmmm and its hemisphere in the next field; both empty = no position.
  Status angle(std::size_t i, std::size_t degree_digits, double limit_deg, char positive,
               char negative, double& out_deg, bool& present) const {
    const std::string_view s = (*this)[i];
    const std::string_view h = (*this)[i + 1];
    present = false;
    if (s.empty() && h.empty()) return {};
    double v = 0.0;
    std::size_t int_digits = 0;
    const std::string format = degree_digits == 2 ? "ddmm.mmmm" : "dddmm.mmmm";
    if (!decimal(s, v, int_digits) || int_digits != degree_digits + 2) {
      return bad(i, format + " (" + std::to_string(degree_digits) + " digits of degrees)");
    }
    const double degrees = std::floor(v / 100.0);
    const double minutes = v - degrees * 100.0;
    if (!(minutes < 60.0)) return bad(i, format + " with minutes below 60");
    out_deg = degrees + minutes / 60.0;
    if (out_deg > limit_deg) {
      return bad(
          i, format + " of at most " + std::to_string(static_cast<int>(limit_deg)) + " degrees");
    }
    if (h.size() != 1 || (h[0] != positive && h[0] != negative)) {
      return bad(i + 1, std::string(1, positive) + " or " + std::string(1, negative));
    }
    if (h[0] == negative) out_deg = -out_deg;
    present = true;
    return {};
  }

  /// A non-negative decimal at most `limit`; empty = absent.
  Status number(std::size_t i, double limit, double& out, bool& present) const {
    const std::string_view s = (*this)[i];
    present = false;
    if (s.empty()) return {};
    std::size_t int_digits = 0;
    if (!decimal(s, out, int_digits) || out > limit) {
      return bad(i, "a decimal number from 0 to " + std::to_string(static_cast<long>(limit)));
    }
    present = true;
    return {};
  }

  /// A whole number at most `limit`; empty = 0.
  Status whole(std::size_t i, std::uint32_t limit, std::uint32_t& out) const {
    const std::string_view s = (*this)[i];
    out = 0;
    bool ok = s.size() <= 4;
    for (const char c : s) {
      ok = ok && is_digit(c);
      if (ok) out = out * 10 + digit(c);
    }
    if (!ok || out > limit) return bad(i, "a whole number from 0 to " + std::to_string(limit));
    return {};
  }

 private:
  std::string_view address_;
  std::span<const std::string_view> fields_;
  const char* const* names_;
};

constexpr const char* kRmcNames[kMaxFields] = {"address",
                                               "UTC time",
                                               "status",
                                               "latitude",
                                               "N/S",
                                               "longitude",
                                               "E/W",
                                               "speed (knots)",
                                               "course (deg)",
                                               "date",
                                               "magnetic variation",
                                               "variation E/W",
                                               "mode",
                                               "navigational status",
                                               "",
                                               "",
                                               "",
                                               "",
                                               "",
                                               "",
                                               "",
                                               "",
                                               "",
                                               ""};
constexpr const char* kGgaNames[kMaxFields] = {"address",
                                               "UTC time",
                                               "latitude",
                                               "N/S",
                                               "longitude",
                                               "E/W",
                                               "quality",
                                               "satellites",
                                               "HDOP",
                                               "altitude",
                                               "altitude unit",
                                               "geoid separation",
                                               "separation unit",
                                               "DGPS age",
                                               "DGPS station",
                                               "",
                                               "",
                                               "",
                                               "",
                                               "",
                                               "",
                                               "",
                                               "",
                                               ""};

Status parse_rmc(const Sentence& s, std::size_t count, NmeaFix& fix) {
  if (count < 10) {
    return fail(ErrorCode::kParse, "NMEA $" + std::string(s.address()) + ": " +
                                       std::to_string(count - 1) +
                                       " fields, expected at least 9 (through the date)");
  }
  if (auto st = s.time(1, fix); !st) return st;
  const std::string_view status = s[2];
  if (status != "A" && status != "V") return s.bad(2, "A (valid) or V (warning)");
  fix.status = status[0];
  if (auto st = s.angle(3, 2, 90.0, 'N', 'S', fix.latitude_deg, fix.has_position); !st) return st;
  bool lon = false;
  if (auto st = s.angle(5, 3, 180.0, 'E', 'W', fix.longitude_deg, lon); !st) return st;
  if (fix.has_position != lon) {
    return s.bad(fix.has_position ? 5 : 3, "a latitude and a longitude, or neither");
  }
  if (auto st = s.number(7, 10'000.0, fix.speed_knots, fix.has_speed); !st) return st;
  fix.speed_mps = fix.speed_knots * kKnotToMps;
  if (auto st = s.number(8, 360.0, fix.course_deg, fix.has_course); !st) return st;
  const std::string_view date = s[9];
  if (!date.empty()) {
    bool ok = date.size() == 6;
    for (std::size_t k = 0; ok && k < 6; ++k) ok = is_digit(date[k]);
    if (ok) {
      fix.day = digit(date[0]) * 10 + digit(date[1]);
      fix.month = digit(date[2]) * 10 + digit(date[3]);
      const unsigned yy = digit(date[4]) * 10 + digit(date[5]);
      fix.year = yy < 80 ? 2000 + yy : 1900 + yy;
      ok = fix.month >= 1 && fix.month <= 12 && fix.day >= 1;
      if (ok) {
        const std::int64_t first = wire::days_from_civil(fix.year, fix.month, 1);
        const std::int64_t next = fix.month == 12
                                      ? wire::days_from_civil(fix.year + 1, 1, 1)
                                      : wire::days_from_civil(fix.year, fix.month + 1, 1);
        ok = fix.day <= next - first;
      }
    }
    if (!ok) return s.bad(9, "ddmmyy (a day of the month, month 1..12)");
    fix.has_date = true;
  }
  if (count > 12) {
    const std::string_view mode = s[12];
    if (mode.size() > 1) return s.bad(12, "one letter (A, D, E, F, M, N, P, R, S) or nothing");
    fix.mode = mode.empty() ? '\0' : mode[0];
  }
  fix.fix_valid = fix.status == 'A' && fix.mode != 'N';
  if (fix.fix_valid && !fix.has_position) return s.bad(3, "a position with status A");
  return {};
}

Status parse_gga(const Sentence& s, std::size_t count, NmeaFix& fix) {
  if (count < 10) {
    return fail(ErrorCode::kParse, "NMEA $" + std::string(s.address()) + ": " +
                                       std::to_string(count - 1) +
                                       " fields, expected at least 9 (through the altitude)");
  }
  if (auto st = s.time(1, fix); !st) return st;
  if (auto st = s.angle(2, 2, 90.0, 'N', 'S', fix.latitude_deg, fix.has_position); !st) return st;
  bool lon = false;
  if (auto st = s.angle(4, 3, 180.0, 'E', 'W', fix.longitude_deg, lon); !st) return st;
  if (fix.has_position != lon) {
    return s.bad(fix.has_position ? 4 : 2, "a latitude and a longitude, or neither");
  }
  if (auto st = s.whole(6, 8, fix.quality); !st) return st;
  if (auto st = s.whole(7, 99, fix.satellites); !st) return st;
  const std::string_view alt = s[9];
  if (!alt.empty()) {
    const bool negative = alt[0] == '-';
    std::size_t int_digits = 0;
    if (!decimal(alt.substr(negative ? 1 : 0), fix.altitude_m, int_digits) ||
        fix.altitude_m > 100'000.0) {
      return s.bad(9, "a decimal number of metres (at most 100000 in magnitude)");
    }
    if (negative) fix.altitude_m = -fix.altitude_m;
    fix.has_altitude = true;
  }
  fix.fix_valid = fix.quality > 0;
  if (fix.fix_valid && !fix.has_position) return s.bad(2, "a position with quality above 0");
  return {};
}

}  // namespace

const char* pps_status_name(PpsStatus s) noexcept {
  switch (s) {
    case PpsStatus::kAbsent:
      return "absent";
    case PpsStatus::kSynchronizing:
      return "synchronizing";
    case PpsStatus::kLocked:
      return "locked";
    case PpsStatus::kError:
      return "error";
  }
  return "?";
}

StampNs NmeaFix::utc_ns() const noexcept {
  if (!has_utc()) return 0;
  const std::int64_t days = wire::days_from_civil(year, month, day);
  const double seconds = static_cast<double>(days) * 86400.0 + hour * 3600.0 + minute * 60.0;
  return static_cast<StampNs>(seconds) * 1'000'000'000 +
         static_cast<StampNs>(std::llround(second * 1e9));
}

Result<NmeaFix> parse_nmea_sentence(std::string_view text) {
  if (text.empty() || text[0] != '$') {
    return fail(ErrorCode::kParse,
                "NMEA sentence: expected '$' first, found " +
                    (text.empty() ? std::string("nothing") : quoted(text.substr(0, 1))));
  }
  const std::size_t star = text.find('*');
  if (star == std::string_view::npos || star + 3 != text.size()) {
    return fail(ErrorCode::kParse,
                "NMEA sentence: expected '*' and two hex digits of checksum at the end, found " +
                    quoted(text.substr(text.size() > 8 ? text.size() - 8 : 0)));
  }
  const int hi = hex_value(text[star + 1]);
  const int lo = hex_value(text[star + 2]);
  if (hi < 0 || lo < 0) {
    return fail(ErrorCode::kParse,
                "NMEA checksum " + quoted(text.substr(star + 1)) + ": expected two hex digits");
  }
  unsigned sum = 0;
  for (std::size_t i = 1; i < star; ++i) {
    const char c = text[i];
    if (c < 0x20 || c > 0x7E || c == '$') {
      return fail(ErrorCode::kParse, "NMEA sentence: character " + std::to_string(i) + " (" +
                                         wire::hex(static_cast<unsigned char>(c), 2) +
                                         "): expected printable ASCII other than '$' and '*'");
    }
    sum ^= static_cast<unsigned char>(c);
  }
  const auto stated = static_cast<unsigned>(hi * 16 + lo);
  if (stated != sum) {
    return fail(ErrorCode::kParse, "NMEA checksum: sentence says " + wire::hex(stated, 2) +
                                       ", expected " + wire::hex(sum, 2) +
                                       " (XOR of the characters between '$' and '*')");
  }
  std::array<std::string_view, kMaxFields> fields{};
  std::size_t count = 0;
  const std::string_view body = text.substr(1, star - 1);
  for (std::size_t at = 0;;) {
    const std::size_t comma = body.find(',', at);
    if (count == kMaxFields) {
      return fail(ErrorCode::kParse,
                  "NMEA sentence: more than " + std::to_string(kMaxFields - 1) + " fields");
    }
    fields[count++] =
        body.substr(at, comma == std::string_view::npos ? body.size() - at : comma - at);
    if (comma == std::string_view::npos) break;
    at = comma + 1;
  }
  const std::string_view address = fields[0];
  NmeaFix fix;
  const bool talker_ok =
      address.size() == 5 && (address.substr(0, 2) == "GP" || address.substr(0, 2) == "GN");
  const std::string_view type = address.size() == 5 ? address.substr(2) : std::string_view{};
  if (!talker_ok || (type != "RMC" && type != "GGA")) {
    return fail(ErrorCode::kUnsupported,
                "NMEA sentence $" + std::string(address) +
                    ": expected $GPRMC or $GPGGA (talker GP or GN; the position packet echoes "
                    "RMC, newer firmware GGA)");
  }
  fix.talker = {address[0], address[1]};
  const std::span<const std::string_view> used(fields.data(), count);
  if (type == "RMC") {
    fix.sentence = NmeaSentence::kRmc;
    if (auto st = parse_rmc(Sentence(address, used, kRmcNames), count, fix); !st) {
      return std::move(st).error();
    }
  } else {
    fix.sentence = NmeaSentence::kGga;
    if (auto st = parse_gga(Sentence(address, used, kGgaNames), count, fix); !st) {
      return std::move(st).error();
    }
  }
  return fix;
}

Result<Vlp16Position> parse_vlp16_position(std::span<const std::byte> b) {
  const auto bad = [](const std::string& what) {
    return fail(ErrorCode::kParse, "position packet: " + what);
  };
  if (b.size() != kVlp16PositionBytes) {
    return bad("size " + std::to_string(b.size()) +
               " bytes, expected 512 (VLP-16 position packet payload)");
  }
  Vlp16Position p;
  p.timestamp_us = wire::le32(b, kVlp16PositionTimestampOffset);
  if (p.timestamp_us >= 3'600'000'000u) {
    return bad("timestamp " + std::to_string(p.timestamp_us) +
               " us, expected below 3600000000 (past the hour)");
  }
  const std::uint8_t pps = wire::u8(b, kVlp16PositionPpsOffset);
  if (pps > 3) {
    return bad("PPS status " + std::to_string(pps) +
               ", expected 0 (absent), 1 (synchronizing), 2 (locked) or 3 (error)");
  }
  p.pps = static_cast<PpsStatus>(pps);
  // The sentence: up to the first null byte; CR LF after it; nothing but null bytes after that.
  std::size_t end = kVlp16PositionNmeaOffset;
  while (end < b.size() && wire::u8(b, end) != 0) ++end;
  for (std::size_t i = end; i < b.size(); ++i) {
    if (wire::u8(b, i) != 0) {
      return bad("byte " + std::to_string(i) + " is " + wire::hex(wire::u8(b, i), 2) +
                 " after the end of the NMEA sentence at byte " + std::to_string(end) +
                 ", expected null padding");
    }
  }
  std::size_t length = end - kVlp16PositionNmeaOffset;
  if (length == 0) return p;  // no GPS attached
  const auto at = [&](std::size_t i) {
    return static_cast<char>(wire::u8(b, kVlp16PositionNmeaOffset + i));
  };
  if (length >= 2 && at(length - 2) == '\r' && at(length - 1) == '\n') length -= 2;
  for (std::size_t i = 0; i < length; ++i) p.sentence_text[i] = at(i);
  p.sentence_length = length;
  auto fix = parse_nmea_sentence(p.sentence());
  if (!fix) {
    Error e = std::move(fix).error();
    e.message = "position packet: " + e.message;
    return e;
  }
  p.nmea = *fix;
  return p;
}

}  // namespace sylva::lidar
