// sylva's recording schema: typed round trips, bad messages, truncated recordings, and a 100 k
// message recording streamed in bounded memory.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <random>

#include "core/base/alloc_guard.hpp"
#include "drivers/mcap/recording.hpp"
#include "tests/mcap/mcap_test_util.hpp"

namespace sylva::recording {
namespace {

using mcap::test::TempFile;

StampedPose make_pose(StampNs t, double k) {
  StampedPose p;
  p.stamp_ns = t;
  p.pose.translation_m = {k, -2.0 * k, 1e6 + k / 3.0};
  const double a = 0.01 * k;
  p.pose.rotation = {std::cos(a), 0.0, std::sin(a) * 0.6, std::sin(a) * 0.8};
  return p;
}

void expect_same(const StampedPose& a, const StampedPose& b) {
  EXPECT_EQ(a.stamp_ns, b.stamp_ns);
  EXPECT_EQ(a.pose.translation_m.x_m, b.pose.translation_m.x_m);
  EXPECT_EQ(a.pose.translation_m.y_m, b.pose.translation_m.y_m);
  EXPECT_EQ(a.pose.translation_m.z_m, b.pose.translation_m.z_m);
  EXPECT_EQ(a.pose.rotation.w, b.pose.rotation.w);
  EXPECT_EQ(a.pose.rotation.x, b.pose.rotation.x);
  EXPECT_EQ(a.pose.rotation.y, b.pose.rotation.y);
  EXPECT_EQ(a.pose.rotation.z, b.pose.rotation.z);
}

TEST(RecordingLayout, OdometryBytesAreLittleEndianAsDocumented) {
  StampedPose p = make_pose(0x0102030405060708, 1.0);
  p.pose.translation_m.x_m = 1.0;  // 0x3FF0000000000000
  std::array<std::byte, kOdometryBytes> bytes{};
  encode_odometry(p, bytes);
  EXPECT_EQ(bytes[0], std::byte{1});  // version 1, u32 LE
  EXPECT_EQ(bytes[3], std::byte{0});
  EXPECT_EQ(bytes[4], std::byte{0x08});  // stamp, LE
  EXPECT_EQ(bytes[11], std::byte{0x01});
  EXPECT_EQ(bytes[12 + 6], std::byte{0xF0});  // x = 1.0
  EXPECT_EQ(bytes[12 + 7], std::byte{0x3F});
  auto back = decode_odometry(bytes);
  ASSERT_TRUE(back);
  expect_same(*back, p);
  EXPECT_FALSE(decode_odometry(std::span<const std::byte>(bytes).first(67)));
  bytes[0] = std::byte{2};
  auto wrong_version = decode_odometry(bytes);
  ASSERT_FALSE(wrong_version);
  EXPECT_NE(wrong_version.error().message.find("version 2"), std::string::npos);
}

TEST(Recording, TypedRoundTrip) {
  TempFile file("recording.mcap");
  RecordingWriter writer;
  RecordingWriterOptions options;
  options.sensor_model = "hesai_xt32";
  ASSERT_TRUE(writer.open(file.path, options));
  ASSERT_TRUE(writer.write_sensor_calibration("hesai_xt32", "channel,elevation\n1,15.0\n"));
  ASSERT_TRUE(writer.write_scenario("[forest]\ntrees = 12\n", 1234567890123ull));
  std::vector<StampedPose> graph;
  std::vector<std::byte> packet(1080);
  constexpr int kSteps = 60;
  for (int i = 0; i < kSteps; ++i) {
    const StampNs t = 1'700'000'000'000'000'000 + StampNs{i} * 1'000'000;
    for (std::size_t j = 0; j < packet.size(); ++j) packet[j] = static_cast<std::byte>(i + j);
    ASSERT_TRUE(writer.write_lidar_packet(t, packet));
    ASSERT_TRUE(writer.write_odometry(make_pose(t + 10, i)));
    if (i % 10 == 9) {
      graph.push_back(make_pose(t + 20, i));
      ASSERT_TRUE(writer.write_pose_graph(static_cast<std::uint64_t>(i / 10), graph));
    }
  }
  EXPECT_EQ(writer.out_of_order_writes(), 0u);
  ASSERT_TRUE(writer.close());

  RecordingReader reader;
  ASSERT_TRUE(reader.open(file.path));
  auto calibration = reader.sensor_calibration();
  ASSERT_TRUE(calibration) << calibration.error().describe();
  EXPECT_EQ(calibration->model, "hesai_xt32");
  EXPECT_EQ(calibration->calibration_csv, "channel,elevation\n1,15.0\n");
  auto scenario = reader.scenario();
  ASSERT_TRUE(scenario);
  EXPECT_EQ(scenario->scenario_toml, "[forest]\ntrees = 12\n");
  EXPECT_EQ(scenario->seed, 1234567890123ull);

  int lidar = 0, odometry = 0, graphs = 0;
  while (true) {
    auto next = reader.next();
    ASSERT_TRUE(next) << next.error().describe();
    if (!next->has_value()) break;
    const RecordingMessage& message = **next;
    if (const auto* p = std::get_if<LidarPacketMessage>(&message)) {
      EXPECT_EQ(p->stamp_ns, 1'700'000'000'000'000'000 + StampNs{lidar} * 1'000'000);
      ASSERT_EQ(p->payload.size(), 1080u);
      EXPECT_EQ(p->payload[7], static_cast<std::byte>(lidar + 7));
      ++lidar;
    } else if (const auto* o = std::get_if<OdometryMessage>(&message)) {
      const StampNs t = 1'700'000'000'000'000'000 + StampNs{odometry} * 1'000'000;
      expect_same(o->pose, make_pose(t + 10, odometry));
      ++odometry;
    } else if (const auto* g = std::get_if<PoseGraphMessage>(&message)) {
      EXPECT_EQ(g->graph_version, static_cast<std::uint64_t>(graphs));
      ASSERT_EQ(g->keyframes.size(), static_cast<std::size_t>(graphs + 1));
      for (std::size_t k = 0; k < g->keyframes.size(); ++k) expect_same(g->keyframes[k], graph[k]);
      EXPECT_EQ(g->log_time_ns, g->keyframes.back().stamp_ns);
      ++graphs;
    } else {
      ADD_FAILURE() << "unexpected message";
    }
  }
  EXPECT_EQ(lidar, kSteps);
  EXPECT_EQ(odometry, kSteps);
  EXPECT_EQ(graphs, kSteps / 10);
  EXPECT_EQ(reader.end_state(), mcap::EndState::kComplete);
  EXPECT_EQ(reader.bad_message_count(), 0u);
  EXPECT_EQ(reader.out_of_order_count(), 0u);
  EXPECT_TRUE(reader.ordered());
  EXPECT_EQ(reader.indexed_messages(), 0u);  // already in order: nothing held per message
  EXPECT_EQ(reader.sensor_model(), "hesai_xt32");
}

TEST(Recording, BadMessagesAreCountedWithTheirIndex) {
  // A file with sylva's topics written through the raw MCAP writer, with wrong-size messages.
  TempFile file("bad_messages.mcap");
  mcap::McapWriter writer;
  ASSERT_TRUE(writer.open(file.path));
  auto odometry = writer.add_channel(0, kTopicOdometry, kMessageEncoding);
  auto graph = writer.add_channel(0, kTopicPoseGraph, kMessageEncoding);
  auto can = writer.add_channel(0, kTopicCanFrames, kMessageEncoding);
  ASSERT_TRUE(odometry && graph && can);
  std::array<std::byte, kOdometryBytes> good{};
  encode_odometry(make_pose(5, 1.0), good);
  std::vector<std::byte> short_odometry(60);
  std::vector<std::byte> graph_bytes(pose_graph_bytes(2));
  const StampedPose two[2] = {make_pose(1, 1), make_pose(2, 2)};
  encode_pose_graph(3, two, graph_bytes);
  graph_bytes.pop_back();  // one byte short for 2 keyframes
  const std::byte can_frame[4] = {std::byte{1}, std::byte{2}, std::byte{3}, std::byte{4}};
  ASSERT_TRUE(writer.write_message({*odometry, 0, 5, 5}, good));
  ASSERT_TRUE(writer.write_message({*odometry, 1, 6, 6}, short_odometry));
  ASSERT_TRUE(writer.write_message({*graph, 0, 7, 7}, graph_bytes));
  ASSERT_TRUE(writer.write_message({*can, 0, 8, 8}, can_frame));
  ASSERT_TRUE(writer.write_message({*odometry, 2, 4, 4}, good));  // earlier than the previous
  ASSERT_TRUE(writer.close());

  for (ReadOrder order : {ReadOrder::kLogTime, ReadOrder::kFile}) {
    SCOPED_TRACE(order == ReadOrder::kLogTime ? "log-time order" : "file order");
    RecordingReader reader;
    ASSERT_TRUE(reader.open(file.path, {}, order));
    EXPECT_EQ(reader.ordered(), order == ReadOrder::kLogTime);
    std::vector<std::size_t> kinds;
    std::vector<StampNs> stamps;
    while (true) {
      auto next = reader.next();
      ASSERT_TRUE(next) << next.error().describe();
      if (!next->has_value()) break;
      kinds.push_back((*next)->index());
      if (const auto* other = std::get_if<OtherMessage>(&**next)) {
        EXPECT_EQ(other->topic, kTopicCanFrames);
        EXPECT_EQ(other->data.size(), 4u);
        stamps.push_back(other->log_time_ns);
      } else if (const auto* o = std::get_if<OdometryMessage>(&**next)) {
        stamps.push_back(o->pose.stamp_ns);
      }
    }
    if (order == ReadOrder::kLogTime) {
      EXPECT_EQ(kinds, (std::vector<std::size_t>{1, 1, 3}));
      EXPECT_EQ(stamps, (std::vector<StampNs>{5, 5, 8}));  // payload stamps; log times 4, 5, 8
    } else {
      EXPECT_EQ(kinds, (std::vector<std::size_t>{1, 3, 1}));
    }
    ASSERT_EQ(reader.bad_message_count(), 2u);
    ASSERT_EQ(reader.bad_messages().size(), 2u);
    EXPECT_EQ(reader.bad_messages()[0].index, 1u);
    EXPECT_EQ(reader.bad_messages()[0].topic, kTopicOdometry);
    EXPECT_NE(reader.bad_messages()[0].reason.find("60 bytes, expected 68"), std::string::npos)
        << reader.bad_messages()[0].reason;
    EXPECT_EQ(reader.bad_messages()[1].index, 2u);
    EXPECT_NE(reader.bad_messages()[1].reason.find("for 2 keyframes"), std::string::npos)
        << reader.bad_messages()[1].reason;
    EXPECT_EQ(reader.out_of_order_count(), 1u);
    EXPECT_EQ(reader.end_state(), mcap::EndState::kComplete);
  }
}

TEST(Recording, LogTimeOrderMergesLaggingOdometry) {
  // Odometry is computed from scans, so a live recorder writes it after newer packets.
  TempFile file("lagging.mcap");
  RecordingWriter writer;
  ASSERT_TRUE(writer.open(file.path));
  const std::byte b{1};
  for (StampNs i = 0; i < 50; ++i) {
    ASSERT_TRUE(writer.write_lidar_packet(1000 + 10 * i, {&b, 1}));
    if (i >= 3) {
      ASSERT_TRUE(writer.write_odometry(make_pose(1000 + 10 * (i - 3) + 5, 0.0)));
    }
  }
  ASSERT_TRUE(writer.close());
  EXPECT_EQ(writer.out_of_order_writes(), 47u);
  for (ReadOrder order : {ReadOrder::kLogTime, ReadOrder::kFile}) {
    RecordingReader reader;
    ASSERT_TRUE(reader.open(file.path, {}, order));
    std::vector<StampNs> stamps;
    while (true) {
      auto next = reader.next();
      ASSERT_TRUE(next) << next.error().describe();
      if (!next->has_value()) break;
      if (const auto* p = std::get_if<LidarPacketMessage>(&**next)) stamps.push_back(p->stamp_ns);
      if (const auto* o = std::get_if<OdometryMessage>(&**next)) stamps.push_back(o->pose.stamp_ns);
    }
    ASSERT_EQ(stamps.size(), 97u);
    EXPECT_EQ(std::is_sorted(stamps.begin(), stamps.end()), order == ReadOrder::kLogTime);
    EXPECT_EQ(reader.out_of_order_count(), 47u);
    // Out of order: every message is indexed for the log-time order (none for file order).
    EXPECT_EQ(reader.indexed_messages(), order == ReadOrder::kLogTime ? 97u : 0u);
  }
}

TEST(Recording, AFileCutAfterOpenEndsWithAnErrorAfterTheMessagesBeforeTheCut) {
  // In log-time order already: the reader re-reads record by record from where the scan at
  // open() found the first message. A file cut after that (a copy still being written over, a
  // disk error) must end in an error naming the file ("... file shrank"), not in a quiet,
  // shorter mission.
  TempFile file("cut_after_open.mcap");
  RecordingWriter writer;
  ASSERT_TRUE(writer.open(file.path, RecordingWriterOptions{}));
  std::vector<std::byte> packet(1080);
  constexpr int kPackets = 200;
  for (int i = 0; i < kPackets; ++i) {
    ASSERT_TRUE(writer.write_lidar_packet(1'000'000'000 + StampNs{i} * 1'000'000, packet));
  }
  ASSERT_TRUE(writer.close());
  mcap::ReaderOptions options;
  options.window_bytes = 4096;  // little held: the cut part must be read again
  RecordingReader reader;
  ASSERT_TRUE(reader.open(file.path, options));
  ASSERT_EQ(reader.indexed_messages(), 0u);
  std::filesystem::resize_file(file.path, std::filesystem::file_size(file.path) / 2);
  int packets = 0;
  std::optional<Error> error;
  while (true) {
    auto next = reader.next();
    if (!next) {
      error = std::move(next).error();
      break;
    }
    if (!next->has_value()) break;
    ++packets;
  }
  ASSERT_TRUE(error) << "the cut file ended quietly after " << packets << " packets";
  EXPECT_GT(packets, 0);
  EXPECT_LT(packets, kPackets);
  EXPECT_NE(error->describe().find("cut_after_open.mcap"), std::string::npos) << error->describe();
}

TEST(Recording, NegativeStampsAreRejected) {
  TempFile file("negative.mcap");
  RecordingWriter writer;
  ASSERT_TRUE(writer.open(file.path));
  const std::byte b{1};
  Status s = writer.write_lidar_packet(-5, {&b, 1});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(writer.write_lidar_packet(5, {&b, 1}).ok());
  ASSERT_TRUE(writer.close());
}

TEST(Recording, CrashMidMissionKeepsEverythingBeforeTheBreak) {
  TempFile file("crash.mcap");
  std::vector<std::byte> packet(500, std::byte{9});
  {
    RecordingWriter writer;
    ASSERT_TRUE(writer.open(file.path));
    ASSERT_TRUE(writer.write_scenario("x = 1\n", 7));
    for (int i = 0; i < 100; ++i) {
      ASSERT_TRUE(writer.write_lidar_packet(1000 + i, packet));
      ASSERT_TRUE(writer.write_odometry(make_pose(1000 + i, i)));
    }
    ASSERT_TRUE(writer.flush());
    ASSERT_TRUE(writer.close());
  }
  auto bytes = mcap::test::read_all(file.path);
  // Cut in the middle of the 151st message (a crash while writing it).
  mcap::McapReader probe;
  ASSERT_TRUE(probe.open_bytes(bytes, "probe"));
  mcap::MessageView m;
  std::uint64_t cut = 0;
  while (*probe.next_message(m)) {
    if (m.index == 150) cut = m.file_offset + 20;
  }
  ASSERT_GT(cut, 0u);
  RecordingReader reader;
  ASSERT_TRUE(reader.open_bytes(std::span<const std::byte>(bytes).first(cut), "crash.mcap"));
  std::uint64_t n = 0;
  while (true) {
    auto next = reader.next();
    ASSERT_TRUE(next);
    if (!next->has_value()) break;
    ++n;
  }
  EXPECT_EQ(n, 150u);
  EXPECT_EQ(reader.end_state(), mcap::EndState::kTruncated);
  EXPECT_EQ(reader.truncation().messages_before, 150u);
  auto scenario = reader.scenario();
  ASSERT_TRUE(scenario);
  EXPECT_EQ(scenario->seed, 7u);
}

TEST(Recording, HundredThousandMessagesStreamInBoundedMemory) {
  ASSERT_TRUE(alloc_guard::hooks_installed());
  TempFile file("large.mcap");
  constexpr int kPackets = 100'000;
  std::vector<std::byte> packet(1080);
  constexpr unsigned kSeed = 7;
  std::printf("seed %u\n", kSeed);
  std::mt19937 rng(kSeed);
  for (auto& b : packet) b = static_cast<std::byte>(rng() & 0xFF);
  RecordingWriter writer;
  ASSERT_TRUE(writer.open(file.path));
  const std::uint64_t write_allocations = alloc_guard::count_allocations([&] {
    for (int i = 0; i < kPackets; ++i) {
      packet[0] = static_cast<std::byte>(i & 0xFF);
      if (!writer.write_lidar_packet(StampNs{i} * 100'000, packet)) break;
      if (i % 10 == 0 && !writer.write_odometry(make_pose(StampNs{i} * 100'000, i))) break;
    }
  });
  EXPECT_EQ(write_allocations, 0u);
  ASSERT_TRUE(writer.close());
  EXPECT_EQ(writer.message_count(), static_cast<std::uint64_t>(kPackets + kPackets / 10));

  RecordingReader reader;
  mcap::ReaderOptions options;
  options.window_bytes = 64 * 1024;
  ASSERT_TRUE(reader.open(file.path, options));
  const std::uint64_t file_bytes = reader.mcap().file_size();
  std::printf("file %llu bytes, window %zu bytes\n", static_cast<unsigned long long>(file_bytes),
              options.window_bytes);
  EXPECT_GT(file_bytes, 100'000'000u);
  // The first message comes after the Schema and Channel records, whose strings allocate.
  auto first = reader.next();
  ASSERT_TRUE(first && first->has_value());
  ASSERT_TRUE(std::holds_alternative<LidarPacketMessage>(**first));
  std::uint64_t packets = 1, odometry = 0, max_buffered = 0;
  const std::uint64_t read_allocations = alloc_guard::count_allocations([&] {
    while (true) {
      auto next = reader.next();
      if (!next || !next->has_value()) break;
      if (const auto* p = std::get_if<LidarPacketMessage>(&**next)) {
        if (p->payload[0] != static_cast<std::byte>(packets & 0xFF)) break;
        ++packets;
      } else {
        ++odometry;
      }
      max_buffered = std::max<std::uint64_t>(max_buffered, reader.mcap().buffered_bytes());
    }
  });
  EXPECT_EQ(packets, static_cast<std::uint64_t>(kPackets));
  EXPECT_EQ(odometry, static_cast<std::uint64_t>(kPackets / 10));
  EXPECT_EQ(reader.end_state(), mcap::EndState::kComplete);
  // The memory behaviour: the reader holds one 64 KiB window, never the 100+ MB file, and no
  // per-message index (the file is in log-time order).
  EXPECT_EQ(max_buffered, options.window_bytes);
  EXPECT_EQ(reader.indexed_messages(), 0u);
  EXPECT_EQ(read_allocations, 0u);
}

}  // namespace
}  // namespace sylva::recording
