// Fuzz harness: Velodyne VLP-16 packets through the driver's checks, parser, decoder, assembler.
#include "drivers/lidar/lidar_udp.hpp"
#include "drivers/lidar/revolution_assembler.hpp"
#include "drivers/lidar/vlp16_packet.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sylva::lidar;
  static const SensorModel model = vlp16_model();
  // Fresh state per input, so every crash reproduces from its input alone.
  LidarPacketDecoder decoder(model, DecodeOptions{});
  RevolutionAssembler assembler(4096);  // small: allocated per input
  const auto b = sylva::fuzz::bytes(data, size);
  if (auto p = parse_vlp16(b)) {
    PacketPoints points;
    DecodeOptions nebula;
    nebula.nebula_vlp16_azimuth = true;
    nebula.nebula_vlp16_timing = true;
    const sylva::StampNs stamp = vlp16_packet_stamp_ns(*p, 1'700'000'000'000'000'000);
    (void)decode_vlp16(*p, stamp, model, DecodeOptions{}, points);
    (void)decode_vlp16(*p, stamp, model, nebula, points);
  }
  for (std::size_t at = 0; at < size; at += kVlp16PacketBytes) {
    const auto chunk = b.subspan(at, std::min(kVlp16PacketBytes, size - at));
    if (const PacketPoints* points = decoder.decode(chunk, false, 1'700'000'000'000'000'000)) {
      assembler.add(*points, [](const Scan&) {});
    }
  }
  return 0;
}
