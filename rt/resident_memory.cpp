// resident_bytes (see resident_memory.hpp).
#include "rt/resident_memory.hpp"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstddef>

namespace sylva::rt {

std::uint64_t resident_bytes(const void* data, std::uint64_t bytes) noexcept {
  if (data == nullptr || bytes == 0) return 0;
  const long page_size = sysconf(_SC_PAGESIZE);
  if (page_size <= 0) return 0;
  const auto page = static_cast<std::uintptr_t>(page_size);
  const auto begin = reinterpret_cast<std::uintptr_t>(data) / page * page;
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes + page - 1) / page * page;
  std::array<unsigned char, 4096> pages{};  // one mincore call per 4096 pages (16 MB)
  std::uint64_t resident = 0;
  for (std::uintptr_t at = begin; at < end;) {
    const std::uintptr_t n = std::min<std::uintptr_t>((end - at) / page, pages.size());
    // NOLINTNEXTLINE(performance-no-int-to-ptr): the kernel takes the page address
    if (mincore(reinterpret_cast<void*>(at), n * page, pages.data()) != 0) return end - begin;
    for (std::uintptr_t i = 0; i < n; ++i) resident += (pages[i] & 1u) != 0 ? page : 0;
    at += n * page;
  }
  return resident;
}

}  // namespace sylva::rt
