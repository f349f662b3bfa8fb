// Fuzz harness: PCD point clouds parsed from bytes.
#include "drivers/io/pcd.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)sylva::io::parse_pcd(sylva::fuzz::bytes(data, size), "fuzz.pcd");
  return 0;
}
