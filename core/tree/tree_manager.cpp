// TreeManager (see tree_manager.hpp).
#include "core/tree/tree_manager.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "core/geometry/pose_math.hpp"

namespace sylva {
namespace {

/// How close two stem axes must be to be one stem: the configured distance, or, for thick stems,
/// the sum of their radii (two stems cannot overlap, so overlapping circles are one stem seen
/// twice with axis points a few centimetres off).
double reach(double configured_m, double radius_a_m, double radius_b_m) {
  return std::max(configured_m, radius_a_m + radius_b_m);
}

Point3d transform(const Eigen::Isometry3d& t, const Point3f& p) {
  const Eigen::Vector3d q = t * Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
  return {q.x(), q.y(), q.z()};
}

double distance_xy(const Point3d& a, const Point3d& b) {
  return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
}

/// `p` (sensor frame) plus `lever_m` along the map's vertical, in the sensor frame of
/// `map_from_sensor`.
Point3f above_along_map_vertical(const Eigen::Isometry3d& map_from_sensor, const Point3f& p,
                                 float lever_m) {
  const Eigen::Vector3d up = map_from_sensor.linear().transpose() * Eigen::Vector3d::UnitZ();
  return {static_cast<float>(p.x_m + lever_m * up.x()),
          static_cast<float>(p.y_m + lever_m * up.y()),
          static_cast<float>(p.z_m + lever_m * up.z())};
}

}  // namespace

Status TreeManager::configure(const TreeManagerConfig& config,
                              const ReconstructionConfig& reconstruction, double range_crop_m,
                              const TreeManagerCapacity& capacity) {
  if (!(config.cluster_quantum_m > 0.0)) {
    return fail(ErrorCode::kInvalidArgument, "tree_manager.cluster_quantum_m must be positive");
  }
  config_ = config;
  reconstruction_ = reconstruction;
  range_crop_m_ = range_crop_m;
  trees_.allocate(capacity.max_trees);
  clusters_.allocate(capacity.max_clusters);
  points_.allocate(capacity.max_cluster_points);
  payloads_.allocate(capacity.max_payloads);
  path_samples_.allocate(capacity.max_path_samples);
  bearing_scratch_.allocate(capacity.max_path_samples);
  tree_touched_.allocate(capacity.max_trees);
  shift_low_.allocate(capacity.max_trees);
  shift_high_.allocate(capacity.max_trees);
  shift_sum_.allocate(capacity.max_trees);
  rigid_moves_.allocate(capacity.max_trees);
  stats_ = {};
  return {};
}

Status TreeManager::add_payload(StampNs payload_stamp_ns, std::span<const Point3f> path_sensor) {
  if (!payloads_.empty() && payload_stamp_ns <= payloads_.back().stamp_ns) {
    return fail(ErrorCode::kInvalidArgument, "payload " + std::to_string(payload_stamp_ns) +
                                                 " is not newer than the last payload " +
                                                 std::to_string(payloads_.back().stamp_ns));
  }
  if (payloads_.full() || path_samples_.size() + path_sensor.size() > path_samples_.capacity()) {
    return fail(ErrorCode::kCapacity, "tree manager: payload or path-sample capacity exhausted (" +
                                          std::to_string(payloads_.capacity()) + " payloads, " +
                                          std::to_string(path_samples_.capacity()) + " samples)");
  }
  PayloadRecord record{payload_stamp_ns, static_cast<std::uint32_t>(path_samples_.size()),
                       static_cast<std::uint32_t>(path_sensor.size())};
  for (const Point3f& p : path_sensor) (void)path_samples_.try_push_back(p);
  (void)payloads_.try_push_back(record);
  return {};
}

std::optional<std::uint32_t> TreeManager::payload_index(StampNs stamp_ns) const {
  const auto it =
      std::lower_bound(payloads_.begin(), payloads_.end(), stamp_ns,
                       [](const PayloadRecord& r, StampNs s) { return r.stamp_ns < s; });
  if (it == payloads_.end() || it->stamp_ns != stamp_ns) return std::nullopt;
  return static_cast<std::uint32_t>(it - payloads_.begin());
}

const TreeRecord* TreeManager::tree(std::uint32_t id) const {
  if (id >= trees_.size() || !trees_[id].alive) return nullptr;
  return &trees_[id];
}

std::uint32_t TreeManager::alive_tree_count() const {
  std::uint32_t n = 0;
  for (const TreeRecord& t : trees_) n += t.alive ? 1u : 0u;
  return n;
}

std::optional<std::uint32_t> TreeManager::nearest_tree(const Point3d& p, double radius_m,
                                                       double probe_radius_m,
                                                       std::uint32_t exclude) const {
  std::optional<std::uint32_t> best;
  double best_d = std::numeric_limits<double>::infinity();
  for (const TreeRecord& t : trees_) {
    if (!t.alive || t.id == exclude) continue;
    const double d = distance_xy(t.position_map, p);
    if (!radii_agree(probe_radius_m, t.mean_radius_m)) continue;
    if (d <= reach(radius_m, probe_radius_m, t.mean_radius_m) && d < best_d) {
      best_d = d;
      best = t.id;
    }
  }
  return best;
}

bool TreeManager::radii_agree(double a_m, double b_m) const {
  const double limit = config_.association_max_radius_ratio;
  if (!(limit > 0.0) || !(a_m > 0.0) || !(b_m > 0.0)) return true;
  return std::max(a_m, b_m) <= limit * std::min(a_m, b_m);
}

std::uint32_t TreeManager::new_tree() {
  const auto id = static_cast<std::uint32_t>(trees_.size());
  TreeRecord* t = trees_.try_emplace_back();
  t->id = id;
  t->alive = true;
  return id;
}

void TreeManager::attach(std::uint32_t cluster, std::uint32_t tree_id) {
  TreeRecord& t = trees_[tree_id];
  StoredCluster& c = clusters_[cluster];
  c.tree_id = tree_id;
  c.next_in_tree = kNoIndex;
  // A tree's list runs in cluster order and one payload's clusters are stored together, so a
  // payload's clusters are adjacent in it: a new payload shows as a change from the last one.
  if (t.last_cluster == kNoIndex) {
    t.first_cluster = cluster;
    ++t.payload_count;
  } else {
    if (clusters_[t.last_cluster].payload_index != c.payload_index) ++t.payload_count;
    clusters_[t.last_cluster].next_in_tree = cluster;
  }
  t.last_cluster = cluster;
  ++t.cluster_count;
}

void TreeManager::update_position(std::uint32_t tree_id) {
  TreeRecord& t = trees_[tree_id];
  double x = 0, y = 0, z = 0, r = 0;
  std::uint32_t n = 0;
  for (std::uint32_t c = t.first_cluster; c != kNoIndex; c = clusters_[c].next_in_tree) {
    x += clusters_[c].axis_map.x_m;
    y += clusters_[c].axis_map.y_m;
    z += clusters_[c].axis_map.z_m;
    r += clusters_[c].radius_m;
    ++n;
  }
  if (n > 0) {
    t.position_map = {x / n, y / n, z / n};
    t.mean_radius_m = r / n;
  }
}

Result<std::uint32_t> TreeManager::add_cluster(const ClusterInput& cluster,
                                               const PoseGraphView& poses) {
  const auto pose = poses.pose_at(cluster.payload_stamp_ns);
  const auto payload = payload_index(cluster.payload_stamp_ns);
  if (!pose || !payload) {
    ++stats_.clusters_rejected_no_pose;
    return fail(ErrorCode::kNotFound,
                "cluster of payload " + std::to_string(cluster.payload_stamp_ns) + ": " +
                    (!pose ? "no pose in the pose graph" : "unknown payload"));
  }
  if (clusters_.full() || trees_.full() ||
      points_.size() + cluster.points_sensor.size() > points_.capacity()) {
    ++stats_.clusters_rejected_capacity;
    return fail(ErrorCode::kCapacity,
                "tree manager: capacity exhausted (tree_manager.max_clusters = " +
                    std::to_string(clusters_.capacity()) +
                    ", max_cluster_points = " + std::to_string(points_.capacity()) +
                    ", max_trees = " + std::to_string(trees_.capacity()) + "): the cluster of " +
                    std::to_string(cluster.points_sensor.size()) + " points is not stored");
  }
  StoredCluster stored;
  stored.payload_stamp_ns = cluster.payload_stamp_ns;
  stored.payload_index = *payload;
  stored.first_point = static_cast<std::uint32_t>(points_.size());
  stored.point_count = static_cast<std::uint32_t>(cluster.points_sensor.size());
  stored.axis_point_sensor = cluster.axis_point_sensor;
  stored.radius_m = cluster.radius_m;
  double ax = 0, ay = 0, az = 0;
  for (const Point3f& p : cluster.points_sensor) {
    ax += p.x_m;
    ay += p.y_m;
    az += p.z_m;
  }
  const double n = std::max<double>(1.0, static_cast<double>(cluster.points_sensor.size()));
  stored.anchor_sensor = {static_cast<float>(ax / n), static_cast<float>(ay / n),
                          static_cast<float>(az / n)};
  const double inv_quantum = 1.0 / config_.cluster_quantum_m;
  auto quantise = [&](float v, float anchor) {
    const double q = std::round((static_cast<double>(v) - anchor) * inv_quantum);
    if (q > 32767.0 || q < -32767.0) ++stats_.points_clipped;
    return static_cast<std::int16_t>(std::clamp(q, -32767.0, 32767.0));
  };
  for (const Point3f& p : cluster.points_sensor) {
    (void)points_.try_push_back({quantise(p.x_m, stored.anchor_sensor.x_m),
                                 quantise(p.y_m, stored.anchor_sensor.y_m),
                                 quantise(p.z_m, stored.anchor_sensor.z_m)});
  }
  const Eigen::Isometry3d map_from_sensor = to_isometry(*pose);
  stored.tilt_point_sensor =
      above_along_map_vertical(map_from_sensor, stored.axis_point_sensor, kTiltLever);
  stored.axis_map = transform(map_from_sensor, stored.axis_point_sensor);
  stored.tilt_map = transform(map_from_sensor, stored.tilt_point_sensor);
  const auto index = static_cast<std::uint32_t>(clusters_.size());
  (void)clusters_.try_push_back(stored);

  const auto tree_id =
      nearest_tree(stored.axis_map, config_.association_radius_m, stored.radius_m, kNoIndex)
          .value_or(kNoIndex);
  const std::uint32_t id = tree_id == kNoIndex ? new_tree() : tree_id;
  attach(index, id);
  trees_[id].reconstructed = false;
  update_position(id);
  ++stats_.clusters_added;
  return id;
}

void TreeManager::rebuild_lists() {
  for (TreeRecord& t : trees_) {
    t.first_cluster = t.last_cluster = kNoIndex;
    t.cluster_count = 0;
    t.payload_count = 0;
  }
  for (std::uint32_t c = 0; c < clusters_.size(); ++c) attach(c, clusters_[c].tree_id);
}

std::uint32_t TreeManager::realign(const PoseGraphView& poses, bool follow_rigid_moves) {
  ++stats_.realignments;
  // 1. Re-pose every cluster; note the trees whose clusters moved (1), and the box of their
  // clusters' shifts.
  constexpr std::uint8_t kShifted = 1, kRegrouped = 2;
  FixedVector<std::uint8_t>& moved = tree_touched_;
  moved.clear();
  (void)moved.try_resize(moved.capacity());  // one flag per possible tree, all 0
  std::fill(moved.begin(), moved.end(), std::uint8_t{0});
  const std::size_t tree_count = moved.size();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  shift_low_.clear();
  shift_high_.clear();
  (void)shift_low_.try_resize(tree_count);
  (void)shift_high_.try_resize(tree_count);
  std::fill(shift_low_.begin(), shift_low_.end(), Point3d{kInf, kInf, kInf});
  std::fill(shift_high_.begin(), shift_high_.end(), Point3d{-kInf, -kInf, -kInf});
  shift_sum_.clear();
  (void)shift_sum_.try_resize(tree_count);
  std::fill(shift_sum_.begin(), shift_sum_.end(), Point3d{});
  const bool aligned = reconstruction_.align_clusters_on_axis;
  rigid_moves_.clear();
  const auto widen = [&](std::uint32_t tree, const Point3d& d) {
    Point3d& lo = shift_low_[tree];
    Point3d& hi = shift_high_[tree];
    lo = {std::min(lo.x_m, d.x_m), std::min(lo.y_m, d.y_m), std::min(lo.z_m, d.z_m)};
    hi = {std::max(hi.x_m, d.x_m), std::max(hi.y_m, d.y_m), std::max(hi.z_m, d.z_m)};
  };
  for (StoredCluster& c : clusters_) {
    const auto pose = poses.pose_at(c.payload_stamp_ns);
    if (!pose) {
      // Not re-posed: it cannot be said to move with the others.
      if (c.tree_id < tree_count) {
        widen(c.tree_id, {-kInf, -kInf, -kInf});
        widen(c.tree_id, {kInf, kInf, kInf});
      }
      continue;
    }
    const Eigen::Isometry3d iso = to_isometry(*pose);
    const Point3d now = transform(iso, c.axis_point_sensor);
    const Point3d tilt = transform(iso, c.tilt_point_sensor);
    const Point3d d{now.x_m - c.axis_map.x_m, now.y_m - c.axis_map.y_m, now.z_m - c.axis_map.z_m};
    const double shift = std::hypot(d.x_m, d.y_m, d.z_m);
    if (c.tree_id < tree_count) {
      if (shift >= config_.realign_min_shift_m) moved[c.tree_id] = kShifted;
      // The axis point's shift and that of a point kTiltLever above it: a rotation (a tilt of the
      // correction) widens the box by the lever times the angle. When reconstruction aligns each
      // cluster on its tree's axis point, a cluster's own horizontal shift never reaches the
      // stem (the alignment takes it out), so the box holds what remains: the vertical shift,
      // and the tilt point's shift relative to the axis point's.
      const Point3d dt{tilt.x_m - c.tilt_map.x_m, tilt.y_m - c.tilt_map.y_m,
                       tilt.z_m - c.tilt_map.z_m};
      if (aligned) {
        widen(c.tree_id, {0.0, 0.0, d.z_m});
        widen(c.tree_id, {dt.x_m - d.x_m, dt.y_m - d.y_m, dt.z_m});
        Point3d& sum = shift_sum_[c.tree_id];
        sum = {sum.x_m + d.x_m, sum.y_m + d.y_m, sum.z_m + d.z_m};
      } else {
        widen(c.tree_id, d);
        widen(c.tree_id, dt);
      }
    }
    c.axis_map = now;
    c.tilt_map = tilt;
  }
  for (TreeRecord& t : trees_) {
    if (t.alive) update_position(t.id);
  }
  // 2. Clusters that no longer fit their tree go to the nearest tree that fits, or a new one.
  bool lists_changed = false;
  for (std::uint32_t i = 0; i < clusters_.size(); ++i) {
    StoredCluster& c = clusters_[i];
    if (distance_xy(c.axis_map, trees_[c.tree_id].position_map) <=
        reach(config_.association_radius_m, c.radius_m, trees_[c.tree_id].mean_radius_m)) {
      continue;
    }
    const std::uint32_t old_tree = c.tree_id;
    const auto other = nearest_tree(c.axis_map, config_.association_radius_m, c.radius_m, old_tree);
    if (!other && trees_.full()) continue;
    c.tree_id = other ? *other : new_tree();
    if (c.tree_id < tree_count) moved[c.tree_id] = kRegrouped;
    if (old_tree < tree_count) moved[old_tree] = kRegrouped;
    ++stats_.reassociations;
    lists_changed = true;
  }
  if (lists_changed) {
    rebuild_lists();
    for (TreeRecord& t : trees_) {
      if (t.cluster_count == 0) t.alive = false;
      if (t.alive) update_position(t.id);
    }
  }
  // 3. Trees that now coincide merge into the older one (smaller id).
  for (std::uint32_t i = 0; i < trees_.size(); ++i) {
    if (!trees_[i].alive) continue;
    for (std::uint32_t j = i + 1; j < trees_.size(); ++j) {
      if (!trees_[j].alive) continue;
      if (distance_xy(trees_[i].position_map, trees_[j].position_map) >
          reach(config_.merge_distance_m, trees_[i].mean_radius_m, trees_[j].mean_radius_m)) {
        continue;
      }
      if (!radii_agree(trees_[i].mean_radius_m, trees_[j].mean_radius_m)) continue;
      merge_into(i, j);
      if (i < tree_count) moved[i] = kRegrouped;
    }
  }
  std::uint32_t changed = 0;
  for (std::uint32_t t = 0; t < trees_.size(); ++t) {
    const bool touched = t >= tree_count || moved[t] != 0;
    if (!trees_[t].alive || !touched) continue;
    if (follow_rigid_moves && t < tree_count && moved[t] == kShifted && trees_[t].reconstructed &&
        trees_[t].follows_since_reconstruction < kMaxRigidFollows) {
      const Point3d& lo = shift_low_[t];
      const Point3d& hi = shift_high_[t];
      if (std::hypot(hi.x_m - lo.x_m, hi.y_m - lo.y_m, hi.z_m - lo.z_m) <
          config_.rigid_follow_tolerance_m) {
        // Aligned: the stem follows its axis point, the mean of its clusters' (whose set is
        // unchanged: not regrouped), and the terrain height the middle of the vertical shifts.
        const double n = static_cast<double>(std::max<std::uint32_t>(trees_[t].cluster_count, 1));
        const Point3d shift =
            aligned ? Point3d{shift_sum_[t].x_m / n, shift_sum_[t].y_m / n, 0.5 * (lo.z_m + hi.z_m)}
                    : Point3d{0.5 * (lo.x_m + hi.x_m), 0.5 * (lo.y_m + hi.y_m),
                              0.5 * (lo.z_m + hi.z_m)};
        (void)rigid_moves_.try_push_back({t, shift});
        ++trees_[t].follows_since_reconstruction;
        continue;
      }
    }
    trees_[t].reconstructed = false;
    ++changed;
  }
  moved.clear();
  return changed;
}

void TreeManager::merge_into(std::uint32_t keep, std::uint32_t drop) {
  for (StoredCluster& c : clusters_) {
    if (c.tree_id == drop) c.tree_id = keep;
  }
  trees_[drop].alive = false;
  ++stats_.merges;
  rebuild_lists();
  update_position(keep);
}

bool TreeManager::share_payload(std::uint32_t a, std::uint32_t b) const {
  const TreeRecord* ta = tree(a);
  const TreeRecord* tb = tree(b);
  if (ta == nullptr || tb == nullptr) return false;
  for (std::uint32_t i = ta->first_cluster; i != kNoIndex; i = clusters_[i].next_in_tree) {
    for (std::uint32_t j = tb->first_cluster; j != kNoIndex; j = clusters_[j].next_in_tree) {
      if (clusters_[i].payload_index == clusters_[j].payload_index) return true;
    }
  }
  return false;
}

std::uint32_t TreeManager::merge_coinciding_stems(std::span<const FittedStem> stems) {
  if (!(config_.stem_merge_dbh_tolerance_fraction > 0.0)) return 0;
  const double reach_m = config_.association_radius_m;
  const std::size_t n = std::min(stems.size(), trees_.size());
  std::uint32_t merged = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!stems[i].valid || !trees_[i].alive) continue;
    for (std::uint32_t j = i + 1; j < n; ++j) {
      const FittedStem& a = stems[i];
      const FittedStem& b = stems[j];
      if (!b.valid || !trees_[j].alive) continue;
      if (std::hypot(a.x_m - b.x_m, a.y_m - b.y_m) > reach_m) continue;
      if (std::abs(a.dbh_m - b.dbh_m) >
          config_.stem_merge_dbh_tolerance_fraction * std::max(a.dbh_m, b.dbh_m)) {
        continue;
      }
      if (share_payload(i, j)) continue;
      merge_into(i, j);
      trees_[i].reconstructed = false;
      ++stats_.stem_merges;
      ++merged;
    }
  }
  return merged;
}

Coverage TreeManager::coverage(std::uint32_t tree_id, const PoseGraphView& poses) {
  Coverage cov;
  const TreeRecord* t = tree(tree_id);
  if (t == nullptr) return cov;
  FixedVector<double>& bearings = bearing_scratch_;
  bearings.clear();
  cov.min_sensor_distance_m = std::numeric_limits<double>::infinity();
  std::uint32_t previous_payload = kNoIndex;
  for (std::uint32_t c = t->first_cluster; c != kNoIndex; c = clusters_[c].next_in_tree) {
    const std::uint32_t p = clusters_[c].payload_index;
    if (p == previous_payload) continue;  // clusters of one payload are adjacent after merges
    previous_payload = p;
    const auto pose = poses.pose_at(payloads_[p].stamp_ns);
    if (!pose) continue;
    const Eigen::Isometry3d iso = to_isometry(*pose);
    const PayloadRecord& record = payloads_[p];
    for (std::uint32_t s = 0; s < record.sample_count; ++s) {
      const Point3d sensor = transform(iso, path_samples_[record.first_sample + s]);
      const double d = distance_xy(sensor, t->position_map);
      if (d > range_crop_m_) continue;
      cov.max_sensor_distance_m = std::max(cov.max_sensor_distance_m, d);
      cov.min_sensor_distance_m = std::min(cov.min_sensor_distance_m, d);
      if (!bearings.try_push_back(
              std::atan2(sensor.y_m - t->position_map.y_m, sensor.x_m - t->position_map.x_m))) {
        break;
      }
    }
  }
  cov.samples = static_cast<std::uint32_t>(bearings.size());
  if (bearings.empty()) {
    cov.min_sensor_distance_m = 0.0;
    return cov;
  }
  std::sort(bearings.begin(), bearings.end());
  double largest_gap = bearings[0] + 2.0 * std::numbers::pi - bearings.back();
  for (std::size_t i = 1; i < bearings.size(); ++i) {
    largest_gap = std::max(largest_gap, bearings[i] - bearings[i - 1]);
  }
  cov.angle_rad = bearings.size() < 2 ? 0.0 : 2.0 * std::numbers::pi - largest_gap;
  bearings.clear();
  return cov;
}

bool TreeManager::needs_reconstruction(std::uint32_t tree_id, const PoseGraphView& poses) {
  const TreeRecord* t = tree(tree_id);
  if (t == nullptr || t->reconstructed) return false;
  const Coverage cov = coverage(tree_id, poses);
  return cov.max_sensor_distance_m >= reconstruction_.coverage_distance_m &&
         cov.angle_rad >= reconstruction_.coverage_angle_rad;
}

void TreeManager::mark_reconstructed(std::uint32_t tree_id, std::uint64_t pose_version) {
  if (tree_id >= trees_.size()) return;
  trees_[tree_id].reconstructed = true;
  trees_[tree_id].clusters_at_reconstruction = trees_[tree_id].cluster_count;
  trees_[tree_id].pose_version_at_reconstruction = pose_version;
  trees_[tree_id].follows_since_reconstruction = 0;
}

void TreeManager::mark_for_reconstruction(std::uint32_t tree_id) {
  if (tree_id < trees_.size()) trees_[tree_id].reconstructed = false;
}

Point3d TreeManager::cluster_alignment_shift(std::uint32_t cluster_index) const {
  if (cluster_index >= clusters_.size()) return {};
  const StoredCluster& c = clusters_[cluster_index];
  if (c.tree_id >= trees_.size()) return {};
  const Point3d& tree_xy = trees_[c.tree_id].position_map;
  return {tree_xy.x_m - c.axis_map.x_m, tree_xy.y_m - c.axis_map.y_m, 0.0};
}

template <typename Push>
bool TreeManager::map_cluster_points(std::uint32_t cluster_index, const PoseGraphView& poses,
                                     const Point3d& shift, Push&& push) const {
  if (cluster_index >= clusters_.size()) return false;
  const StoredCluster& c = clusters_[cluster_index];
  const auto pose = poses.pose_at(c.payload_stamp_ns);
  if (!pose) return false;
  const Eigen::Isometry3d iso = to_isometry(*pose);
  const double q = config_.cluster_quantum_m;
  for (std::uint32_t i = 0; i < c.point_count; ++i) {
    const QuantisedPoint& p = points_[c.first_point + i];
    const Point3f sensor{static_cast<float>(c.anchor_sensor.x_m + p.x * q),
                         static_cast<float>(c.anchor_sensor.y_m + p.y * q),
                         static_cast<float>(c.anchor_sensor.z_m + p.z * q)};
    const Point3d m = transform(iso, sensor);
    if (!push(Point3d{m.x_m + shift.x_m, m.y_m + shift.y_m, m.z_m + shift.z_m})) return false;
  }
  return true;
}

bool TreeManager::cluster_points_map(std::uint32_t cluster_index, const PoseGraphView& poses,
                                     FixedVector<Point3d>& out, const Point3d& shift) const {
  out.clear();
  return map_cluster_points(cluster_index, poses, shift,
                            [&](const Point3d& m) { return out.try_push_back(m); });
}

bool TreeManager::append_cluster_points_map(std::uint32_t cluster_index, const PoseGraphView& poses,
                                            FixedVector<Point3f>& out, const Point3d& shift) const {
  if (cluster_index >= clusters_.size()) return false;
  if (out.capacity() - out.size() < clusters_[cluster_index].point_count) return false;
  return map_cluster_points(cluster_index, poses, shift, [&](const Point3d& m) {
    return out.try_push_back(
        {static_cast<float>(m.x_m), static_cast<float>(m.y_m), static_cast<float>(m.z_m)});
  });
}

}  // namespace sylva
