// GPIO behaviour on the fake back-end: LED patterns per pipeline state (only level changes are
// written), the debounced start/stop button, the PPS clock estimate; and libgpiod against a real
// chip, skipped when /dev/gpiochip* is absent.
#include <gtest/gtest.h>

#include <random>

#include "drivers/gpio/fake_gpio.hpp"
#include "drivers/gpio/gpiod_chip.hpp"
#include "drivers/gpio/status_io.hpp"

namespace sylva::gpio {
namespace {

constexpr StampNs kMs = 1'000'000;

TEST(StatusLed, PatternsPerStateAndOnlyChangesAreWritten) {
  FakeGpio gpio;
  StatusLed led(3);
  // Running: steady on -> one write in 3 s of 10 ms updates.
  for (StampNs t = 0; t < 3000 * kMs; t += 10 * kMs)
    ASSERT_TRUE(led.update(gpio, PipelineState::kRunning, t));
  EXPECT_EQ(led.writes(), 1u);
  EXPECT_TRUE(gpio.level(3));
  // Degraded: a double flash a second, 4 level changes a second; it starts lit, as running left
  // the LED, so 2 s take 7 writes.
  const std::uint64_t before = led.writes();
  for (StampNs t = 3000 * kMs; t < 5000 * kMs; t += 10 * kMs)
    ASSERT_TRUE(led.update(gpio, PipelineState::kDegraded, t));
  EXPECT_EQ(led.writes() - before, 7u);
  // Fault: 10 Hz -> 20 changes a second.
  const std::uint64_t before_fault = led.writes();
  for (StampNs t = 5000 * kMs; t < 6000 * kMs; t += 5 * kMs)
    ASSERT_TRUE(led.update(gpio, PipelineState::kFault, t));
  EXPECT_EQ(led.writes() - before_fault, 20u);
  // The patterns differ from each other at some instant of a 2 s window (distinguishable).
  const PipelineState all[] = {PipelineState::kStarting, PipelineState::kIdle,
                               PipelineState::kRunning,  PipelineState::kDegraded,
                               PipelineState::kFault,    PipelineState::kStopping};
  for (const auto a : all) {
    for (const auto b : all) {
      if (a == b) continue;
      bool differ = false;
      for (StampNs t = 0; t < 2000 * kMs && !differ; t += 10 * kMs)
        differ = led_lit(a, 0, t) != led_lit(b, 0, t);
      EXPECT_TRUE(differ) << to_string(a) << " vs " << to_string(b);
    }
  }
}

TEST(StartStopButton, DebouncedPressesToggleAndBouncesAreIgnored) {
  FakeGpio gpio;
  StartStopButton button(5, 50 * kMs);
  std::array<hal::GpioEvent, 16> events{};
  std::vector<ButtonAction> actions;
  auto run_until = [&](StampNs end, StampNs step) {
    for (StampNs t = end - 200 * kMs; t <= end; t += step) {
      auto n = gpio.wait_events(events, 0);
      for (std::size_t i = 0; i < *n; ++i) button.on_event(events[i]);
      if (auto a = button.poll(t)) actions.push_back(*a);
    }
  };
  // A press with 3 ms of contact bounce, held 300 ms, released with bounce.
  StampNs t = 1000 * kMs;
  for (int i = 0; i < 3; ++i) {
    gpio.drive_input(5, true, t + i * 2 * kMs);
    gpio.drive_input(5, false, t + i * 2 * kMs + kMs);
  }
  gpio.drive_input(5, true, t + 6 * kMs);
  run_until(t + 300 * kMs, kMs);
  ASSERT_EQ(actions.size(), 1u);
  EXPECT_EQ(actions[0], ButtonAction::kStart);
  EXPECT_TRUE(button.running());
  gpio.drive_input(5, false, t + 300 * kMs);
  gpio.drive_input(5, true, t + 301 * kMs);  // release bounce
  gpio.drive_input(5, false, t + 302 * kMs);
  run_until(t + 600 * kMs, kMs);
  EXPECT_EQ(actions.size(), 1u);  // a release is no action
  // A 20 ms glitch (shorter than the debounce time) is no press.
  gpio.drive_input(5, true, t + 700 * kMs);
  gpio.drive_input(5, false, t + 720 * kMs);
  run_until(t + 900 * kMs, kMs);
  EXPECT_EQ(actions.size(), 1u);
  // The second real press stops.
  gpio.drive_input(5, true, t + 1000 * kMs);
  run_until(t + 1200 * kMs, kMs);
  ASSERT_EQ(actions.size(), 2u);
  EXPECT_EQ(actions[1], ButtonAction::kStop);
  EXPECT_EQ(button.presses(), 2u);
  EXPECT_GE(button.bounces(), 4u);
}

TEST(PpsClock, OffsetAndRateFromPulsesWithJitterGapsAndGlitches) {
  // The stamping clock is 2.5 ms ahead of the pulses' whole seconds and runs 20 ppm fast.
  constexpr double kOffsetNs = 2.5e6, kRatePpm = 20.0;
  std::mt19937 rng(7);
  std::normal_distribution<double> jitter(0.0, 2000.0);  // 2 us
  PpsClock pps;
  const StampNs base = 1'700'000'000'000'000'000;
  auto stamp_of = [&](int second) {
    const double true_ns = static_cast<double>(second) * 1e9;
    return base + static_cast<StampNs>(kOffsetNs + true_ns * (1.0 + kRatePpm * 1e-6) + jitter(rng));
  };
  for (int s = 0; s < 60; ++s) {
    if (s == 20 || s == 21) continue;  // two missed pulses
    pps.pulse(stamp_of(s));
    if (s == 30) pps.pulse(stamp_of(s) + 400 * kMs);  // a glitch between pulses
  }
  const PpsEstimate& e = pps.estimate();
  EXPECT_TRUE(e.locked);
  EXPECT_EQ(pps.missed(), 2u);
  EXPECT_EQ(pps.outliers(), 1u);
  EXPECT_EQ(pps.pulses(), 59u);
  EXPECT_NEAR(e.rate_ppm, kRatePpm, 2.0);
  // At the last pulse the stamping clock is kOffset + 59 s x 20 ppm ahead.
  const double expected_offset = kOffsetNs + 59e9 * kRatePpm * 1e-6;
  EXPECT_NEAR(e.offset_ns, expected_offset, 10'000.0);
  // A stamp half a second after the last pulse maps to 59.5 s of PPS time (within 20 us).
  const StampNs probe = stamp_of(59) + static_cast<StampNs>(0.5e9 * (1.0 + kRatePpm * 1e-6));
  EXPECT_NEAR(static_cast<double>(pps.to_pps_time(probe) - base), 59.5e9, 20'000.0);
}

TEST(GpiodChip, RealChipWhenPresent) {
  const auto chips = gpio_chips_present();
  if (chips.empty()) GTEST_SKIP() << "needs a GPIO chip (/dev/gpiochip*): none present";
  auto chip = GpiodChip::open(chips.front(), GpiodLines{});
  ASSERT_TRUE(chip) << chip.error().describe();
  EXPECT_GT((*chip)->line_count(), 0u);
  std::array<hal::GpioEvent, 4> events{};
  auto n = (*chip)->wait_events(events, 0);
  ASSERT_TRUE(n);
  EXPECT_EQ(*n, 0u);
  auto bad = GpiodChip::open(chips.front(), GpiodLines{{(*chip)->line_count() + 5}, {}});
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().describe().find("lines"), std::string::npos);
}

TEST(GpiodChip, MissingChipIsAClearError) {
  auto chip = GpiodChip::open("no_such_gpiochip_sylva", GpiodLines{});
  ASSERT_FALSE(chip);
  EXPECT_NE(chip.error().describe().find("no_such_gpiochip_sylva"), std::string::npos);
}

}  // namespace
}  // namespace sylva::gpio
