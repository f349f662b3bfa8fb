// Resident memory: mincore's view of a buffer, and buffer_bytes() reporting it under a probe.
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include "core/base/buffer_bytes.hpp"
#include "core/base/fixed_vector.hpp"
#include "rt/resident_memory.hpp"
#include "rt/thread_setup.hpp"

namespace sylva::rt {
namespace {

/// A private anonymous mapping: no page is resident until written.
struct Mapping {
  explicit Mapping(std::size_t bytes) : size(bytes) {
    data = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    // Transparent huge pages set to "always" would fault in 2 MB at a time.
    if (data != MAP_FAILED) (void)madvise(data, bytes, MADV_NOHUGEPAGE);
  }
  ~Mapping() {
    if (data != MAP_FAILED) munmap(data, size);
  }
  void* data;
  std::size_t size;
};

TEST(ResidentMemory, CountsThePagesWrittenAndNoOthers) {
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  const std::size_t pages = 8192;  // more than one mincore call's 4096
  Mapping m(pages * page);
  ASSERT_NE(m.data, MAP_FAILED);
  EXPECT_EQ(resident_bytes(m.data, m.size), 0u);
  auto* bytes = static_cast<unsigned char*>(m.data);
  for (std::size_t p = 0; p < pages; p += 3) bytes[p * page] = 1;  // every third page
  const std::size_t written = (pages + 2) / 3;
  EXPECT_EQ(resident_bytes(m.data, m.size), written * page);
  // A sub-range: whole pages spanning it; one byte inside a written page counts that page.
  EXPECT_EQ(resident_bytes(bytes + 3 * page + 5, 1), page);
  EXPECT_EQ(resident_bytes(bytes + 1 * page + 5, 1), 0u);
  EXPECT_EQ(resident_bytes(nullptr, 100), 0u);
  EXPECT_EQ(resident_bytes(m.data, 0), 0u);
}

TEST(ResidentMemory, BufferBytesReportsResidentBytesUnderTheProbeOnly) {
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  // 16 MB: far above the mmap threshold, so the storage is a fresh mapping, written only where
  // the vector is filled (FixedVector::allocate() constructs nothing).
  FixedVector<std::uint64_t> buffer;
  buffer.allocate(2u << 20);
  const std::uint64_t capacity_bytes = buffer_bytes(buffer);
  EXPECT_EQ(capacity_bytes, std::uint64_t{2u << 20} * sizeof(std::uint64_t));
  const std::size_t filled = (1u << 20);  // half of it
  ASSERT_TRUE(buffer.try_resize(filled));
  for (std::size_t i = 0; i < filled; ++i) buffer[i] = i;
  {
    const ScopedStorageProbe probe(&resident_bytes);
    const std::uint64_t resident = buffer_bytes(buffer);
    EXPECT_GE(resident, filled * sizeof(std::uint64_t));
    // Nothing of the untouched half: the allocator's header page may be resident too, and with
    // transparent huge pages set to "always" up to one 2 MB page beyond the written part.
    EXPECT_LE(resident, filled * sizeof(std::uint64_t) + (2u << 20) + 2 * page);
    {
      const ScopedStorageProbe none(nullptr);  // nested: capacity again, then restored
      EXPECT_EQ(buffer_bytes(buffer), capacity_bytes);
    }
    EXPECT_EQ(buffer_bytes(buffer), resident);
    EXPECT_EQ(storage_bytes_at(nullptr, 64), 64u);  // nothing to probe: the size
  }
  EXPECT_EQ(buffer_bytes(buffer), capacity_bytes);
  // std::vector<bool> has no data(): its size, probe or not.
  std::vector<bool> flags(1000);
  const ScopedStorageProbe probe(&resident_bytes);
  EXPECT_EQ(buffer_bytes(flags), flags.capacity() * sizeof(bool));
}

// Under ASan or TSan configure_allocator does nothing and succeeds (their allocator is not
// glibc's).
TEST(ConfigureAllocator, TakesTheConfigsWholeRange) {
  EXPECT_TRUE(configure_allocator(0).ok());          // glibc's default left alone
  EXPECT_TRUE(configure_allocator(32 * 1024).ok());  // memory.malloc_mmap_threshold_kb's limit
  EXPECT_TRUE(configure_allocator(128).ok());
}

}  // namespace
}  // namespace sylva::rt
