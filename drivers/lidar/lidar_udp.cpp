// LiDAR packet decoder with drop accounting, and its UDP driver: see lidar_udp.hpp.
#include "drivers/lidar/lidar_udp.hpp"

#include <cmath>

#include "drivers/lidar/vlp16_packet.hpp"
#include "drivers/lidar/xt32_packet.hpp"

namespace sylva::lidar {

const char* to_string(LinkState state) {
  switch (state) {
    case LinkState::kUnknown:
      return "waiting";
    case LinkState::kUp:
      return "up";
    case LinkState::kLost:
      return "lost";
    case LinkState::kEnded:
      return "ended";
  }
  return "?";
}

LidarPacketDecoder::LidarPacketDecoder(const SensorModel& model, const DecodeOptions& options,
                                       std::uint64_t sequence_reset_threshold)
    : model_(model),
      options_(options),
      packet_bytes_(model.model == LidarModel::kHesaiXt32 ? kXt32PacketBytes : kVlp16PacketBytes),
      tracker_(sequence_reset_threshold) {
  last_drop_reason_.reserve(256);
}

void LidarPacketDecoder::sync_sequence_counters() {
  const SequenceCounters& s = tracker_.counters();
  counters_.lost = s.lost;
  counters_.reordered = s.reordered;
  counters_.duplicates = s.duplicates;
  counters_.stale = s.stale;
  counters_.sequence_resets = s.resets;
}

const PacketPoints* LidarPacketDecoder::decode(std::span<const std::byte> bytes, bool truncated,
                                               StampNs host_stamp_ns) {
  return accept(bytes, truncated, host_stamp_ns, true) ? &points_ : nullptr;
}

bool LidarPacketDecoder::check(std::span<const std::byte> bytes, bool truncated) {
  return accept(bytes, truncated, 0, false);
}

bool LidarPacketDecoder::accept(std::span<const std::byte> bytes, bool truncated,
                                StampNs host_stamp_ns, bool decode_points) {
  ++counters_.datagrams;
  if (truncated || bytes.size() < packet_bytes_) {
    ++counters_.truncated;
    return false;
  }
  if (bytes.size() > packet_bytes_) {
    ++counters_.oversized;
    return false;
  }
  const std::uint64_t index = counters_.datagrams - 1;
  std::int64_t sequence = 0;
  Status decoded = ok_status();
  if (model_.model == LidarModel::kHesaiXt32) {
    auto packet = parse_xt32(bytes, index);
    if (!packet) {
      ++counters_.corrupt;
      last_drop_reason_ = packet.error().describe();
      return false;
    }
    if (decode_points) decoded = decode_xt32(*packet, model_, options_, points_);
    // A packet without the sequence flag is accounted for by position only (count it in order).
    sequence = (packet->flags & 0x01u) != 0 ? unwrapper_.unwrap(packet->udp_sequence)
                                            : static_cast<std::int64_t>(index);
  } else {
    auto packet = parse_vlp16(bytes, index);
    if (!packet) {
      ++counters_.corrupt;
      last_drop_reason_ = packet.error().describe();
      return false;
    }
    if (decode_points) {
      decoded = decode_vlp16(*packet, vlp16_packet_stamp_ns(*packet, host_stamp_ns), model_,
                             options_, points_);
    }
    bool restarted = false;
    sequence = vlp16_sequence_.next(packet->timestamp_us,
                                    packet->return_mode == Vlp16ReturnMode::kDual, restarted);
    if (restarted) tracker_.restart();
  }
  if (!decoded) {
    ++counters_.corrupt;
    last_drop_reason_ = decoded.error().describe();
    return false;
  }
  const SequenceVerdict verdict = tracker_.observe(sequence);
  sync_sequence_counters();
  if (verdict == SequenceVerdict::kDuplicate || verdict == SequenceVerdict::kStale) return false;
  ++counters_.packets;
  return true;
}

Result<LidarUdpDriver> LidarUdpDriver::open(const LidarUdpOptions& options,
                                            const hal::Clock& clock) {
  net::UdpReceiverOptions socket = options.socket;
  // Room for a datagram longer than the packet, so an oversized one is seen as such.
  const std::size_t packet =
      options.model.model == LidarModel::kHesaiXt32 ? kXt32PacketBytes : kVlp16PacketBytes;
  if (socket.max_datagram_bytes <= packet)
    socket.max_datagram_bytes = static_cast<std::uint32_t>(packet + 64);
  auto receiver = net::UdpReceiver::open(socket);
  if (!receiver) return std::move(receiver).error();
  if (!(options.link_timeout_s > 0.0)) {
    return fail(ErrorCode::kInvalidArgument, "lidar.link_timeout_s: expected > 0");
  }
  return LidarUdpDriver(
      std::move(*receiver),
      LidarPacketDecoder(options.model, options.decode, options.sequence_reset_threshold), clock,
      static_cast<StampNs>(std::llround(options.link_timeout_s * 1e9)));
}

void LidarUdpDriver::update_link(bool received_valid) {
  const StampNs now = clock_->now_ns();
  if (received_valid) {
    if (link_ == LinkState::kLost) ++decoder_.mutable_counters().link_regains;
    link_ = LinkState::kUp;
    last_valid_ns_ = now;
    return;
  }
  if (link_ == LinkState::kUp && now - last_valid_ns_ > link_timeout_ns_) {
    link_ = LinkState::kLost;
    ++decoder_.mutable_counters().link_losses;
  }
}

}  // namespace sylva::lidar
