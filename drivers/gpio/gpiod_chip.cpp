// libgpiod 1.6 back-end: see gpiod_chip.hpp. The only file that includes gpiod.h.
#include "drivers/gpio/gpiod_chip.hpp"

#include <gpiod.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

namespace sylva::gpio {

struct GpiodChip::Impl {
  gpiod_chip* chip = nullptr;
  std::vector<std::pair<std::uint32_t, gpiod_line*>> outputs;
  std::vector<std::pair<std::uint32_t, gpiod_line*>> inputs;
  ~Impl() {
    for (auto& [n, l] : outputs) gpiod_line_release(l);
    for (auto& [n, l] : inputs) gpiod_line_release(l);
    if (chip != nullptr) gpiod_chip_close(chip);
  }
};

namespace {
std::string err() { return std::strerror(errno); }
}  // namespace

GpiodChip::GpiodChip(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
GpiodChip::~GpiodChip() = default;

Result<std::unique_ptr<GpiodChip>> GpiodChip::open(const std::string& chip_name,
                                                   const GpiodLines& lines) {
  auto impl = std::make_unique<Impl>();
  impl->chip = gpiod_chip_open_lookup(chip_name.c_str());
  if (impl->chip == nullptr) {
    return fail(ErrorCode::kIo, "gpio " + chip_name + ": cannot open: " + err());
  }
  const unsigned count = gpiod_chip_num_lines(impl->chip);
  auto get = [&](std::uint32_t n) -> Result<gpiod_line*> {
    if (n >= count) {
      return fail(ErrorCode::kInvalidArgument, "gpio " + chip_name + ": line " + std::to_string(n) +
                                                   ": the chip has " + std::to_string(count) +
                                                   " lines");
    }
    gpiod_line* l = gpiod_chip_get_line(impl->chip, n);
    if (l == nullptr)
      return fail(ErrorCode::kIo,
                  "gpio " + chip_name + ": line " + std::to_string(n) + ": " + err());
    return l;
  };
  for (const std::uint32_t n : lines.outputs) {
    auto l = get(n);
    if (!l) return std::move(l).error();
    gpiod_line_request_config config{};
    config.consumer = "sylva";
    config.request_type = GPIOD_LINE_REQUEST_DIRECTION_OUTPUT;
    config.flags = lines.outputs_active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
    if (gpiod_line_request(*l, &config, 0) != 0) {
      return fail(ErrorCode::kIo, "gpio " + chip_name + ": line " + std::to_string(n) +
                                      ": request as output: " + err());
    }
    impl->outputs.emplace_back(n, *l);
  }
  for (const std::uint32_t n : lines.edge_inputs) {
    auto l = get(n);
    if (!l) return std::move(l).error();
    gpiod_line_request_config config{};
    config.consumer = "sylva";
    config.request_type = GPIOD_LINE_REQUEST_EVENT_BOTH_EDGES;
    config.flags = lines.inputs_active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
    if (gpiod_line_request(*l, &config, 0) != 0) {
      return fail(ErrorCode::kIo, "gpio " + chip_name + ": line " + std::to_string(n) +
                                      ": request edge events: " + err());
    }
    impl->inputs.emplace_back(n, *l);
  }
  auto chip = std::unique_ptr<GpiodChip>(new GpiodChip(std::move(impl)));
  chip->line_count_ = count;
  chip->name_ = chip_name;
  return chip;
}

Status GpiodChip::set_output(std::uint32_t line, bool value) {
  for (auto& [n, l] : impl_->outputs) {
    if (n != line) continue;
    if (gpiod_line_set_value(l, value ? 1 : 0) != 0) {
      return fail(ErrorCode::kIo,
                  "gpio " + name_ + ": line " + std::to_string(line) + ": set: " + err());
    }
    return ok_status();
  }
  return fail(ErrorCode::kInvalidArgument,
              "gpio " + name_ + ": line " + std::to_string(line) + " is not an output");
}

Result<bool> GpiodChip::read(std::uint32_t line) {
  for (auto* group : {&impl_->outputs, &impl_->inputs}) {
    for (auto& [n, l] : *group) {
      if (n != line) continue;
      const int v = gpiod_line_get_value(l);
      if (v < 0)
        return fail(ErrorCode::kIo,
                    "gpio " + name_ + ": line " + std::to_string(line) + ": read: " + err());
      return v != 0;
    }
  }
  return fail(ErrorCode::kInvalidArgument,
              "gpio " + name_ + ": line " + std::to_string(line) + " is not requested");
}

Result<std::size_t> GpiodChip::wait_events(std::span<hal::GpioEvent> out, int timeout_ms) {
  std::size_t n = 0;
  if (impl_->inputs.empty() || out.empty()) return n;
  gpiod_line_bulk lines;
  gpiod_line_bulk_init(&lines);
  for (auto& [number, l] : impl_->inputs) gpiod_line_bulk_add(&lines, l);
  const timespec wait{timeout_ms / 1000, static_cast<long>(timeout_ms % 1000) * 1'000'000};
  gpiod_line_bulk ready;
  gpiod_line_bulk_init(&ready);
  const int rc = gpiod_line_event_wait_bulk(&lines, &wait, &ready);
  if (rc < 0) return fail(ErrorCode::kIo, "gpio " + name_ + ": wait for events: " + err());
  if (rc == 0) return n;
  for (unsigned i = 0; i < gpiod_line_bulk_num_lines(&ready) && n < out.size(); ++i) {
    gpiod_line* l = gpiod_line_bulk_get_line(&ready, i);
    const auto line = static_cast<std::uint32_t>(gpiod_line_offset(l));
    gpiod_line_event e{};
    if (gpiod_line_event_read(l, &e) != 0) {
      return fail(ErrorCode::kIo,
                  "gpio " + name_ + ": line " + std::to_string(line) + ": read event: " + err());
    }
    out[n++] = hal::GpioEvent{
        line,
        e.event_type == GPIOD_LINE_EVENT_RISING_EDGE ? hal::Edge::kRising : hal::Edge::kFalling,
        static_cast<StampNs>(e.ts.tv_sec) * 1'000'000'000 + e.ts.tv_nsec};
  }
  return n;
}

std::vector<std::string> gpio_chips_present() {
  std::vector<std::string> chips;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/dev", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("gpiochip", 0) == 0) chips.push_back(entry.path().string());
  }
  std::sort(chips.begin(), chips.end());
  return chips;
}

}  // namespace sylva::gpio
