// Peripherals: the robot base's CAN bus and the GPIO lines, owned by the daemon (`sylva run`) and
// polled from its supervisor loop, never blocking (every receive and wait has timeout 0), never
// touching the ingest or mission threads (it reads Runtime::status() and may ask request_stop()).
//
// CAN ([can], docs/DRIVERS.md "The daemon's CAN bus and GPIO"): can.interface names the back-end:
//   "can0"                 SocketCAN (SocketCanBus::open)
//   "unix:/path/can.sock"  a Unix SOCK_SEQPACKET socket the daemon listens on, one struct can_frame
//                          per datagram (tests and hardware-in-the-loop: `sylva replay
//                          --can-unix`); one peer at a time, a new one accepted when the last has
//                          closed
//   "candump:/path/x.log"  a `candump -l` log replayed at its recorded timing (CandumpReplayBus)
//   ""                     no CAN
// Each poll receives what arrived, maps it (CanMapping) and counts it (frames, mapped, unmapped,
// remote, error frames by class, bus-off), watches the robot base's heartbeat (a loss warns once
// and counts), and sends sylva's status frame every can.status_period_s.
//
// GPIO ([gpio]): gpio.chip "" = no GPIO. The LED shows the pipeline state (gpio::led_pattern), a
// debounced button press stops the mission (request_stop(): the same path as SIGTERM), PPS rising
// edges feed the clock-offset estimate (gpio::PpsClock).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "core/base/result.hpp"
#include "drivers/can/can_mapping.hpp"
#include "drivers/can/socketcan.hpp"
#include "drivers/drivers_config.hpp"
#include "drivers/gpio/status_io.hpp"
#include "drivers/hal/can_bus.hpp"
#include "drivers/hal/clock.hpp"
#include "drivers/hal/gpio.hpp"
#include "rt/pipeline/runtime.hpp"

namespace sylva {

/// The daemon's state as the peripherals see it, gathered by the caller each poll.
struct PeripheralInputs {
  bool running = false;   ///< the runtime's threads have started
  bool stopping = false;  ///< a stop was requested (signal or button) or the sources ended
  std::uint64_t packets = 0;
  std::uint64_t payloads = 0;
  std::uint64_t deadline_misses = 0;
  std::uint32_t trees_reconstructed = 0;
  bool degraded = false;  ///< the scheduler's ladder is above normal
};

struct PeripheralCounters {
  can::CanCounters can;            ///< frames received, error frames by class (any back-end)
  std::uint64_t mapped = 0;        ///< data frames that updated a robot signal
  std::uint64_t unmapped = 0;      ///< data frames no signal maps
  std::uint64_t short_frames = 0;  ///< a mapped id too short for its signal
  std::uint64_t remote = 0;        ///< remote (RTR) frames (ignored)
  std::uint64_t heartbeat_losses = 0;
  std::uint64_t status_sent = 0;
  std::uint64_t status_failures = 0;  ///< the bus refused the status frame (full, bus-off)
  std::uint64_t receive_errors = 0;
  std::uint64_t peers = 0;  ///< unix: connections accepted
  std::uint64_t button_presses = 0;
  std::uint64_t button_bounces = 0;
  std::uint64_t button_stops = 0;  ///< presses that stopped the mission
  std::uint64_t led_writes = 0;
  std::uint64_t gpio_errors = 0;
  std::uint64_t pps_pulses = 0;
  std::uint64_t pps_outliers = 0;
  std::uint64_t pps_missed = 0;
};

/// What a poll asks of the daemon.
struct PeripheralActions {
  bool stop = false;  ///< the mission button was pressed: request_stop()
};

class Peripherals {
 public:
  /// Opens what [can] and [gpio] name (nothing when both are empty). An error names the config
  /// key and the device (the daemon exits 2 on it, like a LiDAR bind error).
  static Result<std::unique_ptr<Peripherals>> open(const DriversConfig& config, hal::Clock& clock);
  /// From back-ends the caller made (tests): either may be null. Checks the signal specs.
  static Result<std::unique_ptr<Peripherals>> create(const DriversConfig& config,
                                                     std::unique_ptr<hal::CanBus> can,
                                                     std::unique_ptr<hal::Gpio> gpio,
                                                     hal::Clock& clock);
  ~Peripherals();
  Peripherals(const Peripherals&) = delete;
  Peripherals& operator=(const Peripherals&) = delete;

  /// Everything due now; returns at once.
  PeripheralActions poll(const PeripheralInputs& inputs);

  [[nodiscard]] bool has_can() const { return can_ != nullptr || listen_fd_ >= 0; }
  [[nodiscard]] bool has_gpio() const { return gpio_ != nullptr; }
  /// "can can0, gpio gpiochip0 (led 3, button 4, pps 5)", or "" without peripherals.
  [[nodiscard]] const std::string& description() const { return description_; }
  [[nodiscard]] const PeripheralCounters& counters() const { return counters_; }
  [[nodiscard]] const can::RobotStatus& robot() const { return robot_; }
  /// The state the LED shows and the status frame carries (its byte 0).
  [[nodiscard]] gpio::PipelineState state() const { return state_; }
  [[nodiscard]] bool heartbeat_alive() const { return heartbeat_alive_; }
  [[nodiscard]] bool bus_off() const { return bus_off_; }
  [[nodiscard]] const gpio::PpsEstimate& pps() const { return pps_.estimate(); }
  /// The last error of a receive, send or GPIO call ("" = none).
  [[nodiscard]] const std::string& last_error() const { return last_error_; }

 private:
  explicit Peripherals(hal::Clock& clock) : clock_(&clock) {}
  void poll_can(StampNs now_ns);
  void accept_peer();
  void poll_gpio(StampNs now_ns, const PeripheralInputs& inputs, PeripheralActions& actions);
  void note_error(const std::string& message);

  hal::Clock* clock_;
  CanConfig can_config_;
  GpioConfig gpio_config_;
  std::string description_;
  // CAN.
  std::unique_ptr<hal::CanBus> can_;
  can::SocketCanBus* socket_bus_ = nullptr;  ///< can_ when it is one (its bad-frame count)
  std::uint64_t closed_peer_bad_frames_ = 0;
  int listen_fd_ = -1;  ///< unix: the listening socket
  int peer_fd_ = -1;    ///< unix: the connected peer (owned by can_)
  std::string unix_path_;
  can::CanMapping mapping_;
  can::RobotStatus robot_;
  std::optional<can::StatusFrameSender> status_sender_;
  std::array<hal::CanFrame, 64> frames_{};
  bool bus_off_ = false;
  bool heartbeat_mapped_ = false;
  bool heartbeat_seen_ = false;  ///< a loss is counted only after the first heartbeat
  bool heartbeat_alive_ = false;
  StampNs last_heartbeat_ns_ = 0;  ///< on clock_, when the last heartbeat frame arrived
  // GPIO.
  std::unique_ptr<hal::Gpio> gpio_;
  std::optional<gpio::StatusLed> led_;
  std::optional<gpio::StartStopButton> button_;
  gpio::PpsClock pps_;
  std::array<hal::GpioEvent, 32> events_{};
  bool inputs_active_low_ = false;
  // State.
  gpio::PipelineState state_ = gpio::PipelineState::kStarting;
  StampNs idle_after_ns_ = 0;  ///< lidar.link_timeout_s
  std::uint64_t last_packets_ = 0;
  StampNs last_packet_change_ns_ = 0;
  PeripheralCounters counters_;
  std::string last_error_;
};

/// The pipeline state from the inputs and the peripherals' own view: starting until the threads
/// run; stopping once a stop is asked; fault while the CAN bus is off or the robot base's
/// heartbeat is lost; degraded while the scheduler sheds work; idle while no LiDAR packet has
/// arrived for lidar.link_timeout_s (`packets_stale`); running otherwise.
gpio::PipelineState pipeline_state(const PeripheralInputs& inputs, bool can_fault,
                                   bool packets_stale);

/// The inputs from a running Runtime (Runtime::status(), safe while the workers run); `stopping`:
/// the daemon has asked it to stop (a signal or the button).
PeripheralInputs peripheral_inputs(const Runtime& runtime, bool stopping);

/// The peripherals' counters after the run, like print_live_counters (stdout, "  WHO can: ...").
void print_peripheral_counters(const char* who, const Peripherals& peripherals);

}  // namespace sylva
