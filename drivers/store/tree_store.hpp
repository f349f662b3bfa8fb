// TreeStore: the crash-safe store of a mission's results, one record per payload, in SQLite (WAL
// journal, synchronous=FULL) in the daemon's state directory. Why SQLite rather than an
// append-only log: docs/EXPORTS.md.
//
// A payload record holds what the Tree Manager keeps of the payload (its stamp, its pose at
// processing, its sensor path for coverage, its clusters in the payload's sensor frame) and the
// payload's local terrain, so that the Tree Manager and the global terrain can be rebuilt from the
// store alone (rt/pipeline/store_replay.hpp). Pose-graph updates are stored too; the newest one
// poses the rebuilt clusters. append_payload() returns once the record is durable (the SQLite
// commit has been fsync'ed); a record is checked against its CRC-32 when loaded.
// Disk full: the append fails with kIo, the transaction is rolled back, everything committed
// before stays intact, and a later append can succeed when space is back.
// Uses core/base types only. Not thread-safe: one owner at a time (in the daemon the mission
// thread, through the payload observer, then the main thread after the threads have joined).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/base/result.hpp"
#include "core/base/types.hpp"
#include "drivers/io/crc32.hpp"

namespace sylva::store {

/// A stem cluster as the Tree Manager stores it (payload sensor frame).
struct ClusterRecord {
  Point3f axis_point_sensor{};
  float radius_m = 0.0f;
  float fitness = 0.0f;
  std::vector<Point3f> points_sensor;
};

/// A height grid (the payload's local terrain, gravity-aligned sensor frame); NaN = unknown.
struct GridRecord {
  double origin_x_m = 0.0;
  double origin_y_m = 0.0;
  double resolution_m = 1.0;
  std::uint32_t nx = 0;
  std::uint32_t ny = 0;
  std::vector<float> height_m;
  /// Per node, 1 where ground points support the height (TerrainGrid::ground_support); empty
  /// when unknown (blobs of version 1).
  std::vector<std::uint8_t> ground_support;
};

struct PayloadRecord {
  StampNs stamp_ns = 0;
  Pose map_from_sensor{};            ///< the pose the payload was processed with
  std::vector<Point3f> path_sensor;  ///< the sensor path, for coverage
  std::vector<ClusterRecord> clusters;
  GridRecord terrain;
};

struct PoseGraphRecord {
  std::uint64_t version = 0;
  std::vector<StampedPose> keyframes;
};

/// A mission attribute (TreeStore::set_meta, TreeStore::append_payload).
struct MetaEntry {
  std::string key;
  std::string value;
};

/// Everything a store holds, in append order.
struct StoreContents {
  std::vector<PayloadRecord> payloads;
  std::optional<PoseGraphRecord> pose_graph;  ///< the newest
};

class TreeStore {
 public:
  /// Opens (creating when absent) DIR/trees.sqlite. A store left by a crash opens as it was at
  /// its last commit (SQLite replays or discards the WAL).
  static Result<std::unique_ptr<TreeStore>> open(const std::string& directory);
  ~TreeStore();
  TreeStore(const TreeStore&) = delete;
  TreeStore& operator=(const TreeStore&) = delete;

  /// Appends one payload and sets `meta` (key/value pairs, as set_meta) in the same commit:
  /// a crash leaves both or neither (the daemon's resume bound must never lag its payloads).
  /// Returns once it is durable. kInvalidArgument for a stamp already stored; kIo (disk full,
  /// I/O error); on any error nothing of this call is stored.
  Status append_payload(const PayloadRecord& record, std::span<const MetaEntry> meta = {});
  /// Stores a pose-graph update (replacing older ones), durably.
  Status append_pose_graph(std::uint64_t version, std::span<const StampedPose> keyframes);
  /// Sets a mission attribute (e.g. the output offset), durably.
  Status set_meta(const std::string& key, const std::string& value);
  /// A mission attribute; nullopt when never set.
  [[nodiscard]] Result<std::optional<std::string>> meta(const std::string& key) const;
  /// Reads every record back, checking each against its CRC-32 (kParse names a corrupt one).
  [[nodiscard]] Result<StoreContents> load() const;
  [[nodiscard]] Result<std::uint64_t> payload_count() const;
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  struct Db;
  TreeStore(std::string path, std::unique_ptr<Db> db);
  std::string path_;
  std::unique_ptr<Db> db_;
};

/// CRC-32 of `bytes`, continuing from `crc` (drivers/io/crc32.hpp).
using io::crc32;

}  // namespace sylva::store
