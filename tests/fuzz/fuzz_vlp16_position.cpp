// Fuzz harness: the VLP-16 position packet parser. The input as one payload, as a 512-byte payload
// (cut or null-padded, so the fuzzer reaches the NMEA fields without finding the size first), and
// its bytes from 206 on as an NMEA sentence on its own.
#include <algorithm>
#include <array>
#include <cstring>
#include <string_view>

#include "drivers/lidar/vlp16_position.hpp"
#include "tests/fuzz/fuzz_common.hpp"

namespace {

void use(const sylva::Result<sylva::lidar::Vlp16Position>& p) {
  if (!p) return;
  (void)p->sentence().size();
  (void)sylva::lidar::pps_status_name(p->pps);
  if (p->nmea.has_utc()) (void)p->nmea.utc_ns();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sylva::lidar;
  use(parse_vlp16_position(sylva::fuzz::bytes(data, size)));
  std::array<std::uint8_t, kVlp16PositionBytes> packet{};
  std::memcpy(packet.data(), data, std::min(size, packet.size()));
  use(parse_vlp16_position(sylva::fuzz::bytes(packet.data(), packet.size())));
  if (size > kVlp16PositionNmeaOffset) {
    const std::string_view text(reinterpret_cast<const char*>(data) + kVlp16PositionNmeaOffset,
                                size - kVlp16PositionNmeaOffset);
    if (auto fix = parse_nmea_sentence(text); fix && fix->has_utc()) (void)fix->utc_ns();
  }
  return 0;
}
