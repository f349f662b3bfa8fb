// `sylva send-poses`: the reference sender of sylva's pose protocol (docs/PROTOCOL.md). Streams a
// TUM trajectory as odometry datagrams at its recorded timing (or a fixed rate), or sends a g2o
// pose graph as one fragmented pose-graph update, to a UDP address or a Unix datagram socket.
#include <algorithm>
#include <chrono>
#include <iostream>
#include <thread>

#include "drivers/io/g2o.hpp"
#include "drivers/io/tum.hpp"
#include "drivers/net/udp_socket.hpp"
#include "drivers/pose/pose_protocol.hpp"
#include "rt/app/cli.hpp"

namespace sylva::cli {
namespace {

struct SendPosesArgs {
  std::string tum;
  std::string g2o;
  std::string stamps;  ///< TUM file whose stamps the g2o vertices take, in id order
  std::string udp;
  std::string unix_path;
  double rate_hz = 0.0;  ///< 0: the recorded timing
  double speed = 1.0;
  std::uint64_t graph_version = 1;
};

int run_send_poses(const SendPosesArgs& args) {
  if (args.tum.empty() == args.g2o.empty()) {
    std::cerr << "sylva send-poses: give exactly one of --tum and --g2o\n";
    return kExitUsage;
  }
  if (args.udp.empty() == args.unix_path.empty()) {
    std::cerr << "sylva send-poses: give exactly one of --udp HOST:PORT and --unix PATH\n";
    return kExitUsage;
  }
  Result<net::UdpSender> sender = fail(ErrorCode::kInternal, "unset");
  if (!args.udp.empty()) {
    auto hp = net::parse_host_port(args.udp, "--udp");
    if (!hp) {
      std::cerr << "sylva send-poses: " << hp.error().describe() << "\n";
      return kExitUsage;
    }
    sender = net::UdpSender::open(hp->first, hp->second);
  } else {
    sender = net::UdpSender::open_unix(args.unix_path);
  }
  if (!sender) {
    std::cerr << "sylva send-poses: " << sender.error().describe() << "\n";
    return kExitFailure;
  }
  std::uint32_t sequence = 0;
  if (!args.tum.empty()) {
    auto poses = io::read_tum(args.tum);
    if (!poses) {
      std::cerr << "sylva send-poses: " << poses.error().describe() << "\n";
      return kExitUsage;
    }
    std::array<std::byte, pose::kOdometryDatagramBytes> datagram{};
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < poses->size(); ++i) {
      const StampedPose& p = (*poses)[i];
      const double at_s =
          args.rate_hz > 0.0
              ? static_cast<double>(i) / args.rate_hz
              : static_cast<double>(p.stamp_ns - poses->front().stamp_ns) * 1e-9 / args.speed;
      std::this_thread::sleep_until(start +
                                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(at_s)));
      pose::encode_odometry(p, sequence++, datagram);
      if (Status s = sender->send(datagram); !s) {
        std::cerr << "sylva send-poses: " << s.error().describe() << "\n";
        return kExitFailure;
      }
    }
    std::cout << "sylva send-poses: " << poses->size() << " odometry datagrams sent from "
              << args.tum << "\n";
  } else {
    auto graph = io::read_g2o(args.g2o);
    if (!graph) {
      std::cerr << "sylva send-poses: " << graph.error().describe() << "\n";
      return kExitUsage;
    }
    if (args.stamps.empty()) {
      std::cerr << "sylva send-poses: --g2o needs --stamps TUM (g2o vertices carry no time)\n";
      return kExitUsage;
    }
    auto stamps = io::read_tum(args.stamps);
    if (!stamps) {
      std::cerr << "sylva send-poses: " << stamps.error().describe() << "\n";
      return kExitUsage;
    }
    auto vertices = graph->vertices;
    std::sort(vertices.begin(), vertices.end(),
              [](const io::G2oVertex& a, const io::G2oVertex& b) { return a.id < b.id; });
    if (stamps->size() != vertices.size()) {
      std::cerr << "sylva send-poses: --stamps " << args.stamps << ": " << stamps->size()
                << " stamps for " << vertices.size() << " vertices in " << args.g2o << "\n";
      return kExitUsage;
    }
    std::vector<StampedPose> keyframes(vertices.size());
    for (std::size_t i = 0; i < vertices.size(); ++i) {
      keyframes[i] = StampedPose{(*stamps)[i].stamp_ns, vertices[i].pose};
    }
    const std::size_t fragments = pose::fragment_count(keyframes.size());
    if (fragments > 65535) {
      std::cerr << "sylva send-poses: " << keyframes.size() << " keyframes exceed the protocol's "
                << 65535 * pose::kMaxKeyframesPerFragment << "\n";
      return kExitUsage;
    }
    std::vector<std::byte> datagram(pose::kMaxDatagramBytes);
    const double gap_s = args.rate_hz > 0.0 ? 1.0 / args.rate_hz : 0.0;
    for (std::size_t f = 0; f < fragments; ++f) {
      const std::size_t n = pose::encode_graph_fragment(
          args.graph_version, keyframes, static_cast<std::uint16_t>(f), sequence++, datagram);
      if (Status s = sender->send(std::span(datagram).first(n)); !s) {
        std::cerr << "sylva send-poses: " << s.error().describe() << "\n";
        return kExitFailure;
      }
      if (gap_s > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(gap_s));
    }
    std::cout << "sylva send-poses: graph version " << args.graph_version << ", "
              << keyframes.size() << " keyframes in " << fragments << " datagrams\n";
  }
  if (sender->refused() > 0) {
    std::cerr << "sylva send-poses: warning: " << sender->refused()
              << " datagrams refused (no receiver listening)\n";
  }
  return kExitOk;
}

void add_send_poses_command(CLI::App& app, CliState& state) {
  auto* cmd = app.add_subcommand(
      "send-poses",
      "Reference sender of the pose protocol (docs/PROTOCOL.md): stream a TUM trajectory as "
      "odometry at its recorded timing, or send a g2o pose graph as one pose-graph update");
  static SendPosesArgs args;
  cmd->add_option("--tum", args.tum, "TUM trajectory to stream as odometry");
  cmd->add_option("--g2o", args.g2o, "g2o pose graph to send as one update");
  cmd->add_option("--stamps", args.stamps,
                  "With --g2o: TUM file whose stamps the vertices take, in id order");
  cmd->add_option("--graph-version", args.graph_version, "With --g2o: graph version (default 1)");
  cmd->add_option("--udp", args.udp, "Destination HOST:PORT");
  cmd->add_option("--unix", args.unix_path, "Destination Unix datagram socket");
  cmd->add_option(
         "--rate", args.rate_hz,
         "Datagrams per second (default: the TUM stamps' timing; g2o: as fast as possible)")
      ->check(CLI::Range(0.001, 1e6));
  cmd->add_option("--speed", args.speed, "With --tum and no --rate: time scale (default 1)")
      ->check(CLI::Range(0.001, 1000.0));
  cmd->callback([&state] { state.exit_status = run_send_poses(args); });
}

}  // namespace

SYLVA_REGISTER_COMMAND(86, add_send_poses_command);

}  // namespace sylva::cli
