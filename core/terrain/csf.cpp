// Csf: inverted cloud, IHV per node with nearest-node filling, Verlet cloth, classification.
#include "core/terrain/csf.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace sylva {
namespace {

bool finite(const Point3f& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.z_m);
}

std::string fmt(double v) {
  std::string s = std::to_string(v);
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

}  // namespace

Status Csf::configure(std::size_t max_points, const TerrainConfig& config, std::uint32_t max_cells,
                      std::size_t lanes) {
  if (lanes < 1 || lanes > kMaxLanes) {
    return fail(ErrorCode::kInvalidArgument, "csf: lanes: expected 1 .. " +
                                                 std::to_string(kMaxLanes) + ", found " +
                                                 std::to_string(lanes));
  }
  if (!(config.cloth_resolution_m > 0.0) || !std::isfinite(config.cloth_resolution_m)) {
    return fail(ErrorCode::kInvalidArgument, "terrain.cloth_resolution_m: expected > 0, found " +
                                                 fmt(config.cloth_resolution_m));
  }
  if (config.rigidness < 1 || config.rigidness > 3) {
    return fail(ErrorCode::kInvalidArgument,
                "terrain.rigidness: expected 1, 2 or 3, found " + std::to_string(config.rigidness));
  }
  if (!(config.time_step_s > 0.0) || config.iterations < 1 || !(config.class_threshold_m > 0.0)) {
    return fail(ErrorCode::kInvalidArgument,
                "terrain: expected time_step_s > 0, iterations >= 1, class_threshold_m > 0");
  }
  config_ = config;
  max_points_ = max_points;
  max_cells_ = max_cells == 0 ? config.max_cloth_cells : max_cells;
  const std::size_t cells = max_cells_;
  labels_.assign(max_points, kLabelNonGround);
  ihv_.assign(cells, 0.0f);
  z_.assign(cells, 0.0f);
  z_old_.assign(cells, 0.0f);
  movable_.assign(cells, 0);
  column_nearest_.assign(cells, -1);
  scratch_index_.assign(cells + 1, 0);
  scratch_bound_.assign(cells + 1, 0.0f);
  lanes_ = lanes;
  lane_ihv_.assign((lanes - 1) * cells, 0.0f);
  lane_support_.assign((lanes - 1) * cells, 0);
  chunks_.assign(kChunksPerLane * lanes, Chunk{});
  chunk_count_ = 0;
  cloth_ = TerrainGrid{};
  cloth_.height_m.reserve(cells);
  cloth_.ground_support.reserve(cells);
  return ok_status();
}

std::uint64_t Csf::cells_needed(double extent_x_m, double extent_y_m, double resolution_m,
                                std::uint32_t* nx, std::uint32_t* ny) {
  const double fx = std::floor(std::max(0.0, extent_x_m) / resolution_m) + 1.0 + 2.0 * kMarginCells;
  const double fy = std::floor(std::max(0.0, extent_y_m) / resolution_m) + 1.0 + 2.0 * kMarginCells;
  constexpr double kLimit = 4.0e9;  // keeps the casts below defined for absurd boxes
  const double cx = std::min(fx, kLimit), cy = std::min(fy, kLimit);
  if (nx != nullptr) *nx = static_cast<std::uint32_t>(cx);
  if (ny != nullptr) *ny = static_cast<std::uint32_t>(cy);
  const double cells = cx * cy;
  return cells >= 1.8e19 ? std::numeric_limits<std::uint64_t>::max()
                         : static_cast<std::uint64_t>(cells);
}

void Csf::fill_empty_cells(std::uint32_t nx, std::uint32_t ny) {
  // Exact Euclidean nearest filled node (Felzenszwalb & Huttenlocher's two-pass distance
  // transform, keeping the argmin): along columns first, then the lower envelope of parabolas
  // along each row.
  for (std::uint32_t ix = 0; ix < nx; ++ix) {
    std::int32_t last = -1;
    for (std::uint32_t iy = 0; iy < ny; ++iy) {
      const std::size_t c = static_cast<std::size_t>(iy) * nx + ix;
      if (!std::isnan(ihv_[c])) last = static_cast<std::int32_t>(iy);
      column_nearest_[c] = last;
    }
    std::int32_t next = -1;
    for (std::uint32_t iy = ny; iy-- > 0;) {
      const std::size_t c = static_cast<std::size_t>(iy) * nx + ix;
      const auto y = static_cast<std::int32_t>(iy);
      if (!std::isnan(ihv_[c])) next = y;
      if (next >= 0 && (column_nearest_[c] < 0 || next - y < y - column_nearest_[c])) {
        column_nearest_[c] = next;
      }
    }
  }
  std::uint32_t* v = scratch_index_.data();
  float* bound = scratch_bound_.data();
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (std::uint32_t iy = 0; iy < ny; ++iy) {
    const std::size_t row = static_cast<std::size_t>(iy) * nx;
    const auto f = [&](std::uint32_t q) {
      const double d = static_cast<double>(iy) - column_nearest_[row + q];
      return d * d;
    };
    std::int64_t k = -1;
    for (std::uint32_t q = 0; q < nx; ++q) {
      if (column_nearest_[row + q] < 0) continue;
      if (k < 0) {
        k = 0;
        v[0] = q;
        bound[0] = -kInf;
        bound[1] = kInf;
        continue;
      }
      const double fq = f(q) + static_cast<double>(q) * q;
      double s = 0.0;
      for (;;) {
        const std::uint32_t p = v[k];
        s = (fq - (f(p) + static_cast<double>(p) * p)) / (2.0 * (static_cast<double>(q) - p));
        if (s <= static_cast<double>(bound[k]) && k > 0) {
          --k;
          continue;
        }
        break;
      }
      ++k;
      v[k] = q;
      bound[k] = static_cast<float>(s);
      bound[k + 1] = kInf;
    }
    if (k < 0) continue;  // cannot happen when any node is filled
    std::int64_t j = 0;
    for (std::uint32_t x = 0; x < nx; ++x) {
      while (static_cast<double>(bound[j + 1]) < static_cast<double>(x)) ++j;
      if (!std::isnan(ihv_[row + x])) continue;
      const std::uint32_t q = v[j];
      const auto src_row = static_cast<std::size_t>(column_nearest_[row + q]);
      // The source is an originally filled node; rows are only ever written at empty nodes.
      ihv_[row + x] = ihv_[src_row * nx + q];
    }
  }
}

std::uint64_t Csf::smooth_slopes(std::uint32_t nx, std::uint32_t ny) {
  // Breadth-first from the movable particles that touch a fixed one: a movable particle hanging
  // within kSmoothingThreshold_m of its IHV is fixed onto it, and its movable neighbours are
  // examined in turn. movable_ 2 marks "queued".
  std::uint32_t* queue = scratch_index_.data();
  std::size_t head = 0, tail = 0;
  const std::size_t cells = static_cast<std::size_t>(nx) * ny;
  const auto touches_fixed = [&](std::uint32_t ix, std::uint32_t iy) {
    const std::size_t c = static_cast<std::size_t>(iy) * nx + ix;
    return (ix > 0 && movable_[c - 1] == 0) || (ix + 1 < nx && movable_[c + 1] == 0) ||
           (iy > 0 && movable_[c - nx] == 0) || (iy + 1 < ny && movable_[c + nx] == 0);
  };
  for (std::uint32_t iy = 0; iy < ny; ++iy) {
    for (std::uint32_t ix = 0; ix < nx; ++ix) {
      const std::size_t c = static_cast<std::size_t>(iy) * nx + ix;
      if (movable_[c] == 1 && touches_fixed(ix, iy)) queue[tail++] = static_cast<std::uint32_t>(c);
    }
  }
  for (std::size_t i = 0; i < tail; ++i) movable_[queue[i]] = 2;
  std::uint64_t fixed = 0;
  while (head < tail) {
    const std::uint32_t c = queue[head++];
    if (std::abs(z_[c] - ihv_[c]) >= kSmoothingThreshold_m) {
      movable_[c] = 1;
      continue;
    }
    z_[c] = ihv_[c];
    movable_[c] = 0;
    ++fixed;
    const std::uint32_t ix = c % nx, iy = c / nx;
    const std::uint32_t neighbours[4] = {ix > 0 ? c - 1 : c, ix + 1 < nx ? c + 1 : c,
                                         iy > 0 ? c - nx : c, iy + 1 < ny ? c + nx : c};
    for (const std::uint32_t n : neighbours) {
      if (n != c && movable_[n] == 1 && tail < cells) {
        movable_[n] = 2;
        queue[tail++] = n;
      }
    }
  }
  return fixed;
}

void Csf::make_chunks(std::size_t points, std::size_t lanes) {
  const std::size_t count = lanes == 1 ? 1 : std::min(chunks_.size(), kChunksPerLane * lanes);
  chunk_count_ = count;
  for (std::size_t c = 0; c < count; ++c) {
    chunks_[c] = Chunk{};
    chunks_[c].begin = points * c / count;
    chunks_[c].end = points * (c + 1) / count;
  }
}

void Csf::bounds_task(void* context, std::size_t chunk, std::size_t /*lane*/) {
  const PassContext& ctx = *static_cast<const PassContext*>(context);
  Chunk& k = ctx.self->chunks_[chunk];
  k.lo_x = k.lo_y = std::numeric_limits<double>::infinity();
  k.hi_x = k.hi_y = -k.lo_x;
  k.top = -std::numeric_limits<float>::infinity();  // highest inverted point
  for (std::size_t i = k.begin; i < k.end; ++i) {
    const Point3f& p = ctx.cloud[i];
    ctx.self->labels_[i] = kLabelNonGround;
    if (!finite(p)) {
      ++k.non_finite;
      continue;
    }
    k.lo_x = std::min(k.lo_x, static_cast<double>(p.x_m));
    k.hi_x = std::max(k.hi_x, static_cast<double>(p.x_m));
    k.lo_y = std::min(k.lo_y, static_cast<double>(p.y_m));
    k.hi_y = std::max(k.hi_y, static_cast<double>(p.y_m));
    k.top = std::max(k.top, -p.z_m);
  }
}

namespace {

std::size_t node_of(const Point3f& p, double origin_x, double origin_y, double inv_res,
                    std::uint32_t nx) {
  const auto ix = static_cast<std::size_t>(std::lround((p.x_m - origin_x) * inv_res));
  const auto iy = static_cast<std::size_t>(std::lround((p.y_m - origin_y) * inv_res));
  return iy * nx + ix;
}

}  // namespace

void Csf::heights_task(void* context, std::size_t chunk, std::size_t lane) {
  const PassContext& ctx = *static_cast<const PassContext*>(context);
  Csf& self = *ctx.self;
  const Chunk& k = self.chunks_[chunk];
  const Grid& g = ctx.grid;
  // Lane 0 writes ihv_ itself, the others their own copies (the maxima are merged afterwards).
  float* ihv = lane == 0 ? self.ihv_.data() : self.lane_ihv_.data() + (lane - 1) * self.max_cells_;
  for (std::size_t i = k.begin; i < k.end; ++i) {
    const Point3f& p = ctx.cloud[i];
    if (!finite(p)) continue;
    float& h = ihv[node_of(p, g.origin_x, g.origin_y, g.inv_res, g.nx)];
    if (std::isnan(h) || -p.z_m > h) h = -p.z_m;
  }
}

void Csf::labels_task(void* context, std::size_t chunk, std::size_t lane) {
  const PassContext& ctx = *static_cast<const PassContext*>(context);
  Csf& self = *ctx.self;
  Chunk& k = self.chunks_[chunk];
  const Grid& g = ctx.grid;
  std::uint8_t* support = lane == 0 ? self.cloth_.ground_support.data()
                                    : self.lane_support_.data() + (lane - 1) * self.max_cells_;
  const double threshold = self.config_.class_threshold_m;
  for (std::size_t i = k.begin; i < k.end; ++i) {
    const Point3f& p = ctx.cloud[i];
    if (!finite(p)) continue;
    const auto h = self.cloth_.height_at(p.x_m, p.y_m);
    if (h && std::abs(static_cast<double>(p.z_m) - *h) < threshold) {
      self.labels_[i] = kLabelGround;
      support[node_of(p, g.origin_x, g.origin_y, g.inv_res, g.nx)] = 1;
      ++k.ground;
    }
  }
}

Result<CsfResult> Csf::process(std::span<const Point3f> cloud, const CsfShouldStop& should_stop,
                               TaskRunner* runner) {
  if (cloud.size() > max_points_) {
    return fail(ErrorCode::kCapacity, "csf: " + std::to_string(cloud.size()) +
                                          " points exceed the configured capacity of " +
                                          std::to_string(max_points_));
  }
  CsfResult result;
  CsfStats& stats = result.stats;
  stats.input = cloud.size();
  result.labels = std::span<const std::uint8_t>(labels_.data(), cloud.size());
  result.cloth = &cloth_;

  TaskRunner in_order;
  TaskRunner& tasks = runner != nullptr && runner->lanes() <= lanes_ ? *runner : in_order;
  make_chunks(cloud.size(), tasks.lanes());
  PassContext context{this, cloud, {}};
  // Pass 1: the bounding box, the highest inverted point, every label non-ground.
  tasks.run(chunk_count_, &Csf::bounds_task, &context);
  double lo_x = std::numeric_limits<double>::infinity(), lo_y = lo_x;
  double hi_x = -lo_x, hi_y = -lo_x;
  float top = -std::numeric_limits<float>::infinity();
  for (std::size_t c = 0; c < chunk_count_; ++c) {
    const Chunk& k = chunks_[c];
    lo_x = std::min(lo_x, k.lo_x);
    hi_x = std::max(hi_x, k.hi_x);
    lo_y = std::min(lo_y, k.lo_y);
    hi_y = std::max(hi_y, k.hi_y);
    top = std::max(top, k.top);
    stats.non_finite += k.non_finite;
  }
  cloth_.nx = cloth_.ny = 0;
  cloth_.height_m.clear();
  cloth_.ground_support.clear();
  if (stats.non_finite == cloud.size()) {
    stats.non_ground = cloud.size();
    return result;
  }

  const double res = config_.cloth_resolution_m;
  std::uint32_t nx = 0, ny = 0;
  const std::uint64_t cells = cells_needed(hi_x - lo_x, hi_y - lo_y, res, &nx, &ny);
  if (cells > max_cells_) {
    return fail(ErrorCode::kCapacity,
                "csf: the bounding box of " + fmt(hi_x - lo_x) + " m x " + fmt(hi_y - lo_y) +
                    " m needs " + std::to_string(nx) + " x " + std::to_string(ny) + " = " +
                    std::to_string(cells) + " cloth cells at " + fmt(res) +
                    " m, more than max_cloth_cells = " + std::to_string(max_cells_));
  }
  const std::size_t n_cells = static_cast<std::size_t>(cells);
  const double origin_x = lo_x - kMarginCells * res, origin_y = lo_y - kMarginCells * res;
  context.grid = Grid{origin_x, origin_y, 1.0 / res, nx};
  const std::size_t extra_lanes = tasks.lanes() - 1;

  // Pass 2, inverted height values: the highest inverted point at each node (each lane's own
  // maxima, then the maxima of those), then nearest-node filling.
  constexpr float kUnknown = std::numeric_limits<float>::quiet_NaN();
  std::fill_n(ihv_.begin(), n_cells, kUnknown);
  for (std::size_t l = 0; l < extra_lanes; ++l) {
    std::fill_n(lane_ihv_.begin() + static_cast<std::ptrdiff_t>(l * max_cells_), n_cells, kUnknown);
  }
  tasks.run(chunk_count_, &Csf::heights_task, &context);
  for (std::size_t l = 0; l < extra_lanes; ++l) {
    const float* lane_ihv = lane_ihv_.data() + l * max_cells_;
    for (std::size_t c = 0; c < n_cells; ++c) {
      if (!std::isnan(lane_ihv[c]) && (std::isnan(ihv_[c]) || lane_ihv[c] > ihv_[c])) {
        ihv_[c] = lane_ihv[c];
      }
    }
  }
  for (std::size_t c = 0; c < n_cells; ++c) {
    if (std::isnan(ihv_[c])) ++stats.filled_cells;
  }
  if (stats.filled_cells > 0) fill_empty_cells(nx, ny);

  // The cloth starts just above the highest inverted point, every particle movable.
  const float start = top + 0.05f;
  std::fill_n(z_.begin(), n_cells, start);
  std::fill_n(z_old_.begin(), n_cells, start);
  std::fill_n(movable_.begin(), n_cells, std::uint8_t{1});

  const double gravity_step = kGravity * config_.time_step_s * config_.time_step_s;
  // Eq. 4 of the CSF paper: two movable neighbours meet halfway, a movable particle beside a fixed
  // one moves half of the difference; repeated RI times per step, that is 1/2, 3/4 or 7/8.
  const auto spring = [&](std::size_t a, std::size_t b) {
    const bool ma = movable_[a] != 0, mb = movable_[b] != 0;
    if (ma && mb) {
      const float mid = 0.5f * (z_[a] + z_[b]);
      z_[a] = mid;
      z_[b] = mid;
    } else if (ma) {
      z_[a] += 0.5f * (z_[b] - z_[a]);
    } else if (mb) {
      z_[b] += 0.5f * (z_[a] - z_[b]);
    }
  };

  for (std::int32_t iter = 0; iter < config_.iterations; ++iter) {
    // Gravity: a Verlet step of every movable particle. z_old_ keeps the position before it.
    for (std::size_t c = 0; c < n_cells; ++c) {
      if (!movable_[c]) continue;
      const float now = z_[c];
      z_[c] = static_cast<float>(now + (now - z_old_[c]) * (1.0 - kDamping) - gravity_step);
      z_old_[c] = now;
    }
    // Internal forces: RI sweeps over the springs to the four neighbours, alternating the sweep
    // direction between passes so that no side of the cloth pulls harder than the other. The
    // order is the same in every iteration: alternating it between iterations as well (to also
    // balance RI = 1) made the cloth oscillate by more than the convergence threshold.
    for (std::int32_t pass = 0; pass < config_.rigidness; ++pass) {
      if (pass % 2 == 0) {
        for (std::uint32_t iy = 0; iy < ny; ++iy) {
          const std::size_t row = static_cast<std::size_t>(iy) * nx;
          for (std::uint32_t ix = 0; ix < nx; ++ix) {
            if (ix + 1 < nx) spring(row + ix, row + ix + 1);
            if (iy + 1 < ny) spring(row + ix, row + ix + nx);
          }
        }
      } else {
        for (std::uint32_t iy = ny; iy-- > 0;) {
          const std::size_t row = static_cast<std::size_t>(iy) * nx;
          for (std::uint32_t ix = nx; ix-- > 0;) {
            if (ix > 0) spring(row + ix, row + ix - 1);
            if (iy > 0) spring(row + ix, row + ix - nx);
          }
        }
      }
    }
    // Collision with the inverted terrain, and the largest displacement of this iteration.
    double max_step = 0.0;
    for (std::size_t c = 0; c < n_cells; ++c) {
      if (!movable_[c]) continue;
      if (z_[c] <= ihv_[c]) {
        z_[c] = ihv_[c];
        movable_[c] = 0;
      }
      max_step = std::max(max_step, static_cast<double>(std::abs(z_[c] - z_old_[c])));
    }
    stats.iterations_run = iter + 1;
    stats.last_max_displacement_m = max_step;
    if (max_step < kConvergence_m) {
      stats.converged = true;
      break;
    }
    if (should_stop && (iter + 1) % kStopPollIterations == 0 && should_stop()) {
      stats.stopped_early = true;
      break;
    }
  }
  if (config_.slope_smoothing) stats.smoothed_particles = smooth_slopes(nx, ny);

  // The cloth in true heights, then the labels from its bilinear height under each point.
  cloth_.origin_x_m = origin_x;
  cloth_.origin_y_m = origin_y;
  cloth_.resolution_m = res;
  cloth_.nx = nx;
  cloth_.ny = ny;
  cloth_.height_m.resize(n_cells);  // within the capacity reserved by configure()
  for (std::size_t c = 0; c < n_cells; ++c) cloth_.height_m[c] = -z_[c];
  cloth_.ground_support.assign(n_cells, std::uint8_t{0});  // within the reserved capacity
  // Pass 3: the labels (each lane marks its own ground support, OR-ed afterwards).
  for (std::size_t l = 0; l < extra_lanes; ++l) {
    std::fill_n(lane_support_.begin() + static_cast<std::ptrdiff_t>(l * max_cells_), n_cells,
                std::uint8_t{0});
  }
  tasks.run(chunk_count_, &Csf::labels_task, &context);
  for (std::size_t l = 0; l < extra_lanes; ++l) {
    const std::uint8_t* lane_support = lane_support_.data() + l * max_cells_;
    for (std::size_t c = 0; c < n_cells; ++c) cloth_.ground_support[c] |= lane_support[c];
  }
  for (std::size_t c = 0; c < chunk_count_; ++c) stats.ground += chunks_[c].ground;
  stats.non_ground = stats.input - stats.ground;
  return result;
}

}  // namespace sylva
