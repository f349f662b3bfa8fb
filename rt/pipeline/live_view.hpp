// The live view's documents: a pure function from the mission's state (and the runtime's status
// of the latest payload) to the JSON bodies the HTTP server serves (drivers/http/live_server.hpp).
// No I/O, no clock, no threads: the caller measures what it must (time, free disk) and passes it
// in, so the same state always gives the same text. docs/RUNTIME.md ("Live view") lists the fields.
//
// Trees are the tree list's (export_tree in marteloscope_adapter.hpp: alive, and listed by
// tree_listing(), rt/pipeline/mission.hpp, whose rules it does not repeat), map frame, each in
// one of three states:
//   reconstructed  has a reconstruction; `dbh_m` (null when the stem had no fit at 1.3 m)
//   waiting        the coverage criteria (reconstruction.coverage_angle_rad and
//                  coverage_distance_m) are not met yet; `missing_angle_deg`/`missing_distance_m`
//   detected       the criteria are met but there is no reconstruction (yet): deferred by the
//                  scheduler, or the fit failed (`attempted`: true)
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rt/pipeline/config_loader.hpp"
#include "rt/pipeline/marteloscope_adapter.hpp"
#include "rt/pipeline/mission.hpp"

namespace sylva {

/// What the runtime knows about the mission beyond its state: the latest payload's timing against
/// its deadline, the scheduler, what was dropped, the disk. Filled on the mission thread.
struct LiveStatus {
  std::uint64_t version = 0;                 ///< increases with every published snapshot
  std::int64_t published_unix_ms = 0;        ///< wall clock when the snapshot was built
  bool finished = false;                     ///< the mission has ended (finish() done)
  std::uint64_t payloads = 0;                ///< payloads processed so far
  bool have_payload = false;                 ///< `payload` and `payload_latency_s` are set
  PayloadTiming payload{};                   ///< the latest payload's stages
  double payload_latency_s = 0.0;            ///< complete -> its clusters in the tree database
  double payload_deadline_s = 0.0;           ///< scheduler.payload_deadline_s
  std::string degradation_level = "normal";  ///< the scheduler's current step
  std::string highest_level = "normal";
  std::uint64_t deadline_misses = 0;
  std::uint64_t scans_dropped_ingest = 0;     ///< no scan slot / ring space at ingest
  std::uint64_t scans_dropped_by_ladder = 0;  ///< the scheduler's last step and the safeguard
  std::uint64_t payloads_dropped = 0;         ///< by the scheduler's last step
  std::uint64_t payloads_without_pose = 0;    ///< MissionCounters::payloads_skipped_no_pose
  std::uint64_t payload_errors = 0;           ///< MissionCounters::payload_errors
  std::string disk_path;                      ///< the output folder
  double disk_free_mb = -1.0;                 ///< < 0: unknown
  double disk_warning_free_mb = 0.0;          ///< live_view.disk_warning_free_mb
  std::vector<std::string> mission_warnings;  ///< Mission::warnings(), newest last (a tail)
};

struct LiveViewDocumentsText {
  std::string status_json;
  std::string trees_json;
  std::string trajectory_json;
  std::string terrain_json;
};

/// One tree of the trees document (what the page draws); also what the tests compare.
struct LiveTree {
  std::uint32_t id = 0;
  const char* state = "detected";  ///< "detected", "waiting" or "reconstructed"
  exports::ExportTree tree;
  double max_sensor_distance_m = 0.0;
  double missing_angle_deg = 0.0;
  double missing_distance_m = 0.0;
  bool attempted = false;  ///< a reconstruction ran (and failed, when not reconstructed)
};

/// The trees of the tree list with their live state (ascending id).
std::vector<LiveTree> live_trees(const MissionState& state, const SylvaConfig& config);

/// All four documents of one snapshot.
LiveViewDocumentsText build_live_view(const MissionState& state, const LiveStatus& status,
                                      const SylvaConfig& config);

/// The terrain grid averaged down to at most `max_cells` per side (live_view.terrain_max_cells).
TerrainGrid coarse_terrain(const TerrainGrid& grid, std::uint32_t max_cells);

}  // namespace sylva
