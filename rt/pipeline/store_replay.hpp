// The Mission and the TreeStore: recording every payload durably while a mission runs, and
// rebuilding the mission's state (Tree Manager, global terrain, poses, reconstructions) from a
// store, for `sylva export --store` and for a daemon resuming after a crash.
//
// A rebuilt state poses every cluster with the newest stored pose graph (extended by the stored
// payload poses after its last keyframe), re-associates the clusters in one pass, blends the
// stored local terrains and reconstructs every tree that meets the coverage criteria (or all of
// them), with the same seeds as the Mission. It equals the live mission's final state up to the
// order of association (a live Tree Manager associated each payload under the poses of its time
// and then realigned): see docs/EXPORTS.md for the measured difference.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/algo/circle_fit.hpp"
#include "core/mapping/pose_graph_view.hpp"
#include "core/stem/stem_reconstruction.hpp"
#include "core/tree/tree_manager.hpp"
#include "drivers/store/tree_store.hpp"
#include "rt/pipeline/global_terrain.hpp"
#include "rt/pipeline/marteloscope_adapter.hpp"
#include "rt/pipeline/mission.hpp"

namespace sylva {

/// The store record of an observed payload.
store::PayloadRecord to_store_record(const PayloadObservation& observation);

/// Appends every payload of `mission` to `store` as it completes, and the pose graph whenever its
/// version changed. A failed append (disk full) is counted and reported once per error message;
/// the mission goes on, and what was stored before stays intact.
class StoreRecorder {
 public:
  StoreRecorder(store::TreeStore& store, Mission& mission);
  /// The final pose graph and the mission attributes (output offset, reconstruct-all).
  Status finish(const Point3d& output_offset_m, bool reconstruct_all);
  /// Marks the mission as ended (a daemon that starts on this store begins a new one).
  Status mark_finished();
  [[nodiscard]] std::uint64_t appended() const { return appended_; }
  [[nodiscard]] std::uint64_t failures() const { return failures_; }
  [[nodiscard]] const std::string& last_error() const { return last_error_; }

 private:
  void on_payload(const PayloadObservation& observation);
  store::TreeStore& store_;
  Mission& mission_;
  std::uint64_t stored_pose_version_ = 0;
  std::uint64_t appended_ = 0;
  std::uint64_t failures_ = 0;
  std::string last_error_;
};

/// Where a restarted daemon resumes: a store's contents, the newest scan its payloads hold
/// (meta `last_scan_ns`, committed with each payload), and whether the mission ended (meta
/// `finished`).
struct ResumePoint {
  store::StoreContents contents;
  StampNs last_scan_ns = 0;
  bool finished = false;
};
Result<ResumePoint> load_resume_point(const store::TreeStore& store);

// The pieces a rebuilt state (ReplayedMission) and a resumed one (Mission::resume) share.

/// The poses of a stored mission, sorted by stamp: the newest stored pose graph's keyframes (when
/// `use_graph`), then the stored payload poses after its last keyframe (the map-frame poses the
/// mission used for them).
std::vector<StampedPose> stored_keyframes(const store::StoreContents& contents, bool use_graph);

/// What associate_stored_clusters() put into a Tree Manager.
struct StoredClusterCounts {
  std::uint64_t payloads = 0;
  std::uint64_t clusters = 0;  ///< associated
  std::uint64_t rejected = 0;  ///< refused by the Tree Manager
};
/// Adds every stored payload and its clusters to `trees` in append order, each payload's clusters
/// posed as the mission posed them (its stored pose). The caller realigns under its poses after.
Result<StoredClusterCounts> associate_stored_clusters(const store::StoreContents& contents,
                                                      TreeManager& trees);

/// A stored local terrain as a grid; nullopt when the payload had none.
std::optional<TerrainGrid> stored_terrain(const store::GridRecord& grid);

/// A mission state rebuilt from a store.
class ReplayedMission {
 public:
  ReplayedMission();
  ~ReplayedMission();
  ReplayedMission(const ReplayedMission&) = delete;
  ReplayedMission& operator=(const ReplayedMission&) = delete;

  /// Rebuilds from `contents` (see the file comment). reconstruct_all: every tree, whatever its
  /// coverage (a static scan).
  Status rebuild(const store::StoreContents& contents, const SylvaConfig& config,
                 bool reconstruct_all);
  /// Opens DIR, loads it and rebuilds, with the stored attributes (offset, reconstruct-all).
  Status rebuild_from(const std::string& store_directory, const SylvaConfig& config);

  [[nodiscard]] MissionState state();
  [[nodiscard]] const TreeManager& trees() const { return trees_; }
  [[nodiscard]] const std::vector<TreeResult>& results() const { return results_; }
  [[nodiscard]] std::uint64_t payloads() const { return payloads_; }
  [[nodiscard]] std::uint64_t clusters_rejected() const { return clusters_rejected_; }

 private:
  TreeManager trees_;
  GlobalTerrain terrain_;
  PoseGraphView poses_;
  std::vector<TreeResult> results_;
  StemCurveSlots curves_;
  Point3d output_offset_m_{};
  std::uint64_t payloads_ = 0;
  std::uint64_t clusters_rejected_ = 0;
};

}  // namespace sylva
