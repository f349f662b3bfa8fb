// Fuzz harness: the pose protocol parser and the fragment assembler, the input as one datagram and
// as a stream of length-prefixed datagrams (u16 little-endian length before each).
#include "drivers/pose/pose_protocol.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sylva::pose;
  PoseGraphAssembler assembler(2000);  // fresh per input: crashes reproduce alone
  const auto b = sylva::fuzz::bytes(data, size);
  if (auto m = parse(b); m && m->type == MessageType::kGraphFragment) {
    (void)assembler.would_complete(m->fragment);
    (void)assembler.add(m->fragment);
  }
  for (std::size_t at = 0; at + 2 <= size;) {
    const std::size_t n = data[at] | (static_cast<std::size_t>(data[at + 1]) << 8);
    at += 2;
    const std::size_t take = std::min(n, size - at);
    if (auto m = parse(b.subspan(at, take)); m && m->type == MessageType::kGraphFragment) {
      if (assembler.add(m->fragment)) (void)assembler.keyframes();
    }
    at += take;
  }
  return 0;
}
