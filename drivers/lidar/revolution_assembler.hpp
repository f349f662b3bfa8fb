// Cuts a stream of decoded packets into revolutions (scans) at azimuth 0.
//
// The cut is per point, on the corrected azimuth (block azimuth + channel offset), as nebula cuts:
// a channel with a negative azimuth offset fired at block azimuth 0.00 belongs to the revolution
// that ends there, one with a positive offset fired at 359.95 to the one that begins. A revolution
// is handed out once the columns have moved kCloseMarginDeg past its end, so late points of the
// next packets still reach it. Lost packets are counted from the XT32 UDP sequence, or from gaps in
// the block azimuths when a packet has no sequence (VLP-16). Buffers are sized at construction;
// add() does not allocate.
#pragma once

#include <cstdint>
#include <vector>

#include "core/base/types.hpp"
#include "drivers/lidar/packet_points.hpp"

namespace sylva::lidar {

/// One revolution. Point times are relative to header.stamp_ns (the earliest point's time).
struct Scan {
  ScanHeader header;
  std::vector<LidarPoint> points;
  /// Began and ended at the cut: false for the stream's first revolution and for the one flush()
  /// hands out unfinished.
  bool complete = false;
  std::uint32_t lost_packets = 0;  ///< packets missing while this revolution was assembled
};

struct AssemblerCounters {
  std::uint64_t packets = 0;
  std::uint64_t lost_packets = 0;
  std::uint64_t scans = 0;
  std::uint64_t late_points = 0;      ///< belonged to a revolution already handed out
  std::uint64_t overflow_points = 0;  ///< did not fit max_points_per_scan
  std::uint64_t sequence_resets = 0;  ///< a sequence jump too large to be loss (sensor restart)
  /// Points whose packet stamp lies more than kMaxTimeSpanNs from the revolution's first packet
  /// (a sensor clock jump or a corrupt stamp): dropped, since their time cannot be trusted (and
  /// would overflow the points' 32-bit time offsets).
  std::uint64_t time_jump_points = 0;
};

class RevolutionAssembler {
 public:
  static constexpr double kCloseMarginDeg = 5.0;
  /// A revolution takes 0.1 s at 10 Hz (0.2 s at 5 Hz); a point further than this from the
  /// revolution's first packet has a stamp that cannot be right.
  static constexpr std::int64_t kMaxTimeSpanNs = 1'000'000'000;

  /// `max_points_per_scan`: capacity of each of the two revolution buffers.
  explicit RevolutionAssembler(std::size_t max_points_per_scan);

  /// Adds one decoded packet; calls on_scan(const Scan&) for every revolution it completes.
  template <typename OnScan>
  void add(const PacketPoints& packet, OnScan&& on_scan) {
    count_loss(packet);
    for (std::uint32_t i = 0; i < packet.count; ++i) {
      place(packet, packet.points[i], on_scan);
    }
    slots_[current_].dropped += packet.dropped_points;
    if (started_) {
      // A packet's last block moves the columns on even when it holds no point.
      track_column(static_cast<double>(packet.last_column_azimuth_deg));
      const double column = static_cast<double>(revolution_) * 360.0 + last_column_deg_;
      if (column >= static_cast<double>(current_id_ + 1) * 360.0 + kCloseMarginDeg) {
        emit(on_scan);
      }
    }
  }

  /// Hands out what is buffered (the last, usually incomplete, revolution) and resets.
  template <typename OnScan>
  void flush(OnScan&& on_scan) {
    if (!started_) return;
    // The current revolution is whole if the columns have passed its end, even by less than the
    // margin; the next one is not.
    const double column = static_cast<double>(revolution_) * 360.0 + last_column_deg_;
    if (column < static_cast<double>(current_id_ + 1) * 360.0)
      slots_[current_].scan.complete = false;
    slots_[1 - current_].scan.complete = false;
    emit(on_scan);
    if (!slots_[current_].scan.points.empty()) emit(on_scan);
    started_ = false;
    have_previous_packet_ = false;
  }

  [[nodiscard]] const AssemblerCounters& counters() const { return counters_; }

 private:
  struct Slot {
    Scan scan;
    StampNs base_ns = 0;
    bool has_base = false;
    std::int64_t min_offset_ns = 0;
    std::uint32_t dropped = 0;
  };

  void count_loss(const PacketPoints& packet);
  // Follows the block azimuth, counting wraps through 0.
  void track_column(double column_deg);
  // Returns the slot a point belongs to, or -1 when it must be counted (late) or when the
  // revolution id jumped so far that the current revolution must be handed out first (-2).
  int slot_for(const DecodedPoint& point);
  void store(Slot& slot, const PacketPoints& packet, const DecodedPoint& point);
  void finish(Slot& slot);
  void advance();

  template <typename OnScan>
  void place(const PacketPoints& packet, const DecodedPoint& point, OnScan& on_scan) {
    for (;;) {
      const int s = slot_for(point);
      if (s == -1) return;
      if (s == -2) {
        emit(on_scan);
        continue;
      }
      store(slots_[static_cast<std::size_t>(s)], packet, point);
      return;
    }
  }

  template <typename OnScan>
  void emit(OnScan& on_scan) {
    Slot& slot = slots_[current_];
    finish(slot);
    if (!slot.scan.points.empty() || slot.scan.lost_packets > 0) on_scan(slot.scan);
    advance();
  }

  Slot slots_[2];
  std::size_t current_ = 0;
  std::int64_t current_id_ = 0;
  std::int64_t revolution_ = 0;  ///< wraps of the block azimuth seen so far
  double last_column_deg_ = 0.0;
  bool started_ = false;
  bool have_previous_packet_ = false;
  bool previous_has_sequence_ = false;
  std::uint32_t previous_sequence_ = 0;
  double previous_last_column_deg_ = 0.0;
  std::uint64_t next_scan_sequence_ = 0;
  AssemblerCounters counters_;
};

}  // namespace sylva::lidar
