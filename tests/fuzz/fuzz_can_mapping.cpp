// Fuzz harness: CAN signal specs (the text up to the first newline) applied to frames built from
// the rest of the input (13 bytes a frame: id u32, flags, dlc, 8 data bytes... one byte spare).
#include <string_view>

#include "drivers/can/can_mapping.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sylva::can;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto newline = text.find('\n');
  const std::string_view spec_text = text.substr(0, newline);
  auto spec = parse_signal_spec(spec_text, "fuzz");
  std::array<SignalSpec, kRobotSignalCount> specs{};
  if (spec) specs.fill(*spec);
  CanMapping mapping(specs);
  RobotStatus status;
  if (newline == std::string_view::npos) return 0;
  for (std::size_t at = newline + 1; at + 14 <= size; at += 14) {
    sylva::hal::CanFrame f;
    f.id = static_cast<std::uint32_t>(data[at]) | (static_cast<std::uint32_t>(data[at + 1]) << 8) |
           (static_cast<std::uint32_t>(data[at + 2]) << 16) |
           (static_cast<std::uint32_t>(data[at + 3] & 0x1F) << 24);
    f.extended = (data[at + 4] & 1) != 0;
    f.remote = (data[at + 4] & 2) != 0;
    f.error = (data[at + 4] & 4) != 0;
    f.dlc = static_cast<std::uint8_t>(data[at + 5] % 9);
    for (std::size_t i = 0; i < 8; ++i) f.data[i] = data[at + 6 + i];
    mapping.apply(f, status);
    double v = 0.0;
    if (spec) (void)extract_signal(*spec, f, v);
  }
  return 0;
}
