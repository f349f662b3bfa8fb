// drivers/io/crc32: the one CRC-32 of recordings, the tree store and pose datagrams, against the
// standard check value and a bit-by-bit reference, whole and continued across any split.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "drivers/io/crc32.hpp"
#include "drivers/mcap/mcap_format.hpp"

namespace sylva::io {
namespace {

// CRC-32/ISO-HDLC bit by bit, no table.
std::uint32_t bitwise_crc(std::span<const std::byte> bytes) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (const std::byte b : bytes) {
    crc ^= static_cast<std::uint32_t>(b);
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

std::vector<std::byte> random_bytes(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<std::byte> out(n);
  for (std::byte& b : out) b = static_cast<std::byte>(rng() & 0xFFu);
  return out;
}

TEST(Crc32, GivesTheStandardCheckValueAndZeroForNothing) {
  const char text[] = "123456789";
  EXPECT_EQ(crc32(std::as_bytes(std::span(text, 9))), 0xCBF43926u);
  EXPECT_EQ(crc32(std::span<const std::byte>{}), 0u);
  EXPECT_EQ(crc32(std::span<const std::byte>{}, 0x12345678u), 0x12345678u);
}

TEST(Crc32, MatchesTheBitwiseReferenceAtEveryLengthAndAlignment) {
  const std::vector<std::byte> bytes = random_bytes(4096 + 64, 7);
  for (std::size_t offset = 0; offset < 16; ++offset) {
    for (std::size_t n : {std::size_t{1}, std::size_t{3}, std::size_t{15}, std::size_t{16},
                          std::size_t{17}, std::size_t{63}, std::size_t{64}, std::size_t{255},
                          std::size_t{1000}, std::size_t{4096}}) {
      const std::span<const std::byte> piece(bytes.data() + offset, n);
      EXPECT_EQ(crc32(piece), bitwise_crc(piece)) << "offset " << offset << ", length " << n;
    }
  }
}

TEST(Crc32, ContinuesAcrossAnySplitAsTheMcapRunningStateDoes) {
  const std::vector<std::byte> bytes = random_bytes(10'000, 11);
  const std::span<const std::byte> all(bytes);
  const std::uint32_t whole = bitwise_crc(all);
  for (std::size_t cut : {std::size_t{0}, std::size_t{1}, std::size_t{777}, std::size_t{9'999},
                          std::size_t{10'000}}) {
    EXPECT_EQ(crc32(all.subspan(cut), crc32(all.first(cut))), whole) << "cut at " << cut;
    std::uint32_t state = mcap::kCrcInit;
    state = mcap::crc32_update(state, all.first(cut));
    state = mcap::crc32_update(state, all.subspan(cut));
    EXPECT_EQ(mcap::crc32_final(state), whole) << "cut at " << cut;
  }
}

}  // namespace
}  // namespace sylva::io
