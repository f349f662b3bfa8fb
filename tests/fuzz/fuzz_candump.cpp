// Fuzz harness: candump -l lines (each line of the input), and the whole input as a replay log.
#include <string_view>

#include "drivers/can/candump.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sylva::can;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::size_t line = 0;
  for (std::size_t at = 0; at <= size;) {
    auto end = text.find('\n', at);
    if (end == std::string_view::npos) end = size;
    if (auto r = parse_candump_line(text.substr(at, end - at), ++line)) {
      (void)format_candump_line(r->frame, r->interface);
    }
    at = end + 1;
  }
  sylva::hal::ManualClock clock;
  auto bus = CandumpReplayBus::from_text(text, "fuzz.log", clock, 1.0);
  if (bus) {
    std::array<sylva::hal::CanFrame, 16> out{};
    for (int i = 0; i < 64 && !bus->finished(); ++i) (void)bus->receive(out, 1000);
  }
  return 0;
}
