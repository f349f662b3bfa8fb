// hal::PoseSource: odometry and pose-graph updates from the (external) SLAM system, or from a
// recording replay. Like LidarSource it fills caller-owned, pre-allocated buffers one batch per
// virtual call and never allocates: odometry samples into a span, a pose-graph update's keyframes
// into a caller buffer of fixed capacity.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/base/result.hpp"
#include "core/base/types.hpp"

namespace sylva::hal {

/// What receive() produced.
struct PoseBatch {
  std::size_t odometry_count = 0;  ///< samples written to the odometry span, in stamp order
  bool has_graph = false;          ///< a pose-graph update was written to the graph buffer
  bool ended = false;              ///< a finite source (replay) has handed out everything
};

/// A pose-graph update, written into caller storage.
struct PoseGraphUpdate {
  std::uint64_t graph_version = 0;        ///< increases with every optimisation of the graph
  StampNs log_time_ns = 0;                ///< when the update was received / logged
  std::span<StampedPose> keyframes;       ///< caller buffer: capacity on input
  std::size_t keyframe_count = 0;         ///< keyframes written (stamp order)
  std::uint64_t truncated_keyframes = 0;  ///< keyframes that did not fit (update is incomplete)
};

struct PoseSourceCounters {
  std::uint64_t odometry = 0;
  std::uint64_t graph_updates = 0;
  std::uint64_t bad_messages = 0;       ///< failed to decode (CRC, size, version); dropped
  std::uint64_t truncated_updates = 0;  ///< graph updates larger than the caller buffer
};

class PoseSource {
 public:
  virtual ~PoseSource() = default;

  /// Writes the odometry samples that arrived (up to odometry.size()) and at most one pose-graph
  /// update into `graph` (its keyframes span is the capacity). A batch stops before a graph update
  /// that follows odometry, and after the update, so that the order of odometry and updates is
  /// kept. Waits at most `timeout_ns` for something (0 = poll). Never allocates.
  virtual Result<PoseBatch> receive(std::span<StampedPose> odometry, PoseGraphUpdate& graph,
                                    StampNs timeout_ns) = 0;

  [[nodiscard]] virtual PoseSourceCounters counters() const noexcept = 0;
};

}  // namespace sylva::hal
