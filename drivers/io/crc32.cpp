#include "drivers/io/crc32.hpp"

#include <libdeflate.h>

namespace sylva::io {

std::uint32_t crc32(std::span<const std::byte> bytes, std::uint32_t crc) noexcept {
  // libdeflate, like zlib, answers a null buffer with the initial value 0, whatever `crc` was;
  // an empty span's data() may be null.
  if (bytes.empty()) return crc;
  return libdeflate_crc32(crc, bytes.data(), bytes.size());
}

}  // namespace sylva::io
