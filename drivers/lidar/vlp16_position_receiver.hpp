// The VLP-16 position packets on their own UDP port (lidar.position_port, 8308 by default): a
// socket that is only ever polled without waiting, so the data path never blocks on it. Each
// datagram is parsed (parse_vlp16_position) and lands in one counter; the last valid position and
// the last PPS status are kept. UdpLidarSource polls it after each batch of data packets; it can
// also be polled on its own. No allocation per call but for a bad packet's reason text.
//
// Not thread-safe: read the counters from the thread that polls (the runtime's ingest, through
// UdpLidarSource) or after it has stopped, like the data path's driver_counters().
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "core/base/result.hpp"
#include "drivers/lidar/vlp16_position.hpp"
#include "drivers/net/udp_socket.hpp"

namespace sylva::lidar {

struct Vlp16PositionCounters {
  std::uint64_t datagrams = 0;              ///< received on the position port
  std::uint64_t packets = 0;                ///< parsed (valid position packets)
  std::uint64_t bad = 0;                    ///< refused by the parser or truncated; reason kept
  std::uint64_t with_sentence = 0;          ///< valid packets that carried an NMEA sentence
  std::uint64_t valid_fixes = 0;            ///< ... whose fix was valid (RMC 'A', GGA quality > 0)
  std::uint64_t receive_errors = 0;         ///< the socket failed a poll (the data path goes on)
  std::uint64_t kernel_drops = 0;           ///< the position socket's buffer overflowed
  PpsStatus last_pps = PpsStatus::kAbsent;  ///< of the last valid packet
  bool last_fix_valid = false;              ///< of the last valid packet (false without NMEA)
};

class Vlp16PositionReceiver {
 public:
  /// Binds the socket (`socket.port` = lidar.position_port; 0 there = an ephemeral port).
  static Result<std::unique_ptr<Vlp16PositionReceiver>> open(net::UdpReceiverOptions socket);

  /// Takes every position datagram already queued (at most `max_batches` receive calls) without
  /// waiting; returns how many were taken.
  std::size_t poll(int max_batches = 4);

  /// One datagram (also used by tests and `sylva decode`): parsed, counted, kept when valid.
  void handle(std::span<const std::byte> bytes, bool truncated, StampNs receive_stamp_ns);

  [[nodiscard]] const Vlp16PositionCounters& counters() const { return counters_; }
  /// The last valid position packet, and when it was received (CLOCK_REALTIME ns).
  [[nodiscard]] const std::optional<Vlp16Position>& last_position() const { return last_; }
  [[nodiscard]] StampNs last_receive_stamp_ns() const { return last_stamp_ns_; }
  [[nodiscard]] const std::string& last_drop_reason() const { return last_drop_reason_; }
  [[nodiscard]] std::uint16_t port() const { return receiver_.port(); }

 private:
  explicit Vlp16PositionReceiver(net::UdpReceiver receiver) : receiver_(std::move(receiver)) {}

  net::UdpReceiver receiver_;
  Vlp16PositionCounters counters_;
  std::optional<Vlp16Position> last_;
  StampNs last_stamp_ns_ = 0;
  std::string last_drop_reason_;
};

}  // namespace sylva::lidar
