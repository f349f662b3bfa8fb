// LatencyRecorder: samples of one stage's duration in a buffer sized at start-up, percentiles at
// the end. record() never allocates: beyond the capacity samples are counted (and still enter
// max and mean) but not kept, so the percentiles then describe the first `capacity` samples.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace sylva::rt {

struct LatencySummary {
  std::uint64_t count = 0;
  double p50_ms = 0.0;
  double p95_ms = 0.0;
  double p99_ms = 0.0;
  double max_ms = 0.0;
  double mean_ms = 0.0;
};

class LatencyRecorder {
 public:
  explicit LatencyRecorder(std::size_t capacity = 0) { samples_.reserve(capacity); }
  void reserve(std::size_t capacity) { samples_.reserve(capacity); }

  /// One sample (milliseconds). Single-threaded: one recorder per stage thread.
  void record(double ms) noexcept {
    ++count_;
    sum_ms_ += ms;
    max_ms_ = std::max(max_ms_, ms);
    if (samples_.size() < samples_.capacity()) samples_.push_back(ms);
  }

  /// Percentiles (nearest rank) of the kept samples; sorts a copy (call at the end).
  [[nodiscard]] LatencySummary summary() const {
    LatencySummary s;
    s.count = count_;
    s.max_ms = max_ms_;
    s.mean_ms = count_ > 0 ? sum_ms_ / static_cast<double>(count_) : 0.0;
    if (samples_.empty()) return s;
    std::vector<double> sorted = samples_;
    std::sort(sorted.begin(), sorted.end());
    const auto at = [&](double q) {
      const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(sorted.size())));
      return sorted[std::min(sorted.size() - 1, rank == 0 ? 0 : rank - 1)];
    };
    s.p50_ms = at(0.50);
    s.p95_ms = at(0.95);
    s.p99_ms = at(0.99);
    return s;
  }

 private:
  std::vector<double> samples_;
  std::uint64_t count_ = 0;
  double sum_ms_ = 0.0;
  double max_ms_ = 0.0;
};

}  // namespace sylva::rt
