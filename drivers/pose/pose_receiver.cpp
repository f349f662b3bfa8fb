// The pose-protocol receiver: see pose_receiver.hpp.
#include "drivers/pose/pose_receiver.hpp"

namespace sylva::pose {

Result<PoseReceiver> PoseReceiver::open(const PoseReceiverOptions& options) {
  net::UdpReceiverOptions socket;
  socket.bind_address = options.bind_address;
  socket.port = options.port;
  socket.receive_buffer_bytes = options.receive_buffer_bytes;
  socket.batch_datagrams = 32;
  // Room beyond the largest valid datagram, so an oversized one is seen as bad, not cut.
  socket.max_datagram_bytes = static_cast<std::uint32_t>(kMaxDatagramBytes + 64);
  auto opened = options.unix_path.empty() ? net::UdpReceiver::open(socket)
                                          : net::UdpReceiver::open_unix(options.unix_path, socket);
  if (!opened) return std::move(opened).error();
  PoseReceiver r(std::move(*opened), options.max_keyframes);
  r.last_drop_reason_.reserve(256);
  return r;
}

const Message* PoseReceiver::accept(const net::Datagram& d) {
  ++counters_.datagrams;
  if (d.truncated) {
    ++counters_.truncated;
    last_drop_reason_ =
        "pose datagram: " + std::to_string(d.wire_bytes) + " bytes: larger than any pose datagram";
    return nullptr;
  }
  auto parsed = parse(d.bytes);
  if (!parsed) {
    if (parsed.error().code == ErrorCode::kUnsupported)
      ++counters_.unsupported;
    else
      ++counters_.bad;
    last_drop_reason_ = parsed.error().describe();
    return nullptr;
  }
  const lidar::SequenceVerdict v = sequence_.observe(unwrapper_.unwrap(parsed->sequence));
  if (v == lidar::SequenceVerdict::kDuplicate || v == lidar::SequenceVerdict::kStale)
    return nullptr;
  message_ = *parsed;
  if (message_.type == MessageType::kOdometry) {
    ++counters_.odometry;
  } else {
    ++counters_.fragments;
  }
  return &message_;
}

void PoseReceiver::sync() {
  const lidar::SequenceCounters& s = sequence_.counters();
  counters_.lost = s.lost;
  counters_.reordered = s.reordered;
  counters_.duplicates = s.duplicates;
  const AssemblerCounters& a = assembler_.counters();
  counters_.graphs = a.graphs;
  counters_.abandoned_graphs = a.abandoned;
  counters_.stale_fragments = a.stale_fragments + a.duplicate_fragments + a.inconsistent;
  counters_.too_large_graphs = a.too_large;
}

}  // namespace sylva::pose
