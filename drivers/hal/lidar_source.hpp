// hal::LidarSource: where raw LiDAR packets come from (a UDP socket, a recording replay, the
// simulator, a test fake). The runtime's ingest thread asks for a batch of packets at a time into
// slots it owns and pre-allocated at start-up, so a back-end never allocates per call and the
// virtual call is paid once per batch, not per packet or point.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/base/result.hpp"
#include "core/base/types.hpp"

namespace sylva::hal {

/// Largest UDP payload a LiDAR packet may have (XT32: 1080 bytes, VLP-16: 1206; a 1500-byte MTU
/// carries at most 1472). A bigger datagram is truncated into the slot and flagged.
inline constexpr std::size_t kMaxPacketBytes = 1536;

/// One received packet, owned by the caller (an array of these is allocated once).
struct PacketSlot {
  StampNs receive_stamp_ns = 0;  ///< host receive time (kernel timestamp or replay log time)
  std::uint32_t size_bytes = 0;  ///< valid bytes in `bytes`
  bool truncated = false;        ///< the datagram was longer than kMaxPacketBytes
  std::array<std::byte, kMaxPacketBytes> bytes{};

  [[nodiscard]] std::span<const std::byte> payload() const noexcept {
    return std::span<const std::byte>(bytes.data(), size_bytes);
  }
};

/// Whether packets are arriving.
enum class LinkState : std::uint8_t {
  kUnknown,  ///< nothing received yet
  kUp,       ///< packets within the link timeout
  kLost,     ///< no packet for longer than the link timeout (counted in link_losses)
  kEnded,    ///< a finite source (replay) has handed out everything
};

/// Counters of a LiDAR source; monotonically increasing, read by the supervisor and the harness.
struct LidarSourceCounters {
  std::uint64_t packets = 0;            ///< handed out
  std::uint64_t bytes = 0;              ///< payload bytes handed out
  std::uint64_t truncated_packets = 0;  ///< longer than kMaxPacketBytes
  std::uint64_t receive_errors = 0;     ///< socket or file errors (the source goes on if it can)
  std::uint64_t link_losses = 0;        ///< transitions to LinkState::kLost
};

class LidarSource {
 public:
  virtual ~LidarSource() = default;

  /// Fills up to out.size() slots with the next packets, in receive order, and returns how many.
  /// Waits at most `timeout_ns` for the first packet (0 = poll); returns 0 on timeout and at the
  /// end of a finite source (then link_state() is kEnded). Errors only when the source cannot go
  /// on (socket closed, recording corrupt). Never allocates.
  virtual Result<std::size_t> receive(std::span<PacketSlot> out, StampNs timeout_ns) = 0;

  [[nodiscard]] virtual LinkState link_state() const noexcept = 0;
  [[nodiscard]] virtual LidarSourceCounters counters() const noexcept = 0;
  /// The sensor's model as a short name ("hesai_xt32", "velodyne_vlp16").
  [[nodiscard]] virtual const char* sensor_model() const noexcept = 0;
};

}  // namespace sylva::hal
