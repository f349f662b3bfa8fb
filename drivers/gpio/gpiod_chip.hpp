// The libgpiod (1.6, as Debian 12 ships it) back-end of hal::Gpio: output lines (the LED) and
// both-edge event lines (button, PPS) requested on one chip under the consumer name "sylva".
// gpiod_chip.cpp is the only file that includes gpiod.h.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "drivers/hal/gpio.hpp"

namespace sylva::gpio {

struct GpiodLines {
  std::vector<std::uint32_t> outputs;
  std::vector<std::uint32_t> edge_inputs;
  bool outputs_active_low = false;
  bool inputs_active_low = false;
};

class GpiodChip final : public hal::Gpio {
 public:
  /// Opens `chip` ("gpiochip0", "/dev/gpiochip0" or a label) and requests the lines.
  static Result<std::unique_ptr<GpiodChip>> open(const std::string& chip, const GpiodLines& lines);
  ~GpiodChip() override;
  GpiodChip(const GpiodChip&) = delete;
  GpiodChip& operator=(const GpiodChip&) = delete;

  Status set_output(std::uint32_t line, bool value) override;
  Result<bool> read(std::uint32_t line) override;
  Result<std::size_t> wait_events(std::span<hal::GpioEvent> out, int timeout_ms) override;

  /// Lines of the chip (for messages and the hardware test).
  [[nodiscard]] std::uint32_t line_count() const { return line_count_; }
  [[nodiscard]] const std::string& name() const { return name_; }

 private:
  struct Impl;
  explicit GpiodChip(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  std::uint32_t line_count_ = 0;
  std::string name_;
};

/// Paths of the GPIO character devices present (/dev/gpiochip*), sorted.
std::vector<std::string> gpio_chips_present();

}  // namespace sylva::gpio
