// The LiDAR socket driver: UDP datagrams -> checked, decoded packets, with every drop counted by
// reason, and the link state (waiting, up, lost after a configurable silence, regained).
//
// Two layers: LidarPacketDecoder is pure (bytes + receive stamp -> PacketPoints or a counted
// drop) and is what tests, fuzzers and replay drive directly; LidarUdpDriver puts it behind a
// UdpReceiver and a hal::Clock. Neither allocates per packet (the drop reason of a corrupt packet
// is kept as text: that error path builds a string).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "core/base/result.hpp"
#include "drivers/hal/clock.hpp"
#include "drivers/hal/lidar_source.hpp"
#include "drivers/lidar/packet_points.hpp"
#include "drivers/lidar/packet_tracker.hpp"
#include "drivers/lidar/sensor_model.hpp"
#include "drivers/net/udp_socket.hpp"

namespace sylva::lidar {

/// Every datagram lands in exactly one of: packets (decoded, in order or after a gap), reordered
/// (decoded, late), truncated, oversized, corrupt, duplicates, stale. `lost` counts packets that
/// never arrived (net of reordered ones that filled a gap).
struct LidarDriverCounters {
  std::uint64_t datagrams = 0;
  std::uint64_t packets = 0;    ///< decoded and handed out, reordered ones included
  std::uint64_t truncated = 0;  ///< shorter than the packet size (or cut by the socket buffer)
  std::uint64_t oversized = 0;  ///< longer than the packet size
  std::uint64_t corrupt = 0;    ///< the right size but not a valid packet (parse or decode error)
  std::uint64_t lost = 0;
  std::uint64_t reordered = 0;
  std::uint64_t duplicates = 0;
  std::uint64_t stale = 0;
  std::uint64_t sequence_resets = 0;
  std::uint64_t kernel_drops = 0;  ///< dropped by the kernel, socket buffer full (SO_RXQ_OVFL)
  std::uint64_t link_losses = 0;
  std::uint64_t link_regains = 0;
  std::uint64_t user_space_stamps = 0;  ///< datagrams without a kernel receive timestamp
};

class LidarPacketDecoder {
 public:
  LidarPacketDecoder(const SensorModel& model, const DecodeOptions& options,
                     std::uint64_t sequence_reset_threshold = 100'000);

  /// Checks, accounts for and decodes one datagram. Returns the decoded packet (valid until the
  /// next call) or nullptr when the datagram was dropped; the reason is in counters() and, for
  /// corrupt packets, last_drop_reason(). `host_stamp_ns`: the receive time (CLOCK_REALTIME),
  /// which places VLP-16 stamps in their hour.
  const PacketPoints* decode(std::span<const std::byte> bytes, bool truncated,
                             StampNs host_stamp_ns);

  /// The same checks and accounting without decoding to points (the runtime's ingest decodes):
  /// true when the packet is to be handed on.
  bool check(std::span<const std::byte> bytes, bool truncated);

  [[nodiscard]] const LidarDriverCounters& counters() const { return counters_; }
  [[nodiscard]] LidarDriverCounters& mutable_counters() { return counters_; }
  [[nodiscard]] const std::string& last_drop_reason() const { return last_drop_reason_; }
  [[nodiscard]] std::size_t packet_bytes() const { return packet_bytes_; }
  [[nodiscard]] const SensorModel& model() const { return model_; }

 private:
  void sync_sequence_counters();
  // Size, parse and sequence accounting; decodes into points_ when `decode_points`.
  bool accept(std::span<const std::byte> bytes, bool truncated, StampNs host_stamp_ns,
              bool decode_points);

  SensorModel model_;
  DecodeOptions options_;
  std::size_t packet_bytes_;
  SequenceTracker tracker_;
  SequenceUnwrapper unwrapper_;
  Vlp16VirtualSequence vlp16_sequence_;
  PacketPoints points_;
  LidarDriverCounters counters_;
  std::string last_drop_reason_;
};

using hal::LinkState;
const char* to_string(LinkState state);

struct LidarUdpOptions {
  SensorModel model;
  DecodeOptions decode;
  net::UdpReceiverOptions socket;
  /// No valid packet for this long: the link is lost (counted once per loss).
  double link_timeout_s = 1.0;
  std::uint64_t sequence_reset_threshold = 100'000;
};

class LidarUdpDriver {
 public:
  static Result<LidarUdpDriver> open(const LidarUdpOptions& options, const hal::Clock& clock);

  /// Waits up to `timeout_ms` for datagrams and hands each decoded packet to
  /// on_packet(const PacketPoints&, const net::Datagram&); updates the link state. Returns the
  /// number of datagrams received. No allocation (but for a corrupt packet's reason text).
  template <typename OnPacket>
  Result<std::size_t> poll(int timeout_ms, OnPacket&& on_packet) {
    auto batch = receiver_.receive(timeout_ms);
    if (!batch) return std::move(batch).error();
    bool any_valid = false;
    for (const net::Datagram& d : *batch) {
      if (!d.kernel_stamp) ++decoder_.mutable_counters().user_space_stamps;
      const PacketPoints* points = decoder_.decode(d.bytes, d.truncated, d.receive_stamp_ns);
      if (points == nullptr) continue;
      any_valid = true;
      on_packet(*points, d);
    }
    decoder_.mutable_counters().kernel_drops = receiver_.kernel_drops();
    update_link(any_valid);
    return batch->size();
  }

  [[nodiscard]] LinkState link_state() const { return link_; }
  [[nodiscard]] const LidarDriverCounters& counters() const { return decoder_.counters(); }
  [[nodiscard]] const std::string& last_drop_reason() const { return decoder_.last_drop_reason(); }
  [[nodiscard]] std::uint16_t port() const { return receiver_.port(); }
  [[nodiscard]] const net::UdpReceiver& receiver() const { return receiver_; }

 private:
  LidarUdpDriver(net::UdpReceiver receiver, LidarPacketDecoder decoder, const hal::Clock& clock,
                 StampNs link_timeout_ns)
      : receiver_(std::move(receiver)),
        decoder_(std::move(decoder)),
        clock_(&clock),
        link_timeout_ns_(link_timeout_ns) {}
  void update_link(bool received_valid);

  net::UdpReceiver receiver_;
  LidarPacketDecoder decoder_;
  const hal::Clock* clock_;
  StampNs link_timeout_ns_;
  StampNs last_valid_ns_ = 0;
  LinkState link_ = LinkState::kUnknown;
};

}  // namespace sylva::lidar
