// MCAP format constants shared by the writer and the reader: magic, opcodes, CRC-32, and
// little-endian field helpers.
//
// Everything here follows the MCAP specification (mcap.dev/spec, major version 0): records are
// <opcode u8><content length u64 LE><content>; strings and Bytes/Array/Map fields carry uint32 (or
// uint64 for chunk records and attachment data) byte-length prefixes. The CRC is the zlib /
// ISO-HDLC CRC-32 (drivers/io/crc32.hpp). A stored CRC of 0 means "not computed" in every MCAP
// field.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <map>
#include <span>
#include <string>
#include <string_view>

#include "drivers/io/crc32.hpp"

namespace sylva::mcap {

/// The 8 bytes at both ends of every MCAP file: 0x89 "MCAP" '0' '\r' '\n'.
inline constexpr std::array<std::byte, 8> kMagic = {std::byte{0x89}, std::byte{'M'}, std::byte{'C'},
                                                    std::byte{'A'},  std::byte{'P'}, std::byte{'0'},
                                                    std::byte{'\r'}, std::byte{'\n'}};

/// Opcode byte plus the uint64 content length in front of every record.
inline constexpr std::size_t kRecordPrefixBytes = 9;
/// Footer content: summary_start u64, summary_offset_start u64, summary_crc u32.
inline constexpr std::size_t kFooterContentBytes = 20;
/// Message content before its data: channel_id u16, sequence u32, log_time u64, publish_time u64.
inline constexpr std::size_t kMessageHeaderBytes = 22;

/// Record opcodes of the specification.
enum class Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// A `Map<string, string>` field (channel metadata, Metadata records); sorted, keys unique.
using KeyValues = std::map<std::string, std::string>;

/// The record's name in the specification, for messages ("Channel", "Data End", "opcode 0x42").
std::string_view opcode_name(std::uint8_t opcode) noexcept;

/// A running CRC-32 (drivers/io/crc32.hpp): start with kCrcInit, feed bytes with crc32_update,
/// finish with crc32_final. The state is the register before the final xor.
inline constexpr std::uint32_t kCrcInit = 0xFFFFFFFFu;
inline std::uint32_t crc32_update(std::uint32_t state, std::span<const std::byte> bytes) noexcept {
  return ~io::crc32(bytes, ~state);
}
inline constexpr std::uint32_t crc32_final(std::uint32_t state) noexcept {
  return state ^ 0xFFFFFFFFu;
}
/// The CRC-32 of `bytes` in one call (crc32("123456789") == 0xCBF43926).
inline std::uint32_t crc32(std::span<const std::byte> bytes) noexcept { return io::crc32(bytes); }

/// Little-endian loads from a buffer the caller has bounds-checked.
inline std::uint16_t load_u16(const std::byte* p) noexcept {
  return static_cast<std::uint16_t>(static_cast<unsigned>(p[0]) |
                                    (static_cast<unsigned>(p[1]) << 8));
}
inline std::uint32_t load_u32(const std::byte* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<std::uint32_t>(p[i]);
  return v;
}
inline std::uint64_t load_u64(const std::byte* p) noexcept {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<std::uint64_t>(p[i]);
  return v;
}
/// Little-endian stores into a buffer with room for the value.
inline void store_u16(std::byte* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::byte>(v & 0xFFu);
  p[1] = static_cast<std::byte>(v >> 8);
}
inline void store_u32(std::byte* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::byte>((v >> (8 * i)) & 0xFFu);
}
inline void store_u64(std::byte* p, std::uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::byte>((v >> (8 * i)) & 0xFFu);
}

/// The bytes of a string, for the span-based APIs.
inline std::span<const std::byte> as_bytes(std::string_view text) noexcept {
  return {reinterpret_cast<const std::byte*>(text.data()), text.size()};
}

}  // namespace sylva::mcap
