// Fuzz harness: PLY point clouds parsed from bytes.
#include "drivers/io/ply.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)sylva::io::parse_ply(sylva::fuzz::bytes(data, size), "fuzz.ply");
  return 0;
}
