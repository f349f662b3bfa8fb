// Revolution assembly (see revolution_assembler.hpp).
#include "drivers/lidar/revolution_assembler.hpp"

#include <algorithm>
#include <cmath>

namespace sylva::lidar {
namespace {

// A sequence jump larger than this is a sensor restart or a different stream, not loss.
constexpr std::uint32_t kMaxPlausibleLoss = 100'000;

}  // namespace

RevolutionAssembler::RevolutionAssembler(std::size_t max_points_per_scan) {
  for (Slot& slot : slots_) slot.scan.points.reserve(max_points_per_scan);
}

void RevolutionAssembler::count_loss(const PacketPoints& packet) {
  ++counters_.packets;
  std::uint32_t lost = 0;
  if (have_previous_packet_) {
    if (packet.has_sequence && previous_has_sequence_) {
      const std::uint32_t step = packet.sequence - previous_sequence_;  // wraps as the sensor does
      if (step > kMaxPlausibleLoss) {
        ++counters_.sequence_resets;
      } else if (step > 1) {
        lost = step - 1;
      }
    } else if (packet.block_step_deg > 0.0f) {
      double gap = static_cast<double>(packet.first_column_azimuth_deg) - previous_last_column_deg_;
      if (gap < 0.0) gap += 360.0;
      const double blocks = std::round(gap / static_cast<double>(packet.block_step_deg));
      const double per_packet = std::max(1.0, static_cast<double>(packet.column_count) / 2.0);
      if (blocks > 1.0) lost = static_cast<std::uint32_t>(std::round((blocks - 1.0) / per_packet));
    }
  }
  have_previous_packet_ = true;
  previous_has_sequence_ = packet.has_sequence;
  previous_sequence_ = packet.sequence;
  previous_last_column_deg_ = static_cast<double>(packet.last_column_azimuth_deg);
  counters_.lost_packets += lost;
  slots_[current_].scan.lost_packets += lost;
}

void RevolutionAssembler::track_column(double column_deg) {
  if (column_deg + 180.0 < last_column_deg_) ++revolution_;
  last_column_deg_ = column_deg;
}

int RevolutionAssembler::slot_for(const DecodedPoint& point) {
  const double column = static_cast<double>(point.column_azimuth_deg);
  if (started_) track_column(column);
  last_column_deg_ = column;
  double delta = static_cast<double>(point.azimuth_deg) - column;
  if (delta > 180.0) delta -= 360.0;
  if (delta <= -180.0) delta += 360.0;
  const double unwrapped = static_cast<double>(revolution_) * 360.0 + column + delta;
  const auto id = static_cast<std::int64_t>(std::floor(unwrapped / 360.0));
  if (!started_) {
    started_ = true;
    current_id_ = id;
    slots_[current_].scan.complete = false;
    slots_[1 - current_].scan.complete = true;
  }
  if (id < current_id_) {
    ++counters_.late_points;
    return -1;
  }
  if (id > current_id_ + 1) return -2;
  return static_cast<int>(id == current_id_ ? current_ : 1 - current_);
}

void RevolutionAssembler::store(Slot& slot, const PacketPoints& packet, const DecodedPoint& point) {
  if (slot.scan.points.size() == slot.scan.points.capacity()) {
    ++counters_.overflow_points;
    ++slot.dropped;
    return;
  }
  if (!slot.has_base) {
    slot.has_base = true;
    slot.base_ns = packet.stamp_ns;
    slot.min_offset_ns = point.point.time_offset_ns;
  }
  LidarPoint p = point.point;
  const std::int64_t offset = packet.stamp_ns - slot.base_ns + point.point.time_offset_ns;
  if (offset > kMaxTimeSpanNs || offset < -kMaxTimeSpanNs) {
    // Found by fuzzing: a stamp jump made offsets overflow int32 (signed overflow in finish()).
    ++counters_.time_jump_points;
    ++slot.dropped;
    return;
  }
  slot.min_offset_ns = std::min(slot.min_offset_ns, offset);
  p.time_offset_ns = static_cast<std::int32_t>(offset);
  slot.scan.points.push_back(p);
}

void RevolutionAssembler::finish(Slot& slot) {
  const auto shift = static_cast<std::int32_t>(slot.min_offset_ns);
  for (LidarPoint& p : slot.scan.points) p.time_offset_ns -= shift;
  slot.scan.header.stamp_ns = slot.base_ns + slot.min_offset_ns;
  slot.scan.header.point_count = static_cast<std::uint32_t>(slot.scan.points.size());
  slot.scan.header.dropped_points = slot.dropped;
  slot.scan.header.sequence = next_scan_sequence_;
}

void RevolutionAssembler::advance() {
  Slot& done = slots_[current_];
  if (!done.scan.points.empty() || done.scan.lost_packets > 0) {
    ++next_scan_sequence_;
    ++counters_.scans;
  }
  done.scan.points.clear();
  done.scan.lost_packets = 0;
  done.scan.complete = true;
  done.has_base = false;
  done.dropped = 0;
  done.min_offset_ns = 0;
  current_ = 1 - current_;
  ++current_id_;
}

}  // namespace sylva::lidar
