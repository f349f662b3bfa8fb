// Writes the fuzzers' seed corpus into OUT/<target>/ (run by ctest before the corpus replay, and
// before a campaign): packets cut from the real captures in SHARED_DATA (when present), encoder
// output, pose datagrams, CAN specs and frames, candump lines, a small recording, LAS/PLY/PCD
// written by sylva's writers plus the first 4 KiB of the real files, and the shipped config.
// Nothing from ../shared/data is copied into the repository: the corpus is generated.
//   fuzz_seed_corpus OUT SHARED_DATA SOURCE_DIR
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "drivers/io/las.hpp"
#include "drivers/io/pcd.hpp"
#include "drivers/io/ply.hpp"
#include "drivers/lidar/pcap.hpp"
#include "drivers/lidar/vlp16_encoder.hpp"
#include "drivers/lidar/xt32_encoder.hpp"
#include "drivers/mcap/recording.hpp"
#include "drivers/pose/pose_protocol.hpp"
#include "tests/lidar/vlp16_position_builder.hpp"

namespace fs = std::filesystem;
using sylva::StampNs;
using Bytes = std::vector<std::byte>;

namespace {

std::size_t written = 0;

void put(const fs::path& dir, const std::string& name, std::span<const std::byte> b) {
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary)
      .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  ++written;
}
void put_text(const fs::path& dir, const std::string& name, const std::string& s) {
  put(dir, name, std::as_bytes(std::span(s.data(), s.size())));
}
Bytes prefix_of(const fs::path& file, std::size_t n) {
  std::ifstream in(file, std::ios::binary);
  std::vector<char> c(n);
  in.read(c.data(), static_cast<std::streamsize>(n));
  c.resize(static_cast<std::size_t>(in.gcount()));
  Bytes b(c.size());
  std::memcpy(b.data(), c.data(), c.size());
  return b;
}

void lidar_seeds(const fs::path& out, const fs::path& shared) {
  using namespace sylva::lidar;
  for (const bool xt32 : {true, false}) {
    const fs::path dir = out / (xt32 ? "xt32" : "vlp16");
    const fs::path pcap = shared / "lidar" / (xt32 ? "hesai_xt32.pcap" : "velodyne_vlp16.pcap");
    if (auto file = read_pcap(pcap.string())) {
      Bytes stream;
      std::size_t k = 0;
      for (const PcapPacket& p : file->packets) {
        if (p.dst_port != 2368) {
          if (!xt32 && p.payload.size() == 512 && k < 100)
            put(dir, "real_position_packet", p.payload);
          continue;
        }
        if (k < 3 || k == 1000) put(dir, "real_" + std::to_string(k), p.payload);
        if (k >= 10 && k < 14) stream.insert(stream.end(), p.payload.begin(), p.payload.end());
        ++k;
      }
      if (!stream.empty()) put(dir, "real_stream_4", stream);
    }
    const SensorModel model = xt32 ? xt32_nominal_model() : vlp16_model();
    for (const sylva::ReturnMode mode : {sylva::ReturnMode::kStrongest, sylva::ReturnMode::kDual}) {
      Xt32Encoder xe(model, mode, 7);
      Vlp16Encoder ve(model, mode);
      LidarColumn c;
      for (std::uint32_t ch = 0; ch < model.channel_count; ++ch) {
        c.range_m[ch][0] = 2.0f + static_cast<float>(ch);
        c.range_m[ch][1] = 3.0f + static_cast<float>(ch);
        c.intensity[ch][0] = 200;
      }
      EncodedPacket p;
      int packets = 0;
      for (int k = 0; packets < 2; ++k) {
        c.stamp_ns = 1'700'000'000'000'000'000 + k * model.column_period_ns;
        c.azimuth_deg = std::fmod(359.0 + k * model.azimuth_step_deg, 360.0);  // across the cut
        if (xt32 ? xe.push(c, p) : ve.push(c, p)) {
          put(dir,
              std::string("encoded_") + (mode == sylva::ReturnMode::kDual ? "dual_" : "single_") +
                  std::to_string(packets++),
              p.bytes);
        }
      }
    }
  }
}

void pose_seeds(const fs::path& out) {
  using namespace sylva::pose;
  const fs::path dir = out / "pose";
  sylva::StampedPose p;
  p.stamp_ns = 1'700'000'000'000'000'000;
  p.pose.translation_m = {1.5, -2.0, 0.25};
  std::array<std::byte, kOdometryDatagramBytes> odo{};
  encode_odometry(p, 1, odo);
  put(dir, "odometry", odo);
  std::vector<sylva::StampedPose> keyframes(30, p);
  for (std::size_t i = 0; i < keyframes.size(); ++i)
    keyframes[i].stamp_ns += static_cast<StampNs>(i) * 100'000'000;
  Bytes stream;
  for (std::uint16_t f = 0; f < fragment_count(keyframes.size()); ++f) {
    Bytes b(kMaxDatagramBytes);
    b.resize(encode_graph_fragment(3, keyframes, f, 2 + f, b));
    put(dir, "fragment_" + std::to_string(f), b);
    stream.push_back(static_cast<std::byte>(b.size() & 0xFF));
    stream.push_back(static_cast<std::byte>(b.size() >> 8));
    stream.insert(stream.end(), b.begin(), b.end());
  }
  Bytes empty_graph(kMaxDatagramBytes);
  empty_graph.resize(encode_graph_fragment(4, {}, 0, 9, empty_graph));
  put(dir, "empty_graph", empty_graph);
  put(dir, "stream", stream);
}

void can_seeds(const fs::path& out) {
  const fs::path dir = out / "can_mapping";
  std::string frames;
  for (int i = 0; i < 4; ++i) {
    const char f[14] = {0x01, 0x01, 0, 0, 0, 8, 0x09, static_cast<char>(0xC4), 1, 2, 3, 4, 5, 6};
    frames.append(f, 14);
  }
  put_text(dir, "battery", "0x101 0 2 be u 0.01\n" + frames);
  put_text(dir, "wheel", "0x18FF0102 2 2 le s 0.001 0.5\n" + frames);
  put_text(dir, "bad", "0x100 7 2 le u 1\n");
  const fs::path log = out / "candump";
  put_text(
      log, "log",
      "(1436509052.249713) can0 123#DEADBEEF\n(1436509052.250000) can0 18FF0102#0102030405060708\n"
      "(1436509052.260000) can0 20000040#0000000000000000\n(1436509052.270000) can0 321#R4\n"
      "(1436509052.280000) can0 7FF#\n(1436509052.290000) can0 123#DE.AD\n");
  put_text(log, "fd", "(1.000000) can0 123##1DEADBEEF\n");
}

void recording_seed(const fs::path& out) {
  const fs::path dir = out / "mcap";
  fs::create_directories(dir);
  const fs::path path = dir / "small.mcap";
  sylva::recording::RecordingWriter w;
  if (!w.open(path.string())) return;
  (void)w.write_sensor_calibration("hesai_xt32", "channel,elevation,azimuth\n1,15,0\n");
  (void)w.write_scenario("name = \"seed\"\n", 1);
  Bytes packet(1080, std::byte{0});
  packet[0] = std::byte{0xEE};
  packet[1] = std::byte{0xFF};
  for (int i = 0; i < 3; ++i) (void)w.write_lidar_packet(1'000'000'000 + i * 200'000, packet);
  sylva::StampedPose p;
  p.stamp_ns = 1'000'100'000;
  (void)w.write_odometry(p);
  const sylva::StampedPose keyframes[2] = {p, p};
  (void)w.write_pose_graph(1, keyframes);
  (void)w.close();
  ++written;
}

void cloud_seeds(const fs::path& out, const fs::path& shared) {
  using namespace sylva::io;
  CloudData cloud;
  for (int i = 0; i < 20; ++i) {
    cloud.points.push_back({static_cast<float>(i) * 0.1f, 1.0f, -0.5f});
    cloud.intensity.push_back(static_cast<float>(i));
  }
  cloud.offset_m = {1000.0, 2000.0, 10.0};
  if (auto las = encode_las(cloud, std::nullopt, "seed.las")) put(out / "las", "written.las", *las);
  // Per process: the release and dev ctest runs (and parallel campaigns) generate seeds at once.
  const fs::path tmp =
      fs::temp_directory_path() / ("sylva_seed_cloud_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  for (const auto& [enc, name] : {std::pair{PlyEncoding::kAscii, "ascii.ply"},
                                  std::pair{PlyEncoding::kBinaryLittleEndian, "le.ply"},
                                  std::pair{PlyEncoding::kBinaryBigEndian, "be.ply"}}) {
    if (write_ply((tmp / name).string(), cloud, enc))
      put(out / "ply", name, prefix_of(tmp / name, 1 << 20));
  }
  for (const auto& [enc, name] :
       {std::pair{PcdEncoding::kAscii, "ascii.pcd"}, std::pair{PcdEncoding::kBinary, "binary.pcd"},
        std::pair{PcdEncoding::kBinaryCompressed, "compressed.pcd"}}) {
    if (write_pcd((tmp / name).string(), cloud, enc))
      put(out / "pcd", name, prefix_of(tmp / name, 1 << 20));
  }
  fs::remove_all(tmp);
  // Prefixes of the real files: their headers and first records (truncation paths).
  const std::pair<const char*, const char*> real[] = {
      {"plots/spanner_als_clip.las", "las"},
      {"plots/treels_pine_plot.las", "las"},
      {"lidar/hesai_xt32_reference_1673400678101968885.pcd", "pcd"},
      {"lidar/velodyne_vlp16_reference_1673400472138016708.pcd", "pcd"}};
  for (const auto& [file, target] : real) {
    const fs::path p = shared / file;
    if (fs::exists(p))
      put(out / target, fs::path(file).filename().string() + ".head", prefix_of(p, 4096));
  }
}

void toml_seeds(const fs::path& out, const fs::path& source) {
  const fs::path dir = out / "toml";
  put(dir, "sylva.toml", prefix_of(source / "config/sylva.toml", 1 << 20));
  put_text(dir, "small.toml",
           "config_version = 1\n[payload]\nvoxel_size_m = 0.05\n[can]\nbattery_v = \"0x101 0 2 le "
           "u 0.01\"\n"
           "[threads.ingest]\npriority = 90\n[segmentation]\nband_low_m = [0.5, 1.0, 1.5]\n");
}

}  // namespace

// VLP-16 position packets built from the manual's layout (tests/lidar/vlp16_position_builder.hpp),
// besides the ones committed in tests/fuzz/corpus/vlp16_position/.
void vlp16_position_seeds(const fs::path& out) {
  const fs::path dir = out / "vlp16_position";
  using sylva::test::position_packet;
  using sylva::test::with_checksum;
  put(dir, "rmc",
      position_packet(600'000'000, 2,
                      with_checksum("GPRMC,121000,A,6408.0000,N,02157.0000,W,3.2,"
                                    "180.0,211226,,,A") +
                          "\r\n"));
  put(dir, "gga_south_west",
      position_packet(5, 1,
                      with_checksum("GNGGA,235959.999,2254.0600,S,04310.2200,W,2,12,0.7,-3.5,M,"
                                    "-5.1,M,1.0,0001") +
                          "\r\n"));
  put(dir, "empty", position_packet(0, 0, ""));
  put(dir, "unknown_sentence", position_packet(7, 2, with_checksum("GPGSV,3,1,11,03,03,111,00")));
  put_text(dir, "sentence_only_short", "$GPRMC,1*00");
}

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: fuzz_seed_corpus OUT SHARED_DATA SOURCE_DIR\n");
    return 2;
  }
  const fs::path out(argv[1]), shared(argv[2]), source(argv[3]);
  fs::remove_all(out);
  lidar_seeds(out, shared);
  pose_seeds(out);
  can_seeds(out);
  recording_seed(out);
  cloud_seeds(out, shared);
  toml_seeds(out, source);
  vlp16_position_seeds(out);
  std::printf("fuzz seed corpus: %zu files in %s\n", written, out.string().c_str());
  return 0;
}
