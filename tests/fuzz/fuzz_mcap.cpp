// Fuzz harness: a sylva recording (MCAP) read from bytes, in log-time and in file order.
#include "drivers/mcap/recording.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sylva::recording;
  const auto b = sylva::fuzz::bytes(data, size);
  for (const ReadOrder order : {ReadOrder::kLogTime, ReadOrder::kFile}) {
    RecordingReader reader;
    if (!reader.open_bytes(b, "fuzz.mcap", {}, order)) continue;
    (void)reader.sensor_calibration();
    (void)reader.scenario();
    for (int i = 0; i < 100'000; ++i) {
      auto next = reader.next();
      if (!next || !next->has_value()) break;
    }
  }
  return 0;
}
