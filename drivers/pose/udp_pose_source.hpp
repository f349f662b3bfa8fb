// The live hal::PoseSource: the pose protocol (pose_protocol.hpp) received on a UDP port or a
// Unix datagram socket. Odometry samples and reassembled pose-graph updates are written into the
// caller's buffers in arrival order; a batch stops before a graph update that follows odometry,
// and after it, as the interface asks. Bad datagrams are dropped and counted by reason. No
// allocation per call (but for a bad datagram's reason text).
#pragma once

#include <memory>
#include <string>

#include "drivers/hal/pose_source.hpp"
#include "drivers/lidar/packet_tracker.hpp"
#include "drivers/net/udp_socket.hpp"
#include "drivers/pose/pose_protocol.hpp"
#include "drivers/pose/pose_receiver.hpp"

namespace sylva::pose {

class UdpPoseSource final : public hal::PoseSource {
 public:
  static Result<std::unique_ptr<UdpPoseSource>> open(const PoseReceiverOptions& options);

  Result<hal::PoseBatch> receive(std::span<StampedPose> odometry, hal::PoseGraphUpdate& graph,
                                 StampNs timeout_ns) override;
  [[nodiscard]] hal::PoseSourceCounters pose_counters() const noexcept override;

  [[nodiscard]] const PoseReceiverCounters& receiver_counters() const { return counters_; }
  [[nodiscard]] const std::string& last_drop_reason() const { return last_drop_reason_; }
  [[nodiscard]] std::uint16_t port() const { return socket_.port(); }

 private:
  UdpPoseSource(net::UdpReceiver socket, std::size_t max_keyframes)
      : socket_(std::move(socket)), assembler_(max_keyframes) {}
  // Parses and accounts for `d`; nullptr when dropped.
  const Message* accept(const net::Datagram& d);
  void sync();

  net::UdpReceiver socket_;
  PoseGraphAssembler assembler_;
  lidar::SequenceTracker sequence_{1'000'000, lidar::SequenceTracker::kWindow};
  lidar::SequenceUnwrapper unwrapper_;
  std::span<const net::Datagram> pending_;
  std::size_t pending_next_ = 0;
  Message message_;
  PoseReceiverCounters counters_;
  std::uint64_t truncated_updates_ = 0;
  std::string last_drop_reason_;
};

}  // namespace sylva::pose
