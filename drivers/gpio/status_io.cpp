// LED patterns, button debouncing and the PPS clock estimate: see status_io.hpp.
#include "drivers/gpio/status_io.hpp"

#include <cmath>
#include <cstdlib>

namespace sylva::gpio {

const char* to_string(PipelineState state) {
  switch (state) {
    case PipelineState::kStarting:
      return "starting";
    case PipelineState::kIdle:
      return "idle";
    case PipelineState::kRunning:
      return "running";
    case PipelineState::kDegraded:
      return "degraded";
    case PipelineState::kFault:
      return "fault";
    case PipelineState::kStopping:
      return "stopping";
  }
  return "?";
}

LedPattern led_pattern(PipelineState state) {
  constexpr StampNs kMs = 1'000'000;
  switch (state) {
    case PipelineState::kStarting:
      return {200 * kMs, 100 * kMs, 1};
    case PipelineState::kIdle:
      return {2000 * kMs, 100 * kMs, 1};
    case PipelineState::kRunning:
      return {1000 * kMs, 1000 * kMs, 1};
    case PipelineState::kDegraded:
      return {1000 * kMs, 100 * kMs, 2};
    case PipelineState::kFault:
      return {100 * kMs, 50 * kMs, 1};
    case PipelineState::kStopping:
      return {1000 * kMs, 500 * kMs, 1};
  }
  return {};
}

bool led_lit(PipelineState state, StampNs since_ns, StampNs now_ns) {
  const LedPattern p = led_pattern(state);
  const StampNs elapsed = now_ns >= since_ns ? now_ns - since_ns : 0;
  const StampNs phase = elapsed % p.period_ns;
  if (p.on_ns >= p.period_ns) return true;
  // Pulse k is lit during [2k on, (2k + 1) on).
  const StampNs slot = phase / p.on_ns;
  return slot % 2 == 0 && slot / 2 < static_cast<StampNs>(p.pulses);
}

Status StatusLed::update(hal::Gpio& gpio, PipelineState state, StampNs now_ns) {
  if (!have_state_ || state != state_) {
    have_state_ = true;
    state_ = state;
    since_ns_ = now_ns;
  }
  const bool lit = led_lit(state_, since_ns_, now_ns);
  if (have_written_ && lit == written_) return ok_status();
  if (Status s = gpio.set_output(line_, lit); !s) return s;
  written_ = lit;
  have_written_ = true;
  ++writes_;
  return ok_status();
}

void Debouncer::edge(bool level, StampNs stamp_ns) {
  if (level == raw_) return;
  // Leaving a level that never became the debounced one: contact bounce.
  if (raw_ != stable_) ++bounces_;
  raw_ = level;
  raw_since_ns_ = stamp_ns;
}

std::optional<bool> Debouncer::poll(StampNs now_ns) {
  if (raw_ != stable_ && now_ns - raw_since_ns_ >= debounce_ns_) {
    stable_ = raw_;
    return stable_;
  }
  return std::nullopt;
}

void StartStopButton::on_event(const hal::GpioEvent& event) {
  if (event.line != line_) return;
  debouncer_.edge(event.edge == hal::Edge::kRising, event.stamp_ns);
}

std::optional<ButtonAction> StartStopButton::poll(StampNs now_ns) {
  const auto changed = debouncer_.poll(now_ns);
  if (!changed || !*changed) return std::nullopt;  // only presses (logical high) act
  ++presses_;
  running_ = !running_;
  return running_ ? ButtonAction::kStart : ButtonAction::kStop;
}

void PpsClock::pulse(StampNs stamp_ns) {
  constexpr double kSecondNs = 1e9;
  ++pulses_;
  if (!started_) {
    started_ = true;
    first_second_ns_ =
        static_cast<StampNs>(std::llround(static_cast<double>(stamp_ns) / kSecondNs)) *
        1'000'000'000;
    seconds_ = 0;
    last_stamp_ns_ = stamp_ns;
    estimate_.offset_ns = static_cast<double>(stamp_ns - first_second_ns_);
    consistent_ = 1;
    return;
  }
  const double elapsed = static_cast<double>(stamp_ns - last_stamp_ns_);
  const double rate = 1.0 + estimate_.rate_ppm * 1e-6;
  const auto n = static_cast<std::int64_t>(std::llround(elapsed / (kSecondNs * rate)));
  const double residual = elapsed - static_cast<double>(n) * kSecondNs * rate;
  if (n < 1 || std::abs(residual) > static_cast<double>(outlier_ns_)) {
    ++outliers_;  // a glitch between pulses, or a pulse far from a whole second
    return;
  }
  missed_ += static_cast<std::uint64_t>(n - 1);
  seconds_ += n;
  const double measured_rate_ppm = (elapsed / static_cast<double>(n) - kSecondNs) / kSecondNs * 1e6;
  const double measured_offset =
      static_cast<double>(stamp_ns - first_second_ns_) - static_cast<double>(seconds_) * kSecondNs;
  if (consistent_ == 1) {
    estimate_.rate_ppm = measured_rate_ppm;
    estimate_.offset_ns = measured_offset;
  } else {
    // Alpha-beta filter: predict the offset with the rate, correct both towards the measurement.
    const double predicted = estimate_.offset_ns + estimate_.rate_ppm * 1e-6 * elapsed;
    estimate_.offset_ns = predicted + smoothing_ * (measured_offset - predicted);
    estimate_.rate_ppm += smoothing_ * (measured_rate_ppm - estimate_.rate_ppm);
  }
  last_stamp_ns_ = stamp_ns;
  if (++consistent_ >= lock_after_) estimate_.locked = true;
}

StampNs PpsClock::to_pps_time(StampNs stamp_ns) const {
  const double since_pulse = static_cast<double>(stamp_ns - last_stamp_ns_);
  const double correction = estimate_.offset_ns + estimate_.rate_ppm * 1e-6 * since_pulse;
  return stamp_ns - static_cast<StampNs>(std::llround(correction));
}

}  // namespace sylva::gpio
