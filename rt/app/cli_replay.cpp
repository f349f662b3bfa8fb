// `sylva replay`: hardware-in-the-loop replay. Re-sends a sylva recording (LiDAR packets, and
// poses over the pose protocol) or a pcap capture over real sockets at the recorded timing, S times
// faster with --speed, into a daemon listening like it would for the real sensor and SLAM system.
// --can-log LOG --can-unix PATH also re-sends a `candump -l` log to the daemon's CAN socket
// (can.interface = "unix:PATH") at the log's timing: its first frame goes with the recording's
// first message (both start together, at the same --speed), or at once without a recording.
#include <iostream>
#include <optional>
#include <thread>

#include "drivers/hal/steady_clock.hpp"
#include "drivers/net/udp_socket.hpp"
#include "drivers/replay/can_log_replay.hpp"
#include "drivers/replay/packet_replay.hpp"
#include "rt/app/cli.hpp"

namespace sylva::cli {
namespace {

struct ReplayArgs {
  std::string recording;
  std::string pcap;
  std::string udp = "127.0.0.1:2368";
  std::string poses_udp;
  std::string poses_unix;
  std::string can_log;
  std::string can_unix;
  double can_linger_s = 0.0;
  double speed = 1.0;
  double seconds = -1.0;
  int pcap_port = 0;
};

replay::CanLogSendOptions can_options(const ReplayArgs& args) {
  replay::CanLogSendOptions o;
  o.speed = args.speed;
  o.max_seconds = args.seconds;
  o.linger_s = args.can_linger_s;
  return o;
}

/// --can-log: the CAN log's report, or its error (status kExitFailure).
int print_can_report(const ReplayArgs& args, const Result<replay::CanLogSendReport>& r) {
  if (!r) {
    std::cerr << "sylva replay: --can-log " << args.can_log << ": " << r.error().describe() << "\n";
    return kExitFailure;
  }
  const can::SylvaStatus& s = r->last_status;
  std::cout << "sylva replay: CAN log " << args.can_log << " at " << args.speed
            << "x to unix:" << args.can_unix << "\n"
            << "  can frames " << r->frames << " (" << r->error_frames << " error frames), refused "
            << r->refused << "; recorded " << r->recorded_s << " s sent in " << r->wall_s
            << " s; latest send " << r->max_late_ms << " ms after its time\n"
            << "  received " << r->received << " frames, " << r->status_frames
            << " status frames; last: state " << unsigned{s.state} << ", payloads " << s.payloads
            << ", deadline misses " << s.deadline_misses << ", trees " << s.trees << ", counter "
            << unsigned{r->last_counter} << "\n";
  return kExitOk;
}

int run_replay(const ReplayArgs& args) {
  if (args.can_log.empty() != args.can_unix.empty()) {
    std::cerr << "sylva replay: --can-log and --can-unix go together\n";
    return kExitUsage;
  }
  // The CAN log alone: standalone, its first frame at once.
  if (args.recording.empty() && args.pcap.empty() && !args.can_log.empty()) {
    hal::SteadyClock clock;
    return print_can_report(
        args, replay::send_candump_log(args.can_log, args.can_unix, can_options(args), clock));
  }
  if (args.recording.empty() == args.pcap.empty()) {
    std::cerr << "sylva replay: give exactly one of --recording and --pcap (or only --can-log)\n";
    return kExitUsage;
  }
  replay::ReplayTargets targets;
  auto lidar = net::parse_host_port(args.udp, "--udp");
  if (!lidar) {
    std::cerr << "sylva replay: " << lidar.error().describe() << "\n";
    return kExitUsage;
  }
  targets.lidar_host = lidar->first;
  targets.lidar_port = lidar->second;
  if (!args.poses_udp.empty()) {
    auto p = net::parse_host_port(args.poses_udp, "--poses-udp");
    if (!p) {
      std::cerr << "sylva replay: " << p.error().describe() << "\n";
      return kExitUsage;
    }
    targets.pose_host = p->first;
    targets.pose_port = p->second;
  }
  targets.pose_unix_path = args.poses_unix;
  if (!args.pcap.empty() && (targets.pose_port > 0 || !targets.pose_unix_path.empty())) {
    std::cerr << "sylva replay: a pcap holds no poses: --poses-udp/--poses-unix need --recording\n";
    return kExitUsage;
  }
  replay::ReplaySendOptions options;
  options.speed = args.speed;
  options.max_seconds = args.seconds;
  options.pcap_port = static_cast<std::uint16_t>(args.pcap_port);
  // With --can-log the CAN frames go on their own thread, started with the recording.
  std::optional<Result<replay::CanLogSendReport>> can_report;
  std::thread can_thread;
  if (!args.can_log.empty()) {
    can_thread = std::thread([&] {
      hal::SteadyClock can_clock;
      can_report =
          replay::send_candump_log(args.can_log, args.can_unix, can_options(args), can_clock);
    });
  }
  hal::SteadyClock clock;
  auto report = args.pcap.empty() ? replay::send_recording(args.recording, targets, options, clock)
                                  : replay::send_pcap(args.pcap, targets, options, clock);
  int can_status = kExitOk;
  if (can_thread.joinable()) {
    can_thread.join();
    can_status = print_can_report(args, *can_report);
  }
  if (!report) {
    std::cerr << "sylva replay: " << report.error().describe() << "\n";
    return kExitFailure;
  }
  std::cout << "sylva replay: " << (args.pcap.empty() ? args.recording : args.pcap) << " at "
            << args.speed << "x to " << args.udp << "\n"
            << "  packets " << report->packets << ", odometry " << report->odometry
            << ", pose-graph updates " << report->graph_updates << " (" << report->pose_datagrams
            << " pose datagrams), skipped " << report->skipped << "\n"
            << "  recorded " << report->recorded_s << " s sent in " << report->wall_s
            << " s; latest send " << report->max_late_ms << " ms after its time\n";
  if (report->refused > 0) {
    std::cerr << "sylva replay: warning: " << report->refused
              << " datagrams refused (nobody listening)\n";
  }
  return can_status;
}

void add_replay_command(CLI::App& app, CliState& state) {
  auto* cmd = app.add_subcommand(
      "replay",
      "Hardware-in-the-loop replay: re-send a recording's LiDAR packets (and poses over the pose "
      "protocol) or a pcap's UDP payloads over real sockets at their recorded timing");
  static ReplayArgs args;
  cmd->add_option("--recording", args.recording, "sylva recording (.mcap)");
  cmd->add_option("--pcap", args.pcap, "pcap capture");
  cmd->add_option("--udp", args.udp, "LiDAR packets to HOST:PORT (default 127.0.0.1:2368)");
  cmd->add_option("--poses-udp", args.poses_udp, "Poses (pose protocol) to HOST:PORT");
  cmd->add_option("--poses-unix", args.poses_unix,
                  "Poses (pose protocol) to a Unix datagram socket");
  cmd->add_option("--can-log", args.can_log,
                  "Also re-send this candump -l log's CAN frames at their timing (with the "
                  "recording's start, or alone)");
  cmd->add_option("--can-unix", args.can_unix,
                  "The daemon's CAN socket: can.interface = \"unix:PATH\" (SOCK_SEQPACKET)");
  cmd->add_option("--can-linger-s", args.can_linger_s,
                  "After the CAN log, keep reading the daemon's status frames this long")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--speed", args.speed, "Time scale (default 1 = recorded timing)")
      ->check(CLI::Range(0.001, 1000.0));
  cmd->add_option("--seconds", args.seconds, "Send only the first N recorded seconds")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--pcap-port", args.pcap_port, "pcap: only datagrams to this port (default all)")
      ->check(CLI::Range(0, 65535));
  cmd->callback([&state] { state.exit_status = run_replay(args); });
}

}  // namespace

SYLVA_REGISTER_COMMAND(87, add_replay_command);

}  // namespace sylva::cli
