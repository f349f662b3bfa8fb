// hal::Gpio: a few GPIO lines of the robot computer - outputs (the status LED) and edge-event
// inputs (the start/stop button, a PPS pulse) - behind one interface, so the LED patterns, the
// button debouncing and the PPS clock estimate are tested with a fake (drivers/gpio/fake_gpio.hpp)
// and run on libgpiod (drivers/gpio/gpiod_chip.hpp). Virtual per call; called per event or per
// LED change, never per point.
#pragma once

#include <cstdint>
#include <span>

#include "core/base/result.hpp"
#include "core/base/types.hpp"

namespace sylva::hal {

enum class Edge : std::uint8_t { kRising, kFalling };

/// One edge on an input line. `stamp_ns`: the kernel's event time (CLOCK_MONOTONIC for libgpiod
/// 1.6 on current kernels), or the fake's.
struct GpioEvent {
  std::uint32_t line = 0;
  Edge edge = Edge::kRising;
  StampNs stamp_ns = 0;
};

class Gpio {
 public:
  virtual ~Gpio() = default;
  /// Drives an output line (logical value: active-low is the back-end's business).
  virtual Status set_output(std::uint32_t line, bool value) = 0;
  /// Reads a line's logical value.
  virtual Result<bool> read(std::uint32_t line) = 0;
  /// Waits up to `timeout_ms` (0 = do not wait) for edge events on the input lines and writes
  /// them, oldest first; returns how many. No allocation.
  virtual Result<std::size_t> wait_events(std::span<GpioEvent> out, int timeout_ms) = 0;
};

}  // namespace sylva::hal
