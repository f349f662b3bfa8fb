// Velodyne VLP-16 position packets (the "GPS" or telemetry packet, UDP port 8308 by default): the
// pure parser, the NMEA sentence included.
//
// Layout of the 512-byte UDP payload (VLP-16 user manual, "Position Packet Structure"; the manual
// gives the offsets from the start of the Ethernet frame, 42 bytes of headers earlier):
//      0 198 bytes unused (null bytes; newer firmware of other models puts telemetry here: ignored)
//    198 timestamp u32 little endian: microseconds past the hour when the packet was assembled
//    202 PPS status u8: 0 no PPS detected, 1 synchronizing to PPS, 2 PPS locked, 3 error
//    203 3 bytes unused
//    206 the last NMEA sentence received from the GPS ($GPRMC; newer firmware also $GPGGA) as
//        ASCII, terminated with CR LF and padded with null bytes to the end of the payload. All
//        zero when no GPS is attached.
// Talkers GP and GN are accepted (a multi-constellation receiver sends $GNRMC).
//
// No allocation but for an error's message.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "core/base/result.hpp"
#include "core/base/types.hpp"

namespace sylva::lidar {

inline constexpr std::size_t kVlp16PositionBytes = 512;
inline constexpr std::size_t kVlp16PositionTimestampOffset = 198;
inline constexpr std::size_t kVlp16PositionPpsOffset = 202;
inline constexpr std::size_t kVlp16PositionNmeaOffset = 206;
inline constexpr std::size_t kVlp16PositionNmeaBytes =
    kVlp16PositionBytes - kVlp16PositionNmeaOffset;
inline constexpr std::uint16_t kVlp16PositionPort = 8308;

enum class PpsStatus : std::uint8_t { kAbsent = 0, kSynchronizing = 1, kLocked = 2, kError = 3 };

/// "absent", "synchronizing", "locked", "error".
const char* pps_status_name(PpsStatus s) noexcept;

enum class NmeaSentence : std::uint8_t {
  kNone,  ///< no sentence in the packet (no GPS attached)
  kRmc,   ///< recommended minimum: time, date, validity, position, speed, course
  kGga,   ///< fix data: time, position, quality, satellites, altitude
};

/// What the sentence says. Fields that the sentence leaves empty have their has_* flag false.
struct NmeaFix {
  NmeaSentence sentence = NmeaSentence::kNone;
  std::array<char, 2> talker{};  ///< "GP" or "GN"
  bool has_time = false;
  std::uint32_t hour = 0, minute = 0;
  double second = 0.0;    ///< with the fraction the receiver sends
  bool has_date = false;  ///< RMC only
  std::uint32_t year = 0, month = 0,
                day = 0;  ///< year in four digits (two-digit yy: 20yy, 80..99: 19yy)
  /// RMC: status 'A' (and a mode indicator other than 'N' when there is one); GGA: quality > 0.
  bool fix_valid = false;
  char status = 0;  ///< RMC: 'A' or 'V'
  char mode = 0;    ///< RMC (NMEA 2.3): 'A', 'D', 'E', 'N', ...; 0 when absent
  bool has_position = false;
  double latitude_deg = 0.0;   ///< north positive
  double longitude_deg = 0.0;  ///< east positive
  bool has_speed = false;
  double speed_knots = 0.0;
  double speed_mps = 0.0;
  bool has_course = false;
  double course_deg = 0.0;       ///< true course over ground
  std::uint32_t quality = 0;     ///< GGA: 0 invalid, 1 GPS, 2 DGPS, ...
  std::uint32_t satellites = 0;  ///< GGA
  bool has_altitude = false;
  double altitude_m = 0.0;  ///< GGA: above mean sea level

  /// The UTC time of the fix, ns since the Unix epoch, when the sentence has a time and a date.
  [[nodiscard]] bool has_utc() const noexcept { return has_time && has_date; }
  [[nodiscard]] StampNs utc_ns() const noexcept;
};

struct Vlp16Position {
  std::uint32_t timestamp_us = 0;  ///< past the hour
  PpsStatus pps = PpsStatus::kAbsent;
  NmeaFix nmea;
  std::array<char, kVlp16PositionNmeaBytes> sentence_text{};  ///< without CR LF and padding
  std::size_t sentence_length = 0;

  [[nodiscard]] std::string_view sentence() const noexcept {
    return {sentence_text.data(), sentence_length};
  }
};

/// Parses one UDP payload. Errors (kParse, kUnsupported for a sentence of another type) name the
/// field and what was expected.
Result<Vlp16Position> parse_vlp16_position(std::span<const std::byte> bytes);

/// Parses an NMEA sentence without CR LF ("$GPRMC,...*hh"): checksum, RMC or GGA fields.
Result<NmeaFix> parse_nmea_sentence(std::string_view sentence);

}  // namespace sylva::lidar
