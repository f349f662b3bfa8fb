// A fake hal::Gpio for tests: outputs are recorded (with the stamp a test sets), inputs are levels
// a test changes, each change queueing the edge event a real chip would report.
#pragma once

#include <array>
#include <deque>
#include <vector>

#include "drivers/hal/gpio.hpp"

namespace sylva::gpio {

class FakeGpio final : public hal::Gpio {
 public:
  static constexpr std::uint32_t kLines = 64;

  struct OutputChange {
    std::uint32_t line;
    bool value;
    StampNs stamp_ns;
  };

  Status set_output(std::uint32_t line, bool value) override {
    if (line >= kLines)
      return fail(ErrorCode::kInvalidArgument, "fake gpio: no line " + std::to_string(line));
    level_[line] = value;
    changes_.push_back({line, value, now_ns_});
    return ok_status();
  }
  Result<bool> read(std::uint32_t line) override {
    if (line >= kLines)
      return fail(ErrorCode::kInvalidArgument, "fake gpio: no line " + std::to_string(line));
    return level_[line];
  }
  Result<std::size_t> wait_events(std::span<hal::GpioEvent> out, int /*timeout_ms*/) override {
    std::size_t n = 0;
    while (n < out.size() && !events_.empty()) {
      out[n++] = events_.front();
      events_.pop_front();
    }
    return n;
  }

  /// Sets an input's level at `stamp_ns`, queueing an edge event when it changes.
  void drive_input(std::uint32_t line, bool value, StampNs stamp_ns) {
    if (level_[line] == value) return;
    level_[line] = value;
    events_.push_back({line, value ? hal::Edge::kRising : hal::Edge::kFalling, stamp_ns});
  }
  /// The stamp recorded with output changes.
  void set_now(StampNs now_ns) { now_ns_ = now_ns; }
  [[nodiscard]] const std::vector<OutputChange>& output_changes() const { return changes_; }
  [[nodiscard]] bool level(std::uint32_t line) const { return level_[line]; }

 private:
  std::array<bool, kLines> level_{};
  std::deque<hal::GpioEvent> events_;
  std::vector<OutputChange> changes_;
  StampNs now_ns_ = 0;
};

}  // namespace sylva::gpio
