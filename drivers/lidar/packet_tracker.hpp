// Packet-loss, reordering and duplicate accounting over a packet sequence number, exact within a
// 64-packet window: a packet that arrives late into a gap already counted as lost is moved from
// `lost` to `reordered`, so a swap of two packets counts one reordering and no loss.
//
// The XT32 carries a 32-bit UDP sequence (unwrapped here to 64 bits); the VLP-16 carries none, so
// its driver derives one from the sensor time (microseconds past the hour, unwrapped over the
// hour) divided by the packet period, which the firing schedule fixes exactly (see
// vlp16_virtual_sequence). Pure: no I/O, no allocation.
#pragma once

#include <cstdint>

namespace sylva::lidar {

struct SequenceCounters {
  std::uint64_t in_order = 0;
  std::uint64_t lost = 0;        ///< missing from the sequence (net of late arrivals)
  std::uint64_t reordered = 0;   ///< arrived after a later packet, into a gap counted as lost
  std::uint64_t duplicates = 0;  ///< the same sequence number again within the window
  std::uint64_t stale = 0;       ///< older than the window: dropped, neither lost nor reordered
  std::uint64_t resets = 0;      ///< a jump larger than the reset threshold: a sensor restart
};

enum class SequenceVerdict : std::uint8_t {
  kInOrder,
  kAfterGap,
  kReordered,
  kDuplicate,
  kStale,
  kReset
};

class SequenceTracker {
 public:
  static constexpr std::uint64_t kWindow = 64;

  /// `reset_threshold`: a forward jump of more packets than this is a restart of the sequence,
  /// not loss; so is a backward jump of more than `backward_reset_threshold` (default the same;
  /// a sender that restarts from 0, like the pose sender, wants kWindow).
  explicit SequenceTracker(std::uint64_t reset_threshold = 100'000,
                           std::uint64_t backward_reset_threshold = 0)
      : reset_threshold_(reset_threshold),
        backward_reset_threshold_(backward_reset_threshold == 0 ? reset_threshold
                                                                : backward_reset_threshold) {}

  /// Accounts for one packet with (unwrapped) sequence number `sequence`. Callers drop packets
  /// judged kDuplicate or kStale.
  SequenceVerdict observe(std::int64_t sequence);

  /// Forget the stream (a new sensor session): the next packet starts it again, not a reset.
  void restart() { started_ = false; }

  [[nodiscard]] const SequenceCounters& counters() const { return counters_; }

 private:
  std::uint64_t reset_threshold_;
  std::uint64_t backward_reset_threshold_;
  bool started_ = false;
  std::int64_t highest_ = 0;
  /// Bit i (1..63): packet highest_ - i has not arrived (counted in lost).
  std::uint64_t missing_ = 0;
  SequenceCounters counters_;
};

/// Unwraps a 32-bit wire sequence into a monotonic 64-bit one, assuming steps below 2^31.
class SequenceUnwrapper {
 public:
  std::int64_t unwrap(std::uint32_t wire) {
    if (!started_) {
      started_ = true;
      value_ = wire;
    } else {
      value_ += static_cast<std::int32_t>(wire - last_);
    }
    last_ = wire;
    return value_;
  }
  void restart() { started_ = false; }

 private:
  bool started_ = false;
  std::uint32_t last_ = 0;
  std::int64_t value_ = 0;
};

/// The VLP-16's packet "sequence": microseconds past the hour, unwrapped over hour boundaries,
/// as a packet index relative to the first packet (period 1327.104 us single, 663.552 us dual).
class Vlp16VirtualSequence {
 public:
  /// `restarted` is set when this packet begins a new series (the first, or a return-mode change).
  std::int64_t next(std::uint32_t timestamp_us, bool dual, bool& restarted);
  void restart() { started_ = false; }

 private:
  bool started_ = false;
  bool dual_ = false;
  std::uint32_t last_us_ = 0;
  std::int64_t unwrapped_us_ = 0;
  std::int64_t origin_us_ = 0;
};

}  // namespace sylva::lidar
