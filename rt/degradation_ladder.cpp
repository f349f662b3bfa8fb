// The degradation ladder (see degradation_ladder.hpp).
#include "rt/degradation_ladder.hpp"

#include <algorithm>

namespace sylva::rt {

const char* to_string(DegradeLevel level) noexcept {
  switch (level) {
    case DegradeLevel::kNormal:
      return "normal";
    case DegradeLevel::kDeferReconstructions:
      return "defer_reconstructions";
    case DegradeLevel::kFewerRhtIterations:
      return "fewer_rht_iterations";
    case DegradeLevel::kSkipCanopyHulls:
      return "skip_canopy_hulls";
    case DegradeLevel::kDropOldestPayload:
      return "drop_oldest_payload";
  }
  return "?";
}

LadderChange DegradationLadder::observe(double latency_s) noexcept {
  ++observations_;
  LadderChange change;
  change.from = level_;
  const double deadline_s = std::max(config_.payload_deadline_s, 1e-9);
  const double share = latency_s / deadline_s;
  change.deadline_missed = latency_s > deadline_s;
  if (change.deadline_missed) ++misses_;
  auto value = static_cast<std::uint8_t>(level_);
  if (share > config_.degrade_at_fraction && value + 1U < kDegradeLevels) {
    ++value;
    ++steps_up_[value];
  } else if (share < config_.recover_below_fraction && value > 0) {
    ++steps_down_[value];
    --value;
  }
  level_ = static_cast<DegradeLevel>(value);
  highest_ = std::max(highest_, level_);
  change.to = level_;
  return change;
}

}  // namespace sylva::rt
