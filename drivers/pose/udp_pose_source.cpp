// The live pose source: see udp_pose_source.hpp.
#include "drivers/pose/udp_pose_source.hpp"

#include <algorithm>

namespace sylva::pose {

Result<std::unique_ptr<UdpPoseSource>> UdpPoseSource::open(const PoseReceiverOptions& options) {
  net::UdpReceiverOptions socket;
  socket.bind_address = options.bind_address;
  socket.port = options.port;
  socket.receive_buffer_bytes = options.receive_buffer_bytes;
  socket.batch_datagrams = 32;
  socket.max_datagram_bytes = static_cast<std::uint32_t>(kMaxDatagramBytes + 64);
  auto opened = options.unix_path.empty() ? net::UdpReceiver::open(socket)
                                          : net::UdpReceiver::open_unix(options.unix_path, socket);
  if (!opened) return std::move(opened).error();
  auto source =
      std::unique_ptr<UdpPoseSource>(new UdpPoseSource(std::move(*opened), options.max_keyframes));
  source->last_drop_reason_.reserve(256);
  return source;
}

const Message* UdpPoseSource::accept(const net::Datagram& d) {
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
  if (message_.type == MessageType::kOdometry)
    ++counters_.odometry;
  else
    ++counters_.fragments;
  return &message_;
}

void UdpPoseSource::sync() {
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

Result<hal::PoseBatch> UdpPoseSource::receive(std::span<StampedPose> odometry,
                                              hal::PoseGraphUpdate& graph, StampNs timeout_ns) {
  hal::PoseBatch batch;
  bool waited = false;
  for (;;) {
    if (pending_next_ >= pending_.size()) {
      if (waited) break;
      const bool have = batch.odometry_count > 0;
      const int timeout_ms =
          have ? 0
               : static_cast<int>(std::min<StampNs>((timeout_ns + 999'999) / 1'000'000, 60'000));
      auto got = socket_.receive(timeout_ms);
      waited = true;
      if (!got) return std::move(got).error();
      pending_ = *got;
      pending_next_ = 0;
      if (pending_.empty()) break;
    }
    const net::Datagram& d = pending_[pending_next_];
    // Peek without consuming when the datagram must wait for the next batch.
    auto peek = parse(d.bytes);
    if (peek && !d.truncated) {
      if (peek->type == MessageType::kOdometry && batch.odometry_count >= odometry.size()) break;
      if (peek->type == MessageType::kGraphFragment && batch.odometry_count > 0 &&
          assembler_.would_complete(peek->fragment)) {
        break;  // the update follows odometry: it opens the next batch
      }
    }
    ++pending_next_;
    const Message* m = accept(d);
    if (m == nullptr) continue;
    if (m->type == MessageType::kOdometry) {
      odometry[batch.odometry_count++] = m->odometry;
      continue;
    }
    if (!assembler_.add(m->fragment)) continue;
    const auto keyframes = assembler_.keyframes();
    const std::size_t n = std::min(keyframes.size(), graph.keyframes.size());
    std::copy_n(keyframes.begin(), n, graph.keyframes.begin());
    graph.graph_version = assembler_.graph_version();
    graph.log_time_ns = d.receive_stamp_ns;
    graph.keyframe_count = n;
    graph.truncated_keyframes = keyframes.size() - n;
    if (n < keyframes.size()) ++truncated_updates_;
    batch.has_graph = true;
    break;
  }
  sync();
  return batch;
}

hal::PoseSourceCounters UdpPoseSource::pose_counters() const noexcept {
  hal::PoseSourceCounters c;
  c.odometry = counters_.odometry;
  c.graph_updates = counters_.graphs;
  c.bad_messages = counters_.bad + counters_.unsupported + counters_.truncated;
  c.truncated_updates = truncated_updates_;
  return c;
}

}  // namespace sylva::pose
