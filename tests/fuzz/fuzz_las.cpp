// Fuzz harness: LAS point clouds parsed from bytes.
#include "drivers/io/las.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)sylva::io::parse_las(sylva::fuzz::bytes(data, size), "fuzz.las");
  return 0;
}
