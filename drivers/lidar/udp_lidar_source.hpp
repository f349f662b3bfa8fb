// The live hal::LidarSource: a UDP socket (drivers/net/udp_socket.hpp) whose datagrams are checked
// and accounted for by LidarPacketDecoder::check (size, wire format, sequence: loss, reordering,
// duplicates) and copied into the runtime's packet slots; bad datagrams are dropped and counted
// by reason (driver_counters()). The link is lost after `link_timeout_s` without a valid packet
// and regained with the next one. No allocation per call.
#pragma once

#include <memory>

#include "drivers/hal/clock.hpp"
#include "drivers/hal/lidar_source.hpp"
#include "drivers/lidar/lidar_udp.hpp"
#include "drivers/lidar/vlp16_position_receiver.hpp"

namespace sylva::lidar {

class UdpLidarSource final : public hal::LidarSource {
 public:
  /// Binds the socket of options.socket; `clock` (monotonic) must outlive the source.
  static Result<std::unique_ptr<UdpLidarSource>> open(const LidarUdpOptions& options,
                                                      const hal::Clock& clock);

  Result<std::size_t> receive(std::span<hal::PacketSlot> out, StampNs timeout_ns) override;
  [[nodiscard]] hal::LinkState link_state() const noexcept override { return link_; }
  [[nodiscard]] hal::LidarSourceCounters counters() const noexcept override;
  [[nodiscard]] const char* sensor_model() const noexcept override;

  /// Every drop by reason, loss and reordering (LidarDriverCounters).
  [[nodiscard]] const LidarDriverCounters& driver_counters() const { return checker_.counters(); }
  [[nodiscard]] const std::string& last_drop_reason() const { return checker_.last_drop_reason(); }
  [[nodiscard]] std::uint16_t port() const { return receiver_.port(); }

  // --- VLP-16 position packets (lidar.position_port) ---
  /// Polled without waiting after each receive(), so the data path never blocks on it.
  void attach_position_receiver(std::unique_ptr<Vlp16PositionReceiver> position) {
    position_ = std::move(position);
  }
  /// Null when lidar.position_port is off (0) or the sensor is not a VLP-16.
  [[nodiscard]] const Vlp16PositionReceiver* position_receiver() const { return position_.get(); }

 private:
  UdpLidarSource(net::UdpReceiver receiver, LidarPacketDecoder checker, const hal::Clock& clock,
                 StampNs link_timeout_ns)
      : receiver_(std::move(receiver)),
        checker_(std::move(checker)),
        clock_(&clock),
        link_timeout_ns_(link_timeout_ns) {}
  void update_link(bool received_valid);

  net::UdpReceiver receiver_;
  LidarPacketDecoder checker_;
  const hal::Clock* clock_;
  StampNs link_timeout_ns_;
  std::span<const net::Datagram> pending_;  ///< received but not yet handed out
  std::size_t pending_next_ = 0;
  std::uint64_t handed_ = 0;
  std::uint64_t bytes_ = 0;
  std::uint64_t receive_errors_ = 0;
  StampNs last_valid_ns_ = 0;
  hal::LinkState link_ = hal::LinkState::kUnknown;
  std::unique_ptr<Vlp16PositionReceiver> position_;  ///< VLP-16 position port, or null
};

}  // namespace sylva::lidar
