// Fuzz harness: Hesai XT32 packets through the driver's checks, parser, decoder and assembler.
#include "drivers/lidar/lidar_udp.hpp"
#include "drivers/lidar/revolution_assembler.hpp"
#include "drivers/lidar/xt32_packet.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sylva::lidar;
  static const SensorModel model = xt32_nominal_model();
  // Fresh state per input, so every crash reproduces from its input alone.
  LidarPacketDecoder decoder(model, DecodeOptions{});
  RevolutionAssembler assembler(4096);  // small: allocated per input
  const auto b = sylva::fuzz::bytes(data, size);
  // The input as one packet, and as a stream of 1080-byte packets (sequence accounting).
  if (auto p = parse_xt32(b)) {
    PacketPoints points;
    (void)decode_xt32(*p, model, DecodeOptions{}, points);
    (void)xt32_packet_stamp_ns(*p);
  }
  for (std::size_t at = 0; at < size; at += kXt32PacketBytes) {
    const auto chunk = b.subspan(at, std::min(kXt32PacketBytes, size - at));
    if (const PacketPoints* points = decoder.decode(chunk, false, 0)) {
      assembler.add(*points, [](const Scan&) {});
    }
  }
  return 0;
}
