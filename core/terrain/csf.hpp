// Csf: the Cloth Simulation Filter (Zhang et al. 2016, Remote Sensing 8(6):501) that splits a
// payload into ground and non-ground points and yields the cloth as a TerrainGrid (Sec. III-B).
//
// The cloud is turned upside down and a cloth of particles, one per grid node, falls onto it under
// gravity (Verlet steps of time_step_s). Internal springs pull each particle towards its four
// neighbours' heights; rigidness 1/2/3 moves a movable particle next to an immovable one by
// 1/2, 3/4 or 7/8 of the height difference (the paper's displacement rule repeated RI times). A
// particle that reaches the inverted height value (IHV) of its node stops there for good. The IHV
// of a node is the highest inverted point (the lowest true point) among the points nearest to that
// node; nodes without a point take the IHV of the Euclidean-nearest node that has one (exact 2-D
// distance transform). The published code fills them from the next filled node along a scanline,
// which on slopes leaves the cloth metres below the ground. Optional slope smoothing snaps
// still-movable particles that hang within 0.3 m of their IHV next to fixed ones. Points within
// class_threshold_m of the cloth are ground.
//
// configure() sizes every buffer (about 25 bytes per cloth cell, 5 more per lane beyond the first,
// plus 1 byte per point); process() never allocates for inputs within capacity. Its three passes
// over the points (bounding box, inverted heights, labels) run as chunks on a TaskRunner when one
// is given; each reduces what the chunks found with min, max, OR and sums, so the result is the
// same on any number of lanes. The core never reads a clock: a caller-supplied
// should_stop callable, polled every kStopPollIterations iterations, ends the simulation early.
// Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "core/base/buffer_bytes.hpp"
#include "core/base/result.hpp"
#include "core/base/task_runner.hpp"
#include "core/base/types.hpp"
#include "core/config.hpp"
#include "core/terrain/terrain_grid.hpp"

namespace sylva {

/// Per-point labels of Csf.
inline constexpr std::uint8_t kLabelGround = 0;
inline constexpr std::uint8_t kLabelNonGround = 1;

struct CsfStats {
  std::uint64_t input = 0;
  std::uint64_t ground = 0;
  std::uint64_t non_ground = 0;  ///< includes the non-finite points
  std::uint64_t non_finite = 0;  ///< labelled non-ground
  std::int32_t iterations_run = 0;
  bool converged = false;      ///< the largest particle displacement fell below kConvergence_m
  bool stopped_early = false;  ///< should_stop returned true
  double last_max_displacement_m = 0.0;
  std::uint64_t smoothed_particles = 0;  ///< fixed by slope smoothing
  std::uint64_t filled_cells = 0;        ///< cloth nodes without a point, IHV from the nearest
};

/// What process() returns; the spans and the grid point into the Csf and stay valid until the next
/// process() or configure().
struct CsfResult {
  std::span<const std::uint8_t> labels;  ///< aligned with the input: kLabelGround / kLabelNonGround
  const TerrainGrid* cloth = nullptr;    ///< the cloth in the cloud's frame (true heights)
  CsfStats stats{};
};

/// Polled every kStopPollIterations iterations; returning true stops the simulation.
using CsfShouldStop = std::function<bool()>;

class Csf {
 public:
  /// Cells of margin around the bounding box (the published code's buffer).
  static constexpr std::uint32_t kMarginCells = 2;
  static constexpr std::int32_t kStopPollIterations = 8;
  /// The simulation has converged when no particle moved more than this in one iteration.
  static constexpr double kConvergence_m = 0.005;
  /// Gravity acceleration and Verlet damping of the published code (the paper gives neither).
  static constexpr double kGravity = 0.2;
  static constexpr double kDamping = 0.01;
  /// Slope smoothing fixes a movable particle hanging closer than this above its IHV.
  static constexpr double kSmoothingThreshold_m = 0.3;

  /// Sizes the buffers for clouds of up to `max_points` and cloths of up to `max_cells` cells
  /// (0: config.max_cloth_cells). kInvalidArgument for parameters out of their domain.
  /// `lanes`: the most lanes a runner given to process() may have (more: the passes run in order).
  Status configure(std::size_t max_points, const TerrainConfig& config, std::uint32_t max_cells = 0,
                   std::size_t lanes = 1);

  /// Cloth nodes (nx, ny) that a cloud with this XY extent needs at `resolution_m`.
  static std::uint64_t cells_needed(double extent_x_m, double extent_y_m, double resolution_m,
                                    std::uint32_t* nx = nullptr, std::uint32_t* ny = nullptr);

  /// Classifies `cloud`. kCapacity when it has more points than configured or its bounding box
  /// needs more cloth cells than configured (the message gives the box and the cells needed).
  /// `runner` (optional) runs the passes over the points.
  Result<CsfResult> process(std::span<const Point3f> cloud, const CsfShouldStop& should_stop = {},
                            TaskRunner* runner = nullptr);

  [[nodiscard]] const TerrainConfig& config() const noexcept { return config_; }
  /// Nodes of the largest cloth configure() sized for.
  [[nodiscard]] std::uint32_t max_cells() const noexcept { return max_cells_; }
  /// The bytes configure() sized (for the memory budget).
  [[nodiscard]] std::uint64_t buffer_bytes() const noexcept {
    return sylva::buffer_bytes_of(labels_, ihv_, z_, z_old_, movable_, column_nearest_,
                                  scratch_index_, scratch_bound_, cloth_.height_m,
                                  cloth_.ground_support, lane_ihv_, lane_support_);
  }
  /// The inverted height value of every cloth node after process() (row-major, like the cloth);
  /// for tests and diagnostics.
  [[nodiscard]] std::span<const float> inverted_heights() const noexcept {
    return {ihv_.data(), static_cast<std::size_t>(cloth_.nx) * cloth_.ny};
  }

 private:
  /// What one chunk of a pass over the points found (reduced in chunk order).
  struct Chunk {
    std::size_t begin = 0, end = 0;
    double lo_x = 0.0, hi_x = 0.0, lo_y = 0.0, hi_y = 0.0;
    float top = 0.0f;
    std::uint64_t non_finite = 0, ground = 0;
  };
  /// The cloth's placement, for the passes after the bounding box.
  struct Grid {
    double origin_x = 0.0, origin_y = 0.0, inv_res = 1.0;
    std::uint32_t nx = 0;
  };
  struct PassContext {
    Csf* self;
    std::span<const Point3f> cloud;
    Grid grid;
  };
  static constexpr std::size_t kChunksPerLane = 4;
  static constexpr std::size_t kMaxLanes = 64;
  static void bounds_task(void* context, std::size_t chunk, std::size_t lane);
  static void heights_task(void* context, std::size_t chunk, std::size_t lane);
  static void labels_task(void* context, std::size_t chunk, std::size_t lane);
  /// Splits [0, points) into the chunks of a runner with `lanes` lanes.
  void make_chunks(std::size_t points, std::size_t lanes);
  void fill_empty_cells(std::uint32_t nx, std::uint32_t ny);
  std::uint64_t smooth_slopes(std::uint32_t nx, std::uint32_t ny);

  TerrainConfig config_{};
  std::size_t max_points_ = 0;
  std::uint32_t max_cells_ = 0;
  std::vector<std::uint8_t> labels_;
  std::vector<float> ihv_;    ///< per node: inverted height value (-z), NaN while unknown
  std::vector<float> z_;      ///< per node: inverted cloth height
  std::vector<float> z_old_;  ///< per node: height one step ago (Verlet)
  std::vector<std::uint8_t> movable_;
  std::vector<std::int32_t> column_nearest_;  ///< distance transform: nearest filled row per node
  std::vector<std::uint32_t> scratch_index_;  ///< envelope vertices, then the smoothing queue
  std::vector<float> scratch_bound_;          ///< envelope boundaries
  std::size_t lanes_ = 1;
  std::vector<float> lane_ihv_;             ///< per lane beyond the first: its own ihv_
  std::vector<std::uint8_t> lane_support_;  ///< per lane beyond the first: ground support
  std::vector<Chunk> chunks_;               ///< kChunksPerLane x lanes (at most)
  std::size_t chunk_count_ = 0;
  TerrainGrid cloth_;
};

}  // namespace sylva
