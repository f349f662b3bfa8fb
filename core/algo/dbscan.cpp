// DBSCAN over a hashed grid with cell = eps: a neighbourhood is at most 27 (9 planar) cells.
#include "core/algo/dbscan.hpp"

#include <algorithm>
#include <string>

namespace sylva {

Dbscan::Dbscan(const SegmentationConfig& config, std::size_t max_points, bool planar)
    : Dbscan(config.dbscan_eps_m, config.dbscan_min_points, max_points, planar) {}

Dbscan::Dbscan(double eps_m, std::int32_t min_points, std::size_t max_points, bool planar)
    : eps_m_(eps_m),
      min_points_(std::max<std::int32_t>(min_points, 1)),
      planar_(planar),
      grid_(max_points),
      core_(max_points, 0),
      stack_(max_points, 0),
      unlabelled_(grid_.bucket_capacity(), 0) {}

void Dbscan::core_task(void* context, std::size_t task, std::size_t /*lane*/) {
  const CoreTask& t = *static_cast<const CoreTask*>(context);
  const std::size_t n = t.points.size();
  t.self->mark_core_points(t.points, t.labels, n * task / t.chunks, n * (task + 1) / t.chunks);
}

void Dbscan::mark_core_points(std::span<const Point3f> points, std::span<std::int32_t> labels,
                              std::size_t begin, std::size_t end) {
  const auto eps = static_cast<float>(eps_m_);
  const auto min_points = static_cast<std::uint32_t>(min_points_);
  for (std::size_t i = begin; i < end; ++i) {
    labels[i] = kNoise;
    core_[i] = 0;
    if (!grid_.is_indexed(static_cast<std::uint32_t>(i))) continue;
    const Point3f& p = points[i];
    // Only "at least min_points" matters: counting stops there (most of the cost in dense bands).
    core_[i] = grid_.count_within(p.x_m, p.y_m, p.z_m, eps, min_points) >= min_points ? 1 : 0;
  }
}

Result<DbscanStats> Dbscan::cluster(std::span<const Point3f> points, std::span<std::int32_t> labels,
                                    std::span<std::uint32_t> cluster_sizes, TaskRunner* runner) {
  if (labels.size() != points.size()) {
    return fail(ErrorCode::kInvalidArgument,
                "dbscan: labels: expected " + std::to_string(points.size()) + " entries, found " +
                    std::to_string(labels.size()));
  }
  if (points.size() > grid_.capacity()) {
    return fail(ErrorCode::kCapacity, "dbscan: points: expected at most " +
                                          std::to_string(grid_.capacity()) + ", found " +
                                          std::to_string(points.size()));
  }
  if (!(eps_m_ > 0.0)) {
    return fail(ErrorCode::kInvalidArgument, "dbscan: eps_m: expected > 0");
  }
  const auto eps = static_cast<float>(eps_m_);
  if (!grid_.build(points, eps, planar_)) {
    return fail(ErrorCode::kInternal, "dbscan: grid build failed");
  }
  DbscanStats stats;
  stats.non_finite_points = grid_.non_finite();
  const std::size_t n = points.size();
  // Pass 1: core points, independent per point (each task writes its own chunk).
  if (runner != nullptr && runner->lanes() > 1 && n > 0) {
    CoreTask context{this, points, labels, runner->lanes() * kCoreChunksPerLane};
    runner->run(context.chunks, &Dbscan::core_task, &context);
  } else {
    mark_core_points(points, labels, 0, n);
  }
  // Pass 2: grow each cluster completely from its lowest-index unlabelled core point, so a border
  // point takes the first cluster that reaches it.
  constexpr std::int32_t kUnassigned = kNoise;
  // Unlabelled points per hash bucket: a bucket at zero has nothing left to claim, so expansions
  // skip it (exact: the callback would ignore all of its points). Dense stems get cheap this way.
  std::fill_n(unlabelled_.begin(), grid_.bucket_count(), 0u);  // this build's table only
  for (std::size_t i = 0; i < n; ++i) {
    if (grid_.is_indexed(static_cast<std::uint32_t>(i))) {
      ++unlabelled_[grid_.bucket_of_point(static_cast<std::uint32_t>(i))];
    }
  }
  auto claim = [&](std::uint32_t q, std::int32_t c) {
    labels[q] = c;
    --unlabelled_[grid_.bucket_of_point(q)];
  };
  auto nothing_left = [&](std::uint32_t bucket) { return unlabelled_[bucket] == 0; };
  std::int32_t next_cluster = 0;
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (!core_[seed] || labels[seed] != kUnassigned) continue;
    const std::int32_t c = next_cluster++;
    std::uint32_t size = 1;
    std::size_t top = 0;
    claim(static_cast<std::uint32_t>(seed), c);
    stack_[top++] = static_cast<std::uint32_t>(seed);
    while (top > 0) {
      const Point3f& p = points[stack_[--top]];
      grid_.for_each_within_unless(
          p.x_m, p.y_m, p.z_m, eps, nothing_left, [&](std::uint32_t q, float) {
            if (labels[q] != kUnassigned) return;
            claim(q, c);
            ++size;
            if (core_[q]) stack_[top++] = q;  // each point is pushed at most once: top <= n
          });
    }
    const auto index = static_cast<std::size_t>(c);
    if (index < cluster_sizes.size()) {
      cluster_sizes[index] = size;
    } else {
      ++stats.unsized_clusters;
    }
  }
  stats.clusters = static_cast<std::size_t>(next_cluster);
  for (std::size_t i = 0; i < n; ++i) stats.noise_points += labels[i] == kNoise ? 1u : 0u;
  return stats;
}

}  // namespace sylva
