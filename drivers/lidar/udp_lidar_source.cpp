// The live LiDAR source over UDP: see udp_lidar_source.hpp.
#include "drivers/lidar/udp_lidar_source.hpp"

#include <cmath>
#include <cstring>

#include "drivers/lidar/vlp16_packet.hpp"
#include "drivers/lidar/xt32_packet.hpp"

namespace sylva::lidar {

Result<std::unique_ptr<UdpLidarSource>> UdpLidarSource::open(const LidarUdpOptions& options,
                                                             const hal::Clock& clock) {
  if (!(options.link_timeout_s > 0.0)) {
    return fail(ErrorCode::kInvalidArgument, "lidar.link_timeout_s: expected > 0");
  }
  net::UdpReceiverOptions socket = options.socket;
  const std::size_t packet =
      options.model.model == LidarModel::kHesaiXt32 ? kXt32PacketBytes : kVlp16PacketBytes;
  // Room beyond the packet size so an oversized datagram is seen as such, within the slot size.
  socket.max_datagram_bytes = static_cast<std::uint32_t>(std::min<std::size_t>(
      hal::kMaxPacketBytes, std::max<std::size_t>(socket.max_datagram_bytes, packet + 64)));
  auto receiver = net::UdpReceiver::open(socket);
  if (!receiver) return std::move(receiver).error();
  return std::unique_ptr<UdpLidarSource>(new UdpLidarSource(
      std::move(*receiver),
      LidarPacketDecoder(options.model, options.decode, options.sequence_reset_threshold), clock,
      static_cast<StampNs>(std::llround(options.link_timeout_s * 1e9))));
}

Result<std::size_t> UdpLidarSource::receive(std::span<hal::PacketSlot> out, StampNs timeout_ns) {
  std::size_t n = 0;
  bool waited = false;
  while (n < out.size()) {
    if (pending_next_ >= pending_.size()) {
      if (n > 0 && waited) break;
      // Wait only for the first datagram of the call; then take what is queued.
      const int timeout_ms =
          n > 0 || waited
              ? 0
              : static_cast<int>(std::min<StampNs>((timeout_ns + 999'999) / 1'000'000, 60'000));
      auto batch = receiver_.receive(timeout_ms);
      waited = true;
      if (!batch) {
        ++receive_errors_;
        update_link(n > 0);
        return std::move(batch).error();
      }
      pending_ = *batch;
      pending_next_ = 0;
      if (pending_.empty()) break;
    }
    const net::Datagram& d = pending_[pending_next_++];
    if (!d.kernel_stamp) ++checker_.mutable_counters().user_space_stamps;
    if (!checker_.check(d.bytes, d.truncated)) continue;
    hal::PacketSlot& slot = out[n++];
    slot.receive_stamp_ns = d.receive_stamp_ns;
    slot.size_bytes = static_cast<std::uint32_t>(d.bytes.size());
    slot.truncated = false;
    std::memcpy(slot.bytes.data(), d.bytes.data(), d.bytes.size());
    bytes_ += d.bytes.size();
  }
  handed_ += n;
  if (position_) position_->poll();  // VLP-16 position packets: only what is queued, no wait
  checker_.mutable_counters().kernel_drops = receiver_.kernel_drops();
  update_link(n > 0);
  return n;
}

void UdpLidarSource::update_link(bool received_valid) {
  const StampNs now = clock_->now_ns();
  if (received_valid) {
    if (link_ == hal::LinkState::kLost) ++checker_.mutable_counters().link_regains;
    link_ = hal::LinkState::kUp;
    last_valid_ns_ = now;
    return;
  }
  if (link_ == hal::LinkState::kUp && now - last_valid_ns_ > link_timeout_ns_) {
    link_ = hal::LinkState::kLost;
    ++checker_.mutable_counters().link_losses;
  }
}

hal::LidarSourceCounters UdpLidarSource::counters() const noexcept {
  const LidarDriverCounters& c = checker_.counters();
  hal::LidarSourceCounters h;
  h.packets = handed_;
  h.bytes = bytes_;
  h.truncated_packets = c.truncated + c.oversized;
  h.receive_errors = receive_errors_;
  h.link_losses = c.link_losses;
  return h;
}

const char* UdpLidarSource::sensor_model() const noexcept {
  return checker_.model().model == LidarModel::kHesaiXt32 ? "hesai_xt32" : "velodyne_vlp16";
}

}  // namespace sylva::lidar
