// The pose-protocol receiver: datagrams from a UDP port or a Unix datagram socket -> odometry
// samples and complete pose-graph updates, with every bad datagram counted by reason and lost
// datagrams counted from the sender's sequence. Buffers are sized at open(); poll() allocates
// nothing (but for the reason text of a bad datagram).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "core/base/result.hpp"
#include "core/base/types.hpp"
#include "drivers/lidar/packet_tracker.hpp"
#include "drivers/net/udp_socket.hpp"
#include "drivers/pose/pose_protocol.hpp"

namespace sylva::pose {

struct PoseReceiverCounters {
  std::uint64_t datagrams = 0;
  std::uint64_t odometry = 0;
  std::uint64_t fragments = 0;
  std::uint64_t graphs = 0;       ///< complete pose-graph updates handed out
  std::uint64_t bad = 0;          ///< failed parse() (size, magic, CRC, lengths): dropped
  std::uint64_t unsupported = 0;  ///< another protocol version: dropped
  std::uint64_t truncated = 0;    ///< larger than the receive buffer
  std::uint64_t lost = 0;         ///< gaps in the sender's sequence
  std::uint64_t reordered = 0;
  std::uint64_t duplicates = 0;
  std::uint64_t abandoned_graphs = 0;  ///< incomplete when a newer graph version began
  std::uint64_t stale_fragments = 0;
  std::uint64_t too_large_graphs = 0;  ///< more keyframes than max_keyframes
};

struct PoseReceiverOptions {
  /// Unix datagram socket path; empty = UDP on bind_address:port.
  std::string unix_path;
  std::string bind_address = "0.0.0.0";
  std::uint16_t port = 0;
  std::int32_t receive_buffer_bytes = 1 << 20;
  std::size_t max_keyframes = 100'000;  ///< the largest pose graph accepted
};

/// Odometry or a complete pose-graph update, as poll() hands them out.
struct PoseGraphUpdate {
  std::uint64_t graph_version = 0;
  std::span<const StampedPose> keyframes;  ///< valid during the callback
};

class PoseReceiver {
 public:
  static Result<PoseReceiver> open(const PoseReceiverOptions& options);

  /// Waits up to `timeout_ms`, then calls on_odometry(const StampedPose&) and
  /// on_graph(const PoseGraphUpdate&) for what arrived. Returns the datagrams received.
  template <typename OnOdometry, typename OnGraph>
  Result<std::size_t> poll(int timeout_ms, OnOdometry&& on_odometry, OnGraph&& on_graph) {
    auto batch = socket_.receive(timeout_ms);
    if (!batch) return std::move(batch).error();
    for (const net::Datagram& d : *batch) {
      const Message* m = accept(d);
      if (m == nullptr) continue;
      if (m->type == MessageType::kOdometry) {
        on_odometry(m->odometry);
      } else if (assembler_.add(m->fragment)) {
        sync();
        on_graph(PoseGraphUpdate{assembler_.graph_version(), assembler_.keyframes()});
      }
    }
    sync();
    return batch->size();
  }

  /// The same accounting for one datagram's bytes, without a socket (tests, fuzzing).
  template <typename OnOdometry, typename OnGraph>
  void feed(std::span<const std::byte> bytes, OnOdometry&& on_odometry, OnGraph&& on_graph) {
    net::Datagram d;
    d.bytes = bytes;
    d.wire_bytes = bytes.size();
    const Message* m = accept(d);
    if (m != nullptr) {
      if (m->type == MessageType::kOdometry) {
        on_odometry(m->odometry);
      } else if (assembler_.add(m->fragment)) {
        sync();
        on_graph(PoseGraphUpdate{assembler_.graph_version(), assembler_.keyframes()});
      }
    }
    sync();
  }

  [[nodiscard]] const PoseReceiverCounters& counters() const { return counters_; }
  [[nodiscard]] const std::string& last_drop_reason() const { return last_drop_reason_; }
  [[nodiscard]] std::uint16_t port() const { return socket_.port(); }

 private:
  PoseReceiver(net::UdpReceiver socket, std::size_t max_keyframes)
      : socket_(std::move(socket)), assembler_(max_keyframes) {}
  const Message* accept(const net::Datagram& d);
  void sync();

  net::UdpReceiver socket_;
  PoseGraphAssembler assembler_;
  // A sender restarting from sequence 0 is a reset, not a stale stream.
  lidar::SequenceTracker sequence_{1'000'000, lidar::SequenceTracker::kWindow};
  lidar::SequenceUnwrapper unwrapper_;
  Message message_;
  PoseReceiverCounters counters_;
  std::string last_drop_reason_;
};

}  // namespace sylva::pose
