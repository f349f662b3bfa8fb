// Test-side encoder of the VLP-16 position packet, written from the manual's layout and
// independent of the parser (drivers/lidar/vlp16_position.cpp): used by the parser and loopback
// tests and by the fuzz seed generator.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace sylva::test {

// NMEA checksum: XOR of the characters between '$' and '*', as two upper-case hex digits.
inline std::string with_checksum(const std::string& body) {
  unsigned x = 0;
  for (const char c : body) x ^= static_cast<unsigned char>(c);
  char hex[3];
  std::snprintf(hex, sizeof hex, "%02X", x);
  return "$" + body + "*" + hex;
}

// A 512-byte payload: 198 null bytes, the timestamp (u32 LE, µs past the hour), the PPS status,
// 3 null bytes, then `nmea` (as given: the caller adds CR LF) and null padding.
inline std::vector<std::byte> position_packet(std::uint32_t timestamp_us, std::uint8_t pps,
                                              const std::string& nmea) {
  std::vector<std::byte> b(512, std::byte{0});
  for (int i = 0; i < 4; ++i) {
    b[198 + static_cast<std::size_t>(i)] = static_cast<std::byte>((timestamp_us >> (8 * i)) & 0xFF);
  }
  b[202] = static_cast<std::byte>(pps);
  for (std::size_t i = 0; i < nmea.size() && 206 + i < b.size(); ++i) {
    b[206 + i] = static_cast<std::byte>(nmea[i]);
  }
  return b;
}

}  // namespace sylva::test
