// The scheduler's degradation ladder (issue 6, Sec. IV-E of the paper for the 19.8 s deadline).
//
// Every payload is observed once it is in the tree database: its latency (completion -> clusters
// stored, including any work the stage did for it) as a share of the deadline decides the level.
// Above degrade_at_fraction the ladder climbs one step, below recover_below_fraction it descends
// one step, so a fault produces the steps in their fixed order and a recovery undoes them in
// reverse. The steps, in order:
//   1 defer reconstructions  (trees wait; finish() or a calmer payload reconstructs them)
//   2 fewer RHT iterations   (scheduler.degraded_rht_iterations triplets per circle)
//   3 skip canopy hulls      (no crown points collected: crown traits stay empty)
//   4 drop the oldest queued payload (its scans are discarded and counted)
// Pure logic with no clock or thread, so the order is testable deterministically.
#pragma once

#include <array>
#include <cstdint>

#include "rt/rt_config.hpp"

namespace sylva::rt {

enum class DegradeLevel : std::uint8_t {
  kNormal = 0,
  kDeferReconstructions = 1,
  kFewerRhtIterations = 2,
  kSkipCanopyHulls = 3,
  kDropOldestPayload = 4,
};
inline constexpr std::size_t kDegradeLevels = 5;

/// Short name of a level for logs and the benchmark JSON.
const char* to_string(DegradeLevel level) noexcept;

/// What one observation changed.
struct LadderChange {
  DegradeLevel from = DegradeLevel::kNormal;
  DegradeLevel to = DegradeLevel::kNormal;
  bool deadline_missed = false;
  [[nodiscard]] bool changed() const noexcept { return from != to; }
};

class DegradationLadder {
 public:
  explicit DegradationLadder(const SchedulerConfig& config) : config_(config) {}

  /// One payload is in the tree database after `latency_s`.
  LadderChange observe(double latency_s) noexcept;

  [[nodiscard]] DegradeLevel level() const noexcept { return level_; }
  /// How often each level was entered from below (index = level; [0] unused).
  [[nodiscard]] const std::array<std::uint64_t, kDegradeLevels>& steps_up() const noexcept {
    return steps_up_;
  }
  /// How often each level was left downwards (index = the level left).
  [[nodiscard]] const std::array<std::uint64_t, kDegradeLevels>& steps_down() const noexcept {
    return steps_down_;
  }
  [[nodiscard]] std::uint64_t deadline_misses() const noexcept { return misses_; }
  [[nodiscard]] std::uint64_t observations() const noexcept { return observations_; }
  [[nodiscard]] DegradeLevel highest_level() const noexcept { return highest_; }

  [[nodiscard]] bool defer_reconstructions() const noexcept {
    return level_ >= DegradeLevel::kDeferReconstructions;
  }
  [[nodiscard]] bool fewer_rht_iterations() const noexcept {
    return level_ >= DegradeLevel::kFewerRhtIterations;
  }
  [[nodiscard]] bool skip_canopy_hulls() const noexcept {
    return level_ >= DegradeLevel::kSkipCanopyHulls;
  }
  [[nodiscard]] bool drop_oldest_payload() const noexcept {
    return level_ >= DegradeLevel::kDropOldestPayload;
  }

 private:
  SchedulerConfig config_;
  DegradeLevel level_ = DegradeLevel::kNormal;
  DegradeLevel highest_ = DegradeLevel::kNormal;
  std::array<std::uint64_t, kDegradeLevels> steps_up_{};
  std::array<std::uint64_t, kDegradeLevels> steps_down_{};
  std::uint64_t misses_ = 0;
  std::uint64_t observations_ = 0;
};

}  // namespace sylva::rt
