// `sylva decode`: a LiDAR capture (pcap) to a point-cloud file, through the packet decoders and
// the revolution assembler, with the counts an operator needs to trust it.
#include <iostream>
#include <map>
#include <optional>
#include <string>

#include "drivers/io/point_cloud_io.hpp"
#include "drivers/lidar/pcap.hpp"
#include "drivers/lidar/revolution_assembler.hpp"
#include "drivers/lidar/vlp16_packet.hpp"
#include "drivers/lidar/vlp16_position.hpp"
#include "drivers/lidar/xt32_packet.hpp"
#include "rt/app/cli.hpp"

namespace sylva::cli {
namespace {

struct DecodeArgs {
  std::string pcap;
  std::string sensor;
  std::string calibration;
  std::string return_mode = "dual";
  int port = 2368;
  int position_port = lidar::kVlp16PositionPort;  ///< VLP-16 position packets; 0 = not looked at
  std::string out;
  long revolution = -1;  ///< -1: every revolution into one cloud
  double min_range_m = -1.0;
  double max_range_m = -1.0;
};

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

int run_decode(const DecodeArgs& args) {
  const bool xt32 = args.sensor == "xt32";
  if (!ends_with(args.out, ".ply") && !ends_with(args.out, ".pcd")) {
    std::cerr << "sylva decode: --out " << args.out << ": expected a .ply or .pcd file name\n";
    return kExitUsage;
  }
  lidar::SensorModel model;
  if (xt32) {
    if (args.calibration.empty()) {
      model = lidar::xt32_nominal_model();
    } else {
      auto loaded = lidar::xt32_model_from_csv(args.calibration);
      if (!loaded) {
        std::cerr << "sylva decode: " << loaded.error().describe() << "\n";
        return kExitUsage;
      }
      model = *loaded;
    }
  } else {
    if (!args.calibration.empty()) {
      std::cerr
          << "sylva decode: --calibration applies to xt32 only (the VLP-16 table is built in)\n";
      return kExitUsage;
    }
    model = lidar::vlp16_model();
  }
  lidar::DecodeOptions options;
  options.return_mode = args.return_mode == "strongest" ? ReturnMode::kStrongest
                        : args.return_mode == "last"    ? ReturnMode::kLast
                                                        : ReturnMode::kDual;
  options.min_range_m = args.min_range_m >= 0.0 ? args.min_range_m : model.min_range_m;
  options.max_range_m = args.max_range_m >= 0.0 ? args.max_range_m : model.max_range_m;

  auto file = lidar::read_pcap(args.pcap);
  if (!file) {
    std::cerr << "sylva decode: " << file.error().describe() << "\n";
    return kExitFailure;
  }
  if (!file->status.ok()) {
    std::cerr << "sylva decode: warning: " << file->status.error().describe()
              << " (decoding the records before it)\n";
  }

  const std::size_t expected_size = xt32 ? lidar::kXt32PacketBytes : lidar::kVlp16PacketBytes;
  const std::size_t columns_per_rev = static_cast<std::size_t>(360.0 / model.azimuth_step_deg) + 1;
  lidar::RevolutionAssembler assembler(columns_per_rev * model.channel_count * 2 + 4096);
  lidar::PacketPoints points;
  io::CloudData cloud;
  std::uint64_t revolutions = 0, complete = 0, written = 0, on_port = 0, other_ports = 0;
  std::uint64_t wrong_size = 0, invalid = 0, dropped = 0;
  std::map<std::string, std::uint64_t> first_errors;
  // VLP-16 position packets (their own port): counted, checked, never decoded into the cloud.
  std::uint64_t positions = 0, positions_bad = 0, position_fixes = 0;
  std::optional<lidar::Vlp16Position> last_position;
  const auto on_scan = [&](const lidar::Scan& scan) {
    ++revolutions;
    complete += scan.complete ? 1 : 0;
    dropped += scan.header.dropped_points;
    if (args.revolution >= 0 && static_cast<long>(scan.header.sequence) != args.revolution) return;
    for (const LidarPoint& p : scan.points) {
      cloud.points.push_back(Point3f{p.x_m, p.y_m, p.z_m});
      cloud.intensity.push_back(p.intensity);
    }
    ++written;
  };
  for (std::size_t i = 0; i < file->packets.size(); ++i) {
    const lidar::PcapPacket& packet = file->packets[i];
    if (!xt32 && args.position_port > 0 && args.position_port != args.port &&
        packet.dst_port == args.position_port) {
      ++positions;
      auto p = lidar::parse_vlp16_position(packet.payload);
      if (!p) {
        if (positions_bad++ < 3) {
          std::cerr << "sylva decode: warning: record " << packet.record_index << ": "
                    << p.error().message << "\n";
        }
        continue;
      }
      position_fixes += p->nmea.fix_valid ? 1 : 0;
      last_position = *p;
      continue;
    }
    if (packet.dst_port != args.port) {
      ++other_ports;
      continue;
    }
    ++on_port;
    if (packet.payload.size() != expected_size) {
      ++wrong_size;  // e.g. VLP-16 position packets (512 bytes) or another sensor
      continue;
    }
    Status decoded = ok_status();
    if (xt32) {
      auto p = lidar::parse_xt32(packet.payload, packet.record_index);
      decoded = p ? lidar::decode_xt32(*p, model, options, points) : Status(std::move(p).error());
    } else {
      auto p = lidar::parse_vlp16(packet.payload, packet.record_index);
      decoded = p ? lidar::decode_vlp16(*p, lidar::vlp16_packet_stamp_ns(*p, packet.stamp_ns),
                                        model, options, points)
                  : Status(std::move(p).error());
    }
    if (!decoded) {
      if (invalid++ < 5) std::cerr << "sylva decode: " << decoded.error().describe() << "\n";
      continue;
    }
    assembler.add(points, on_scan);
  }
  assembler.flush(on_scan);

  std::cout << "sylva decode: " << args.pcap << " (" << args.sensor << ", return "
            << args.return_mode << ", port " << args.port << ")\n"
            << "  records: " << file->record_count << " (" << file->skipped_records
            << " not UDP/IPv4)\n"
            << "  packets: " << on_port << " on port " << args.port << ", " << other_ports
            << " on other ports, " << wrong_size << " of another size, " << invalid << " invalid\n"
            << "  lost packets: " << assembler.counters().lost_packets << "\n";
  if (!xt32 && args.position_port > 0 && args.position_port != args.port) {
    std::cout << "  position packets: " << positions << " on port " << args.position_port << ", "
              << positions_bad << " invalid, " << position_fixes << " with a valid fix";
    if (last_position) {
      std::cout << "; last: PPS " << lidar::pps_status_name(last_position->pps) << ", "
                << (last_position->sentence().empty() ? std::string("no NMEA sentence")
                                                      : std::string(last_position->sentence()));
    }
    std::cout << "\n";
  }
  std::cout << "  revolutions: " << revolutions << " (" << complete << " complete)\n"
            << "  points: " << cloud.points.size() << " written from " << written
            << " revolution(s); " << dropped << " returns dropped by range/FOV\n";
  if (args.revolution >= 0 && written == 0) {
    std::cerr << "sylva decode: --revolution " << args.revolution << ": the capture has "
              << revolutions << " revolution(s), numbered from 0\n";
    return kExitFailure;
  }
  cloud.format = ends_with(args.out, ".ply") ? "ply binary_little_endian" : "pcd binary";
  const Status written_status =
      ends_with(args.out, ".ply") ? io::write_ply(args.out, cloud) : io::write_pcd(args.out, cloud);
  if (!written_status) {
    std::cerr << "sylva decode: " << written_status.error().describe() << "\n";
    return kExitFailure;
  }
  std::cerr << "sylva decode: wrote " << args.out << "\n";
  return (file->status.ok() && invalid == 0) ? kExitOk : kExitFailure;
}

void add_decode_command(CLI::App& app, CliState& state) {
  auto* cmd = app.add_subcommand(
      "decode",
      "Decode a LiDAR capture (pcap of Hesai PandarXT32 or Velodyne VLP-16 packets) into a point "
      "cloud file, cut into revolutions at azimuth 0; prints revolutions, points, packets and "
      "lost or invalid packets");
  static DecodeArgs args;
  cmd->add_option("--pcap", args.pcap, "Capture file (classic pcap)")->required();
  cmd->add_option("--sensor", args.sensor, "Sensor model")
      ->required()
      ->check(CLI::IsMember({"xt32", "vlp16"}));
  cmd->add_option(
      "--calibration", args.calibration,
      "XT32 angle correction CSV (channel, elevation, azimuth); default: nominal angles");
  cmd->add_option("--return", args.return_mode, "Returns to keep (default dual)")
      ->check(CLI::IsMember({"strongest", "last", "dual"}));
  cmd->add_option("--port", args.port, "UDP destination port of the data packets (default 2368)")
      ->check(CLI::Range(1, 65535));
  cmd->add_option("--position-port", args.position_port,
                  "VLP-16: UDP destination port of the position packets, counted and checked "
                  "(default 8308; 0 = count them with the other ports)")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--out", args.out, "Output cloud, .ply or .pcd")->required();
  cmd->add_option("--revolution", args.revolution,
                  "Write only this revolution (0 = the first, usually partial); default: all")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--min-range", args.min_range_m, "Minimum range, m (default: the sensor's)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-range", args.max_range_m, "Maximum range, m (default: the sensor's)")
      ->check(CLI::NonNegativeNumber);
  cmd->callback([&state] { state.exit_status = run_decode(args); });
}

}  // namespace

SYLVA_REGISTER_COMMAND(40, add_decode_command);

}  // namespace sylva::cli
