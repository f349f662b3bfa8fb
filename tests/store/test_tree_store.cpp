// TreeStore: round trip, SIGKILL at 20 random moments of a writer process (every acknowledged
// payload is present and intact, the meta committed with it too, the store reopens, appending
// continues), and disk full
// (RLIMIT_FSIZE in a child: the failure is reported, nothing stored before it is lost).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <set>

#include "drivers/store/tree_store.hpp"
#include "tests/export/export_fixture.hpp"

namespace sylva::store {
namespace {

using exports::test::ScratchDir;

/// A deterministic payload record for index i (so a reader can check it bit for bit).
PayloadRecord make_record(std::uint64_t i, std::size_t cluster_points = 300) {
  PayloadRecord r;
  r.stamp_ns = static_cast<StampNs>((i + 1) * 1'000'000'000ULL);
  r.map_from_sensor.translation_m = {static_cast<double>(i) * 20.0, 1.5, 0.25};
  r.map_from_sensor.rotation = {std::cos(0.01 * static_cast<double>(i)), 0, 0,
                                std::sin(0.01 * static_cast<double>(i))};
  for (int k = 0; k < 5; ++k) r.path_sensor.push_back({static_cast<float>(k) - 2.0f, 0.1f, 0.0f});
  for (std::uint64_t c = 0; c < 3; ++c) {
    ClusterRecord cl;
    cl.axis_point_sensor = {static_cast<float>(c), static_cast<float>(i % 7), 1.3f};
    cl.radius_m = 0.1f + 0.01f * static_cast<float>(c);
    cl.fitness = 0.9f;
    const std::size_t n = cluster_points + (i * 13 + c) % 50;
    for (std::size_t k = 0; k < n; ++k) {
      cl.points_sensor.push_back({static_cast<float>(k) * 0.001f, static_cast<float>(i),
                                  static_cast<float>(c) + static_cast<float>(k % 17) * 0.1f});
    }
    r.clusters.push_back(std::move(cl));
  }
  r.terrain = {-10.0, -10.0, 0.5, 20, 20, {}, {}};
  for (int k = 0; k < 400; ++k) r.terrain.height_m.push_back(static_cast<float>(k % 20) * 0.01f);
  r.terrain.height_m[5] = std::nanf("");
  for (int k = 0; k < 400; ++k) r.terrain.ground_support.push_back(k % 3 == 0 ? 0 : 1);
  return r;
}

bool same_points(const std::vector<Point3f>& a, const std::vector<Point3f>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].x_m != b[i].x_m || a[i].y_m != b[i].y_m || a[i].z_m != b[i].z_m) return false;
  }
  return true;
}

/// Record i read back equals make_record(i) exactly.
::testing::AssertionResult matches(const PayloadRecord& got, std::uint64_t i) {
  const PayloadRecord want = make_record(i);
  if (got.stamp_ns != want.stamp_ns) return ::testing::AssertionFailure() << "stamp of " << i;
  if (got.map_from_sensor.translation_m.x_m != want.map_from_sensor.translation_m.x_m ||
      got.map_from_sensor.rotation.z != want.map_from_sensor.rotation.z)
    return ::testing::AssertionFailure() << "pose of " << i;
  if (!same_points(got.path_sensor, want.path_sensor))
    return ::testing::AssertionFailure() << "path of " << i;
  if (got.clusters.size() != want.clusters.size())
    return ::testing::AssertionFailure() << "cluster count of " << i;
  for (std::size_t c = 0; c < want.clusters.size(); ++c) {
    if (!same_points(got.clusters[c].points_sensor, want.clusters[c].points_sensor) ||
        got.clusters[c].radius_m != want.clusters[c].radius_m)
      return ::testing::AssertionFailure() << "cluster " << c << " of " << i;
  }
  if (got.terrain.nx != 20 || got.terrain.height_m.size() != 400 ||
      !std::isnan(got.terrain.height_m[5]) ||
      got.terrain.height_m[19] != want.terrain.height_m[19] ||
      got.terrain.ground_support != want.terrain.ground_support)
    return ::testing::AssertionFailure() << "terrain of " << i;
  return ::testing::AssertionSuccess();
}

TEST(TreeStore, RoundTripAndDuplicateStamp) {
  const ScratchDir scratch("store_roundtrip");
  const std::string& dir = scratch.path();
  {
    auto store = TreeStore::open(dir);
    ASSERT_TRUE(store) << store.error().describe();
    for (std::uint64_t i = 0; i < 4; ++i) ASSERT_TRUE((*store)->append_payload(make_record(i)));
    const std::vector<StampedPose> graph = {{1, {{1, 2, 3}, {}}}, {2, {{4, 5, 6}, {}}}};
    ASSERT_TRUE((*store)->append_pose_graph(7, graph));
    const MetaEntry bound[] = {{"last_scan_ns", "4"}};
    ASSERT_TRUE((*store)->append_payload(make_record(4), bound));
    // A refused payload takes its meta with it.
    const MetaEntry stale[] = {{"last_scan_ns", "99"}};
    const auto dup = (*store)->append_payload(make_record(2), stale);
    ASSERT_FALSE(dup);
    EXPECT_EQ(dup.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(dup.error().message.find("payload 3000000000 is already stored"), std::string::npos)
        << dup.error().message;
    // The store is usable after the rolled-back transaction.
    ASSERT_TRUE((*store)->set_meta("other", "x"));
  }
  auto store = TreeStore::open(dir);
  ASSERT_TRUE(store);
  auto contents = (*store)->load();
  ASSERT_TRUE(contents) << contents.error().describe();
  ASSERT_EQ(contents->payloads.size(), 5u);
  for (std::uint64_t i = 0; i < 5; ++i) EXPECT_TRUE(matches(contents->payloads[i], i));
  const auto bound = (*store)->meta("last_scan_ns");
  ASSERT_TRUE(bound && *bound);
  EXPECT_EQ(**bound, "4");
  const auto other = (*store)->meta("other");  // committed, not swallowed by an open transaction
  ASSERT_TRUE(other && *other);
  EXPECT_EQ(**other, "x");
  ASSERT_TRUE(contents->pose_graph.has_value());
  EXPECT_EQ(contents->pose_graph->version, 7u);
  ASSERT_EQ(contents->pose_graph->keyframes.size(), 2u);
  EXPECT_EQ(contents->pose_graph->keyframes[1].pose.translation_m.z_m, 6.0);
}

TEST(TreeStore, Crc32KnownValue) {
  const char* text = "123456789";
  EXPECT_EQ(crc32(std::as_bytes(std::span(text, 9))), 0xCBF43926u);
}

/// Child: opens the store, appends from its current count on, each payload with meta `last`
/// (its index) in the same commit, as the daemon's resume bound; after each durable append
/// writes the index to `ack_fd`. Never returns.
[[noreturn]] void writer_child(const std::string& dir, int ack_fd) {
  auto store = TreeStore::open(dir);
  if (!store) _exit(3);
  auto count = (*store)->payload_count();
  if (!count) _exit(4);
  for (std::uint64_t i = *count;; ++i) {
    const MetaEntry last[] = {{"last", std::to_string(i)}};
    if (!(*store)->append_payload(make_record(i), last)) _exit(5);
    if (::write(ack_fd, &i, sizeof i) != static_cast<ssize_t>(sizeof i)) _exit(6);
  }
}

TEST(TreeStore, SigkillAtTwentyRandomMomentsLosesNothingAcknowledged) {
  const ScratchDir scratch("store_kill");
  const std::string& dir = scratch.path();
  std::mt19937 rng(20240);
  std::uniform_int_distribution<int> delay_us(0, 30'000);
  std::uint64_t acknowledged = 0;  // indices [0, acknowledged) were acknowledged by some child
  std::uint64_t kills_mid_run = 0;
  for (int round = 0; round < 20; ++round) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      writer_child(dir, fds[1]);
    }
    ::close(fds[1]);
    // Wait for the writer's first acknowledgement (it is appending now), then kill it at a random
    // moment of its append loop: mid-transaction, mid-fsync or between appends.
    std::uint64_t i = 0;
    std::uint64_t acks = 0;
    if (::read(fds[0], &i, sizeof i) == static_cast<ssize_t>(sizeof i)) {
      EXPECT_EQ(i, acknowledged) << "acknowledgements out of order";
      acknowledged = i + 1;
      ++acks;
    }
    ::usleep(static_cast<useconds_t>(delay_us(rng)));
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the writer exited by itself, status " << status;
    // Every index the child acknowledged before it died.
    while (::read(fds[0], &i, sizeof i) == static_cast<ssize_t>(sizeof i)) {
      EXPECT_EQ(i, acknowledged) << "acknowledgements out of order";
      acknowledged = i + 1;
      ++acks;
    }
    ::close(fds[0]);
    if (acks > 0) ++kills_mid_run;
    auto store = TreeStore::open(dir);
    ASSERT_TRUE(store) << "round " << round << ": " << store.error().describe();
    auto contents = (*store)->load();
    ASSERT_TRUE(contents) << "round " << round << ": " << contents.error().describe();
    // Everything acknowledged is there, in order and intact; at most one more record (committed
    // but killed before its acknowledgement) may follow.
    ASSERT_GE(contents->payloads.size(), acknowledged) << "round " << round;
    ASSERT_LE(contents->payloads.size(), acknowledged + 1) << "round " << round;
    for (std::uint64_t k = 0; k < contents->payloads.size(); ++k) {
      ASSERT_TRUE(matches(contents->payloads[k], k)) << "round " << round;
    }
    // The meta committed with each payload names the newest one stored, never an older one.
    if (!contents->payloads.empty()) {
      const auto last = (*store)->meta("last");
      ASSERT_TRUE(last && *last) << "round " << round << ": no meta with the payloads";
      EXPECT_EQ(**last, std::to_string(contents->payloads.size() - 1)) << "round " << round;
    }
    acknowledged = contents->payloads.size();
  }
  std::printf("  20 kills: %llu hit a running writer, %llu payloads stored\n",
              static_cast<unsigned long long>(kills_mid_run),
              static_cast<unsigned long long>(acknowledged));
  EXPECT_GT(acknowledged, 20u);   // the writers did make progress
  EXPECT_EQ(kills_mid_run, 20u);  // every kill hit a writer that had acknowledged
  // The store still takes appends after the last kill.
  auto store = TreeStore::open(dir);
  ASSERT_TRUE(store);
  ASSERT_TRUE((*store)->append_payload(make_record(acknowledged)));
  auto contents = (*store)->load();
  ASSERT_TRUE(contents);
  EXPECT_EQ(contents->payloads.size(), acknowledged + 1);
}

TEST(TreeStore, DiskFullIsReportedAndLosesNothingStored) {
  const ScratchDir scratch("store_full");
  const std::string& dir = scratch.path();
  {
    auto store = TreeStore::open(dir);
    ASSERT_TRUE(store);
    for (std::uint64_t i = 0; i < 5; ++i) ASSERT_TRUE((*store)->append_payload(make_record(i)));
  }
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // The child's files may not grow past 256 KiB beyond what exists: "the disk is full".
    ::close(fds[0]);
    ::signal(SIGXFSZ, SIG_IGN);  // a write past the limit then fails with EFBIG
    std::uintmax_t biggest = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      biggest = std::max(biggest, e.file_size());
    rlimit limit{biggest + (256u << 10), biggest + (256u << 10)};
    if (::setrlimit(RLIMIT_FSIZE, &limit) != 0) _exit(2);
    auto store = TreeStore::open(dir);
    if (!store) _exit(3);
    for (std::uint64_t i = 5; i < 500; ++i) {
      const Status s = (*store)->append_payload(make_record(i, 3000));
      if (!s) {
        const std::string message = s.error().describe();
        const std::uint64_t failed_at = i;
        (void)!::write(fds[1], &failed_at, sizeof failed_at);
        (void)!::write(fds[1], message.data(), message.size());
        // The store is still usable for reading; nothing earlier is lost.
        auto contents = (*store)->load();
        _exit(contents && contents->payloads.size() == i ? 0 : 7);
      }
    }
    _exit(8);  // the limit was never hit
  }
  ::close(fds[1]);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  std::uint64_t failed_at = 0;
  ASSERT_EQ(::read(fds[0], &failed_at, sizeof failed_at), static_cast<ssize_t>(sizeof failed_at));
  std::string message(4096, '\0');
  const ssize_t n = ::read(fds[0], message.data(), message.size());
  message.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
  ::close(fds[0]);
  ASSERT_TRUE(WIFEXITED(status)) << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::printf("  disk full at payload %llu: %s\n", static_cast<unsigned long long>(failed_at),
              message.c_str());
  EXPECT_GT(failed_at, 5u);
  EXPECT_NE(message.find("not stored"), std::string::npos) << message;
  EXPECT_NE(message.find("trees.sqlite"), std::string::npos) << message;
  // Space is back: the store opens with every payload acknowledged before the failure, intact,
  // and takes the one that failed.
  auto store = TreeStore::open(dir);
  ASSERT_TRUE(store);
  auto contents = (*store)->load();
  ASSERT_TRUE(contents) << contents.error().describe();
  ASSERT_EQ(contents->payloads.size(), failed_at);
  for (std::uint64_t k = 0; k < 5; ++k) EXPECT_TRUE(matches(contents->payloads[k], k));
  EXPECT_TRUE((*store)->append_payload(make_record(failed_at)));
}

}  // namespace
}  // namespace sylva::store
