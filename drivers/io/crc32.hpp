// CRC-32 (IEEE 802.3 / ISO-HDLC: reflected polynomial 0xEDB88320, initial value and final xor
// 0xFFFFFFFF), the checksum of MCAP records and chunks, of the tree store's blobs and of the pose
// datagrams. The one implementation: libdeflate's (PCLMULQDQ on x86-64, the CRC32 instructions
// on ARMv8), several GB/s where a byte-wise table managed about 0.5, which made the checksum of a
// 2.4 GB recording cost seconds of a replay's CPU.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace sylva::io {

/// The CRC-32 of `bytes`, continuing from `crc` as zlib's crc32() does: crc32(b, crc32(a)) is the
/// CRC of a followed by b, and crc32("123456789") == 0xCBF43926.
std::uint32_t crc32(std::span<const std::byte> bytes, std::uint32_t crc = 0) noexcept;

}  // namespace sylva::io
