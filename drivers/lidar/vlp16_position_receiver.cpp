// VLP-16 position packets on their own port: see vlp16_position_receiver.hpp.
#include "drivers/lidar/vlp16_position_receiver.hpp"

#include <algorithm>

namespace sylva::lidar {

Result<std::unique_ptr<Vlp16PositionReceiver>> Vlp16PositionReceiver::open(
    net::UdpReceiverOptions socket) {
  // Room beyond the payload so an oversized datagram is seen as one; few datagrams a batch.
  socket.max_datagram_bytes =
      std::max<std::uint32_t>(socket.max_datagram_bytes, kVlp16PositionBytes + 64);
  socket.batch_datagrams = std::min<std::uint32_t>(socket.batch_datagrams, 16);
  socket.receive_buffer_bytes = std::min<std::int32_t>(socket.receive_buffer_bytes, 1 << 20);
  auto receiver = net::UdpReceiver::open(socket);
  if (!receiver) return std::move(receiver).error();
  return std::unique_ptr<Vlp16PositionReceiver>(new Vlp16PositionReceiver(std::move(*receiver)));
}

std::size_t Vlp16PositionReceiver::poll(int max_batches) {
  std::size_t taken = 0;
  for (int k = 0; k < max_batches; ++k) {
    auto batch = receiver_.receive(0);
    if (!batch) {
      ++counters_.receive_errors;
      break;
    }
    for (const net::Datagram& d : *batch) handle(d.bytes, d.truncated, d.receive_stamp_ns);
    taken += batch->size();
    if (batch->empty()) break;
  }
  counters_.kernel_drops = receiver_.kernel_drops();
  return taken;
}

void Vlp16PositionReceiver::handle(std::span<const std::byte> bytes, bool truncated,
                                   StampNs receive_stamp_ns) {
  ++counters_.datagrams;
  if (truncated) {
    ++counters_.bad;
    last_drop_reason_ = "position packet: longer than " + std::to_string(bytes.size()) +
                        " bytes, expected 512 (truncated by the socket)";
    return;
  }
  auto p = parse_vlp16_position(bytes);
  if (!p) {
    ++counters_.bad;
    last_drop_reason_ = p.error().message;
    return;
  }
  ++counters_.packets;
  const bool has_sentence = p->nmea.sentence != NmeaSentence::kNone;
  if (has_sentence) ++counters_.with_sentence;
  if (p->nmea.fix_valid) ++counters_.valid_fixes;
  counters_.last_pps = p->pps;
  counters_.last_fix_valid = p->nmea.fix_valid;
  last_ = *p;
  last_stamp_ns_ = receive_stamp_ns;
}

}  // namespace sylva::lidar
