// ScanRegistration (see scan_registration.hpp).
#include "core/mapping/scan_registration.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <string>

namespace sylva {
namespace {
// Voxel indices are packed into 21 bits each: +-2^20 voxels, +-157 km at 15 cm.
constexpr std::int64_t kIndexOffset = std::int64_t{1} << 20;
constexpr std::int64_t kIndexMask = (std::int64_t{1} << 21) - 1;

std::int64_t pack(std::int64_t ix, std::int64_t iy, std::int64_t iz) {
  return (((ix + kIndexOffset) & kIndexMask) << 42) | (((iy + kIndexOffset) & kIndexMask) << 21) |
         ((iz + kIndexOffset) & kIndexMask);
}

// A voxel stops taking points after this many: its plane is settled by then, and float sums of
// offsets below the voxel size keep their precision well past it.
constexpr std::uint32_t kMaxVoxelPoints = 4096;
// Gauss-Newton stops when a step moves the sensor by less than these.
constexpr double kConvergedTranslationM = 1e-5;
constexpr double kConvergedRotationRad = 1e-6;

Eigen::Vector3f corner_of(std::int64_t key, float voxel_m) {
  const auto ix = ((key >> 42) & kIndexMask) - kIndexOffset;
  const auto iy = ((key >> 21) & kIndexMask) - kIndexOffset;
  const auto iz = (key & kIndexMask) - kIndexOffset;
  return Eigen::Vector3f(static_cast<float>(ix), static_cast<float>(iy), static_cast<float>(iz)) *
         voxel_m;
}

// A step of the left correction from its 6-vector (rotation first), the rotation about `pivot`
// (the sensor), so that rotation and translation stay apart however far the anchor is.
Eigen::Isometry3d exp_step(const Eigen::Matrix<double, 6, 1>& step, const Eigen::Vector3d& pivot) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w = step.head<3>();
  const double angle = w.norm();
  if (angle > 0) t.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  t.translation() = pivot - t.linear() * pivot + step.tail<3>();
  return t;
}

std::size_t ceil_div(std::size_t a, std::size_t b) { return b == 0 ? 1 : (a + b - 1) / b; }
}  // namespace

Status ScanRegistration::configure(const PayloadRegistrationConfig& config,
                                   std::size_t max_points_per_scan) {
  config_ = config;
  if (!enabled()) {
    planes_.allocate(0);
    voxels_.allocate(0);
    source_.allocate(0);
    touched_.allocate(0);
    return {};
  }
  if (!std::has_single_bit(config.map_max_voxels) || config.map_max_voxels < 1024) {
    return fail(ErrorCode::kInvalidArgument,
                "registration.map_max_voxels must be a power of two >= 1024, not " +
                    std::to_string(config.map_max_voxels));
  }
  if (!(config.map_voxel_m > 0) || !(config.max_match_distance_m > 0) || !(config.kernel_m > 0) ||
      !(config.max_flatness > 0)) {
    return fail(ErrorCode::kInvalidArgument,
                "registration: map_voxel_m, max_match_distance_m, kernel_m and max_flatness must "
                "be positive");
  }
  if (config.min_matches > static_cast<std::int64_t>(config.max_source_points)) {
    return fail(ErrorCode::kInvalidArgument,
                "registration.min_matches (" + std::to_string(config.min_matches) +
                    ") cannot exceed max_source_points (" +
                    std::to_string(config.max_source_points) + "): no scan would ever match");
  }
  inverse_voxel_ = static_cast<float>(1.0 / config.map_voxel_m);
  planes_.allocate(config.map_max_voxels);
  voxels_.allocate(config.map_max_voxels);
  for (std::size_t i = 0; i < config.map_max_voxels; ++i) {
    (void)planes_.try_push_back(Plane{});
    (void)voxels_.try_push_back(Voxel{});
  }
  mask_ = config.map_max_voxels - 1;
  hash_shift_ = 64 - std::countr_zero(config.map_max_voxels);
  // Open addressing stays fast below three quarters full.
  max_used_voxels_ = config.map_max_voxels / 4 * 3;
  used_slots_.allocate(max_used_voxels_);
  source_.allocate(std::min<std::size_t>(config.max_source_points, max_points_per_scan));
  touched_.allocate(std::min<std::size_t>(config.max_map_points_per_scan, max_points_per_scan));
  reset();
  stats_ = {};
  return {};
}

void ScanRegistration::reset() {
  // Only the voxels the payload used: the map's pages stay as cold as the payload left them.
  for (const std::uint32_t s : used_slots_) {
    planes_[s] = Plane{};
    voxels_[s] = Voxel{};
  }
  used_slots_.clear();
  used_voxels_ = 0;
  scan_index_ = 0;
  correction_ = Eigen::Isometry3d::Identity();
}

std::int64_t ScanRegistration::key_of(const Eigen::Vector3f& p) const {
  return pack(static_cast<std::int64_t>(std::floor(p.x() * inverse_voxel_)),
              static_cast<std::int64_t>(std::floor(p.y() * inverse_voxel_)),
              static_cast<std::int64_t>(std::floor(p.z() * inverse_voxel_)));
}

std::size_t ScanRegistration::slot_of(std::int64_t key) const {
  // Fibonacci hashing: the product's top bits mix every bit of the key.
  const auto h = static_cast<std::uint64_t>(key) * 0x9E3779B97F4A7C15ull;
  return static_cast<std::size_t>(h >> hash_shift_) & mask_;
}

std::size_t ScanRegistration::find(std::int64_t key) const {
  for (std::size_t s = slot_of(key);; s = (s + 1) & mask_) {
    if (planes_[s].key == key) return s;
    if (planes_[s].key == kEmpty) return kNoSlot;
  }
}

ScanRegistration::Voxel* ScanRegistration::find_or_insert(std::int64_t key) {
  for (std::size_t s = slot_of(key);; s = (s + 1) & mask_) {
    if (planes_[s].key == key) return &voxels_[s];
    if (planes_[s].key == kEmpty) {
      if (used_voxels_ >= max_used_voxels_) return nullptr;
      planes_[s].key = key;
      ++used_voxels_;
      (void)used_slots_.try_push_back(static_cast<std::uint32_t>(s));
      return &voxels_[s];
    }
  }
}

void ScanRegistration::refit_plane(std::size_t slot) {
  const Voxel& v = voxels_[slot];
  Plane& plane = planes_[slot];
  plane.normal.setZero();
  const auto voxel_m = static_cast<float>(config_.map_voxel_m);
  const float n = static_cast<float>(v.count);
  const Eigen::Vector3f local = v.sum / n;
  plane.mean = corner_of(plane.key, voxel_m) + Eigen::Vector3f::Constant(0.5f * voxel_m) + local;
  if (v.count < static_cast<std::uint32_t>(std::max(config_.min_voxel_points, 3))) return;
  Eigen::Matrix3f cov;
  cov << v.sxx / n, v.sxy / n, v.sxz / n,  //
      v.sxy / n, v.syy / n, v.syz / n,     //
      v.sxz / n, v.syz / n, v.szz / n;
  cov -= local * local.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> eigen;
  eigen.computeDirect(cov);
  const Eigen::Vector3f values = eigen.eigenvalues();  // ascending
  // A plane is thin in one direction and spread in both others: points of one laser ring
  // across the voxel form a line, whose smallest two eigenvalues are both noise.
  if (!(values(1) > 0) || values(0) > static_cast<float>(config_.max_flatness) * values(1) ||
      values(1) < static_cast<float>(config_.min_planarity) * values(2)) {
    return;
  }
  plane.normal = eigen.eigenvectors().col(0).normalized();
}

void ScanRegistration::insert(std::span<const Point3f> points,
                              const Eigen::Vector3d& sensor_anchor) {
  const auto range2 = static_cast<float>(config_.max_range_m * config_.max_range_m);
  const Eigen::Vector3f sensor = sensor_anchor.cast<float>();
  const auto voxel_m = static_cast<float>(config_.map_voxel_m);
  // Rounded up, so that at most max_map_points_per_scan points (touched_'s capacity) go in.
  const std::size_t stride = ceil_div(points.size(), config_.max_map_points_per_scan);
  touched_.clear();
  for (std::size_t i = 0; i < points.size(); i += stride) {
    const Eigen::Vector3f p(points[i].x_m, points[i].y_m, points[i].z_m);
    if (!((p - sensor).squaredNorm() <= range2)) continue;  // also NaN
    const std::int64_t key = key_of(p);
    Voxel* v = find_or_insert(key);
    if (v == nullptr) {
      ++stats_.map_full;
      continue;
    }
    if (v->count >= kMaxVoxelPoints) continue;
    const Eigen::Vector3f q =
        p - corner_of(key, voxel_m) - Eigen::Vector3f::Constant(0.5f * voxel_m);
    ++v->count;
    v->sum += q;
    v->sxx += q.x() * q.x();
    v->sxy += q.x() * q.y();
    v->sxz += q.x() * q.z();
    v->syy += q.y() * q.y();
    v->syz += q.y() * q.z();
    v->szz += q.z() * q.z();
    if (v->touched_scan != scan_index_ + 1) {
      v->touched_scan = scan_index_ + 1;
      (void)touched_.try_push_back(static_cast<std::uint32_t>(v - voxels_.data()));
    }
  }
  for (const std::uint32_t s : touched_) refit_plane(s);
}

bool ScanRegistration::solve_step(const Eigen::Isometry3d& estimate, const Eigen::Vector3d& pivot,
                                  Eigen::Matrix<double, 6, 1>& step) const {
  Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
  const Eigen::Matrix3f rotation = estimate.linear().cast<float>();
  const Eigen::Vector3f translation = estimate.translation().cast<float>();
  const auto max_match2 =
      static_cast<float>(config_.max_match_distance_m * config_.max_match_distance_m);
  const double kernel2 = config_.kernel_m * config_.kernel_m;
  // Rotations are solved as the displacement they cause at half the matching range, so that
  // their constraints compare with the translations' in one unit.
  const double inverse_lever = 2.0 / config_.max_range_m;
  int matches = 0;
  for (const Eigen::Vector3f& p : source_) {
    const Eigen::Vector3f x = rotation * p + translation;
    // The point's voxel and the seven neighbours on the sides it lies nearest.
    const Eigen::Vector3f f = x * inverse_voxel_;
    const Eigen::Vector3f cell = f.array().floor();
    const Eigen::Vector3f frac = f - cell;
    const std::int64_t ix = static_cast<std::int64_t>(cell.x());
    const std::int64_t iy = static_cast<std::int64_t>(cell.y());
    const std::int64_t iz = static_cast<std::int64_t>(cell.z());
    const std::int64_t sx = frac.x() < 0.5f ? -1 : 1;
    const std::int64_t sy = frac.y() < 0.5f ? -1 : 1;
    const std::int64_t sz = frac.z() < 0.5f ? -1 : 1;
    // The eight keys' home slots are fetched together, then probed in order c = 0..7 (the
    // first of equally near planes wins).
    std::int64_t keys[8];
    for (int c = 0; c < 8; ++c) {
      keys[c] = pack(ix + ((c & 1) != 0 ? sx : 0), iy + ((c & 2) != 0 ? sy : 0),
                     iz + ((c & 4) != 0 ? sz : 0));
      __builtin_prefetch(&planes_[slot_of(keys[c])]);
    }
    const Plane* best = nullptr;
    float best_d2 = max_match2;
    for (int c = 0; c < 8; ++c) {
      const std::size_t slot = find(keys[c]);
      if (slot == kNoSlot) continue;
      const Plane& plane = planes_[slot];
      if (plane.normal.isZero()) continue;
      const float d2 = (x - plane.mean).squaredNorm();
      if (d2 < best_d2) {
        best_d2 = d2;
        best = &plane;
      }
    }
    if (best == nullptr) continue;
    const Eigen::Vector3d n = best->normal.cast<double>();
    const Eigen::Vector3d xd = x.cast<double>();
    const double r = n.dot(xd - best->mean.cast<double>());
    const double e = 1.0 + r * r / kernel2;
    const double w = 1.0 / (e * e);
    Eigen::Matrix<double, 6, 1> j;
    j.head<3>() = (xd - pivot).cross(n) * inverse_lever;  // rotation in metres at the lever
    j.tail<3>() = n;
    h.noalias() += w * j * j.transpose();
    g.noalias() += w * r * j;
    ++matches;
  }
  if (matches < config_.min_matches) return false;
  // Solved direction by direction: a direction the scan barely constrains (x, y and yaw over a
  // bare floor) keeps its value instead of sliding on noise (the degeneracy test of Zhang, Kaess
  // and Singh 2016).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eigen(h);
  const auto& values = eigen.eigenvalues();  // ascending
  const auto& vectors = eigen.eigenvectors();
  step.setZero();
  for (int i = 0; i < 6; ++i) {
    if (!(values(i) > 0) || values(i) < config_.min_constraint_ratio * values(5)) continue;
    step -= (vectors.col(i).dot(g) / values(i)) * vectors.col(i);
  }
  step.head<3>() *= inverse_lever;
  return step.allFinite();
}

const Eigen::Isometry3d& ScanRegistration::register_scan(std::span<Point3f> points,
                                                         const Eigen::Vector3d& sensor_anchor) {
  if (!enabled()) return correction_;
  bool rejected = false;
  if (scan_index_ == 0 || used_voxels_ == 0) {
    ++stats_.scans_first;
  } else {
    // The matched points: near the sensor, spread over the scan by a stride.
    const auto range2 = config_.max_range_m * config_.max_range_m;
    std::size_t near = 0;
    for (const Point3f& p : points) {
      const Eigen::Vector3d d = Eigen::Vector3d(p.x_m, p.y_m, p.z_m) - sensor_anchor;
      if (d.squaredNorm() <= range2) ++near;  // NaN is not near
    }
    const std::size_t stride = ceil_div(near, source_.capacity());
    source_.clear();
    std::size_t k = 0;
    for (const Point3f& p : points) {
      const Eigen::Vector3d d = Eigen::Vector3d(p.x_m, p.y_m, p.z_m) - sensor_anchor;
      if (!(d.squaredNorm() <= range2)) continue;
      if (k++ % stride != 0) continue;
      if (!source_.try_push_back(Eigen::Vector3f(p.x_m, p.y_m, p.z_m))) break;
    }
    Eigen::Isometry3d estimate = correction_;
    bool matched = true;
    for (std::int32_t it = 0; it < config_.max_iterations; ++it) {
      Eigen::Matrix<double, 6, 1> step;
      const Eigen::Vector3d pivot = estimate * sensor_anchor;
      if (!solve_step(estimate, pivot, step)) {
        matched = false;
        break;
      }
      estimate = exp_step(step, pivot) * estimate;
      if (step.tail<3>().norm() < kConvergedTranslationM &&
          step.head<3>().norm() < kConvergedRotationRad) {
        break;
      }
    }
    if (!matched) {
      ++stats_.scans_few_matches;
    } else {
      // How far the change of correction moves the scan: at the sensor, plus its rotation at
      // the farthest matched point.
      const Eigen::Isometry3d change = estimate * correction_.inverse();
      const Eigen::Vector3d sensor = correction_ * sensor_anchor;
      const double moved_m = (change * sensor - sensor).norm() +
                             Eigen::AngleAxisd(change.linear()).angle() * config_.max_range_m;
      if (!(moved_m <= config_.max_step_m)) {
        ++stats_.scans_step_too_large;
        rejected = true;
      } else {
        correction_ = estimate;
        ++stats_.scans_registered;
      }
    }
  }
  const Eigen::Matrix3f rotation = correction_.linear().cast<float>();
  const Eigen::Vector3f translation = correction_.translation().cast<float>();
  for (Point3f& p : points) {
    const Eigen::Vector3f q = rotation * Eigen::Vector3f(p.x_m, p.y_m, p.z_m) + translation;
    p = {q.x(), q.y(), q.z()};
  }
  // A scan refused for its jump keeps the previous correction but stays out of the map: if the
  // odometry really jumped, a map of both images would mislead every later scan.
  if (!rejected) insert(points, correction_ * sensor_anchor);
  ++scan_index_;
  return correction_;
}

}  // namespace sylva
