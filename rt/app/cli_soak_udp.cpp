// `sylva soak-udp`: the LiDAR socket driver's soak run. A sender thread encodes a sensor's packets
// (10 Hz, the real packet rate) and sends them over loopback UDP; the driver receives and decodes
// them; at the end every counter is printed (and written as JSON), and the run fails unless every
// packet sent was decoded, none lost, none dropped by the kernel.
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <thread>

#include "drivers/hal/steady_clock.hpp"
#include "drivers/lidar/lidar_udp.hpp"
#include "drivers/lidar/vlp16_encoder.hpp"
#include "drivers/lidar/xt32_encoder.hpp"
#include "rt/app/cli.hpp"

namespace sylva::cli {
namespace {

struct SoakArgs {
  std::string sensor = "xt32";
  std::string return_mode = "dual";
  double seconds = 10.0;
  std::string json;
};

int run_soak(const SoakArgs& args) {
  const bool xt32 = args.sensor == "xt32";
  const lidar::SensorModel model = xt32 ? lidar::xt32_nominal_model() : lidar::vlp16_model();
  const ReturnMode mode = args.return_mode == "strongest" ? ReturnMode::kStrongest
                          : args.return_mode == "last"    ? ReturnMode::kLast
                                                          : ReturnMode::kDual;
  hal::SteadyClock clock;
  lidar::LidarUdpOptions options;
  options.model = model;
  options.socket.bind_address = "127.0.0.1";
  options.socket.port = 0;
  auto driver = lidar::LidarUdpDriver::open(options, clock);
  if (!driver) {
    std::cerr << "sylva soak-udp: " << driver.error().describe() << "\n";
    return kExitFailure;
  }
  std::atomic<bool> done{false};
  std::atomic<std::uint64_t> sent{0};
  const std::uint16_t port = driver->port();
  std::thread sender([&] {
    auto out = net::UdpSender::open("127.0.0.1", port);
    if (!out) {
      std::cerr << "sylva soak-udp: " << out.error().describe() << "\n";
      done = true;
      return;
    }
    lidar::Xt32Encoder xt32_encoder(model, mode, 0);
    lidar::Vlp16Encoder vlp16_encoder(model, mode);
    lidar::LidarColumn column;
    for (std::uint32_t ch = 0; ch < model.channel_count; ch += 2) {
      column.range_m[ch][0] = 4.0f + 0.5f * static_cast<float>(ch);
      column.range_m[ch][1] = 6.0f + 0.5f * static_cast<float>(ch);
      column.intensity[ch][0] = 90;
      column.intensity[ch][1] = 40;
    }
    const StampNs wall0 = net::realtime_now_ns();
    const auto start = std::chrono::steady_clock::now();
    const auto total_columns =
        static_cast<std::int64_t>(args.seconds * 1e9 / static_cast<double>(model.column_period_ns));
    lidar::EncodedPacket packet;
    for (std::int64_t k = 0; k < total_columns; ++k) {
      column.stamp_ns = wall0 + k * model.column_period_ns;
      column.azimuth_deg = std::fmod(static_cast<double>(k) * model.azimuth_step_deg, 360.0);
      const bool full =
          xt32 ? xt32_encoder.push(column, packet) : vlp16_encoder.push(column, packet);
      if (!full) continue;
      // Send each packet when its last column has fired, as the sensor does.
      std::this_thread::sleep_until(start +
                                    std::chrono::nanoseconds((k + 1) * model.column_period_ns));
      const Status s = out->send(packet.bytes);
      if (!s) {
        std::cerr << "sylva soak-udp: " << s.error().describe() << "\n";
        break;
      }
      sent.fetch_add(1, std::memory_order_relaxed);
    }
    done = true;
  });
  std::uint64_t points = 0;
  auto next_report = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (;;) {
    auto got = driver->poll(
        100, [&](const lidar::PacketPoints& p, const net::Datagram&) { points += p.count; });
    if (!got) {
      std::cerr << "sylva soak-udp: " << got.error().describe() << "\n";
      break;
    }
    if (std::chrono::steady_clock::now() >= next_report) {
      next_report += std::chrono::seconds(60);
      std::cerr << "sylva soak-udp: " << driver->counters().packets << " packets, "
                << driver->counters().lost << " lost\n";
    }
    if (done.load() && *got == 0 && driver->counters().datagrams >= sent.load()) break;
  }
  sender.join();
  const lidar::LidarDriverCounters& c = driver->counters();
  const double rate = static_cast<double>(sent.load()) / args.seconds;
  std::cout << "sylva soak-udp: " << args.sensor << " " << args.return_mode << ", " << args.seconds
            << " s, " << sent.load() << " packets sent (" << rate << " packets/s)\n"
            << "  received " << c.datagrams << ", decoded " << c.packets << ", points " << points
            << "\n  lost " << c.lost << ", reordered " << c.reordered << ", duplicates "
            << c.duplicates << ", truncated " << c.truncated << ", corrupt " << c.corrupt
            << ", kernel drops " << c.kernel_drops << ", user-space stamps " << c.user_space_stamps
            << ", link losses " << c.link_losses << "\n"
            << "  receive buffer granted " << driver->receiver().granted_receive_buffer_bytes()
            << " bytes\n";
  if (!args.json.empty()) {
    std::ofstream j(args.json);
    j << "{\"sensor\": \"" << args.sensor << "\", \"return\": \"" << args.return_mode
      << "\", \"seconds\": " << args.seconds << ", \"sent\": " << sent.load()
      << ", \"received\": " << c.datagrams << ", \"decoded\": " << c.packets
      << ", \"lost\": " << c.lost << ", \"reordered\": " << c.reordered
      << ", \"kernel_drops\": " << c.kernel_drops << ", \"link_losses\": " << c.link_losses
      << "}\n";
  }
  const bool clean =
      c.packets == sent.load() && c.lost == 0 && c.kernel_drops == 0 && c.datagrams == sent.load();
  return clean ? kExitOk : kExitFailure;
}

void add_soak_command(CLI::App& app, CliState& state) {
  auto* cmd = app.add_subcommand(
      "soak-udp",
      "Soak the LiDAR socket driver: send a sensor's packets at its real rate over loopback UDP "
      "and check that every one is received and decoded (exit 1 otherwise)");
  static SoakArgs args;
  cmd->add_option("--sensor", args.sensor, "Sensor model (default xt32)")
      ->check(CLI::IsMember({"xt32", "vlp16"}));
  cmd->add_option("--return", args.return_mode, "Return mode (default dual)")
      ->check(CLI::IsMember({"strongest", "last", "dual"}));
  cmd->add_option("--seconds", args.seconds, "Duration (default 10)")
      ->check(CLI::Range(0.1, 86400.0));
  cmd->add_option("--json", args.json, "Write the counters as JSON to this file");
  cmd->callback([&state] { state.exit_status = run_soak(args); });
}

}  // namespace

SYLVA_REGISTER_COMMAND(85, add_soak_command);

}  // namespace sylva::cli
