// Sequence accounting: see packet_tracker.hpp.
#include "drivers/lidar/packet_tracker.hpp"

#include <cmath>

namespace sylva::lidar {

SequenceVerdict SequenceTracker::observe(std::int64_t sequence) {
  if (!started_) {
    started_ = true;
    highest_ = sequence;
    missing_ = 0;
    ++counters_.in_order;
    return SequenceVerdict::kInOrder;
  }
  const std::int64_t delta = sequence - highest_;
  if (delta > static_cast<std::int64_t>(reset_threshold_) ||
      -delta > static_cast<std::int64_t>(backward_reset_threshold_)) {
    ++counters_.resets;
    highest_ = sequence;
    missing_ = 0;
    return SequenceVerdict::kReset;
  }
  if (delta == 1) {
    highest_ = sequence;
    missing_ <<= 1;
    ++counters_.in_order;
    return SequenceVerdict::kInOrder;
  }
  if (delta > 1) {
    const auto gap = static_cast<std::uint64_t>(delta - 1);
    counters_.lost += gap;
    const auto shift = static_cast<std::uint64_t>(delta);
    missing_ = shift >= kWindow ? 0 : missing_ << shift;
    // The gap's packets are highest_ - 1 ... highest_ - gap: bits 1..gap (within the window).
    const std::uint64_t bits = gap >= kWindow - 1 ? kWindow - 1 : gap;
    missing_ |= ((std::uint64_t{1} << bits) - 1) << 1;
    highest_ = sequence;
    ++counters_.in_order;
    return SequenceVerdict::kAfterGap;
  }
  const auto back = static_cast<std::uint64_t>(-delta);
  if (back >= kWindow) {
    ++counters_.stale;
    return SequenceVerdict::kStale;
  }
  const std::uint64_t bit = std::uint64_t{1} << back;
  if (back != 0 && (missing_ & bit) != 0) {
    missing_ &= ~bit;
    --counters_.lost;
    ++counters_.reordered;
    return SequenceVerdict::kReordered;
  }
  ++counters_.duplicates;
  return SequenceVerdict::kDuplicate;
}

std::int64_t Vlp16VirtualSequence::next(std::uint32_t timestamp_us, bool dual, bool& restarted) {
  restarted = !started_ || dual != dual_;
  if (restarted) {
    started_ = true;
    dual_ = dual;
    last_us_ = timestamp_us;
    unwrapped_us_ = timestamp_us;
    origin_us_ = timestamp_us;
    return 0;
  }
  constexpr std::int64_t kHourUs = 3'600'000'000;
  std::int64_t step = static_cast<std::int64_t>(timestamp_us) - static_cast<std::int64_t>(last_us_);
  if (step < -kHourUs / 2) step += kHourUs;
  if (step > kHourUs / 2) step -= kHourUs;
  unwrapped_us_ += step;
  last_us_ = timestamp_us;
  // 24 (single) or 12 (dual) firing sequences of 55.296 us per packet.
  const double period_us = dual ? 663.552 : 1327.104;
  return std::llround(static_cast<double>(unwrapped_us_ - origin_us_) / period_us);
}

}  // namespace sylva::lidar
