// What sylva does with its GPIO lines, independent of the back-end:
//  - StatusLed: one blink pattern per pipeline state, driven from any clock; the line is written
//    only when the pattern changes level.
//  - Debouncer / StartStopButton: a press counts once the line has held its new level for the
//    debounce time (contact bounce shorter than that is ignored and counted); each press toggles
//    start / stop.
//  - PpsClock: PPS edge stamps -> the offset of the stamping clock from the pulse's whole seconds
//    and its rate error, robust to missed pulses and outliers.
// Pure (the Gpio is passed in), no allocation.
#pragma once

#include <cstdint>
#include <optional>

#include "drivers/hal/gpio.hpp"

namespace sylva::gpio {

enum class PipelineState : std::uint8_t {
  kStarting,
  kIdle,
  kRunning,
  kDegraded,
  kFault,
  kStopping
};
const char* to_string(PipelineState state);

/// The pattern of a state: on for `on_ns` at the start of each `period_ns`, `pulses` times
/// (pulses separated by on_ns off), then off to the end of the period.
struct LedPattern {
  StampNs period_ns = 1'000'000'000;
  StampNs on_ns = 0;
  std::uint32_t pulses = 1;
};

/// starting: fast blink 5 Hz; idle: 1 short flash per 2 s; running: steady on; degraded: double
/// flash per second; fault: very fast 10 Hz; stopping: slow blink 1 Hz.
LedPattern led_pattern(PipelineState state);
/// Whether the LED is lit at `now_ns` in `state` (the pattern's phase runs from `since_ns`).
bool led_lit(PipelineState state, StampNs since_ns, StampNs now_ns);

class StatusLed {
 public:
  explicit StatusLed(std::uint32_t line) : line_(line) {}
  /// Moves to `state` (restarting the pattern on a change) and updates the line if needed.
  Status update(hal::Gpio& gpio, PipelineState state, StampNs now_ns);
  [[nodiscard]] std::uint64_t writes() const { return writes_; }

 private:
  std::uint32_t line_;
  bool have_state_ = false;
  PipelineState state_ = PipelineState::kStarting;
  StampNs since_ns_ = 0;
  bool written_ = false;
  bool have_written_ = false;
  std::uint64_t writes_ = 0;
};

/// A debounced logical level from edge events.
class Debouncer {
 public:
  explicit Debouncer(StampNs debounce_ns, bool initial = false)
      : debounce_ns_(debounce_ns), stable_(initial), raw_(initial) {}
  /// A raw edge: the line's new level at `stamp_ns`.
  void edge(bool level, StampNs stamp_ns);
  /// The debounced level at `now_ns`; returns the new level when it changed since the last call.
  std::optional<bool> poll(StampNs now_ns);
  [[nodiscard]] bool level() const { return stable_; }
  [[nodiscard]] std::uint64_t bounces() const { return bounces_; }

 private:
  StampNs debounce_ns_;
  bool stable_;
  bool raw_;
  StampNs raw_since_ns_ = 0;
  std::uint64_t bounces_ = 0;
};

enum class ButtonAction : std::uint8_t { kStart, kStop };

/// The mission button: each debounced press (active level) toggles start/stop.
class StartStopButton {
 public:
  StartStopButton(std::uint32_t line, StampNs debounce_ns) : line_(line), debouncer_(debounce_ns) {}
  /// Feeds an event (others' lines are ignored).
  void on_event(const hal::GpioEvent& event);
  /// The action of a press completed by `now_ns`, if any.
  std::optional<ButtonAction> poll(StampNs now_ns);
  [[nodiscard]] bool running() const { return running_; }
  [[nodiscard]] std::uint64_t presses() const { return presses_; }
  [[nodiscard]] std::uint64_t bounces() const { return debouncer_.bounces(); }

 private:
  std::uint32_t line_;
  Debouncer debouncer_;
  bool running_ = false;
  std::uint64_t presses_ = 0;
};

struct PpsEstimate {
  bool locked = false;     ///< enough consistent pulses
  double offset_ns = 0.0;  ///< stamping clock minus the pulse's whole second
  double rate_ppm = 0.0;   ///< stamping clock runs this much fast (+) or slow (-)
};

/// The offset of a clock from PPS whole seconds. The first pulse fixes which second is which
/// (the stamp rounded to the nearest second); later pulses must land near whole seconds from
/// it: a pulse more than `outlier_ns` from the prediction is counted and ignored, a gap of more
/// than one second counts the missed pulses. Offset and rate are exponentially smoothed.
class PpsClock {
 public:
  explicit PpsClock(StampNs outlier_ns = 1'000'000, double smoothing = 0.2,
                    std::uint32_t lock_after = 4)
      : outlier_ns_(outlier_ns), smoothing_(smoothing), lock_after_(lock_after) {}
  /// A rising edge of the PPS line.
  void pulse(StampNs stamp_ns);
  [[nodiscard]] const PpsEstimate& estimate() const { return estimate_; }
  /// Converts a stamp of the stamping clock to PPS time (whole seconds of the pulse train).
  [[nodiscard]] StampNs to_pps_time(StampNs stamp_ns) const;
  [[nodiscard]] std::uint64_t pulses() const { return pulses_; }
  [[nodiscard]] std::uint64_t outliers() const { return outliers_; }
  [[nodiscard]] std::uint64_t missed() const { return missed_; }

 private:
  StampNs outlier_ns_;
  double smoothing_;
  std::uint32_t lock_after_;
  bool started_ = false;
  StampNs last_stamp_ns_ = 0;
  StampNs first_second_ns_ = 0;  ///< PPS time of the first pulse
  std::int64_t seconds_ = 0;     ///< pulses' whole seconds since the first
  std::uint32_t consistent_ = 0;
  std::uint64_t pulses_ = 0, outliers_ = 0, missed_ = 0;
  PpsEstimate estimate_;
};

}  // namespace sylva::gpio
