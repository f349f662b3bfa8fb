// PayloadAccumulator (see payload_accumulator.hpp).
#include "core/mapping/payload_accumulator.hpp"

#include <algorithm>
#include <cmath>

#include "core/geometry/pose_math.hpp"

namespace sylva {
namespace {
// Poses are interpolated once per bucket of firing time: 0.25 ms moves a walking sensor by
// 0.35 mm and turns it by far less than a beam width, so per-point slerps would add nothing.
constexpr StampNs kDeskewBucketNs = 250'000;

double distance(const Point3d& a, const Point3d& b) {
  return std::sqrt((a.x_m - b.x_m) * (a.x_m - b.x_m) + (a.y_m - b.y_m) * (a.y_m - b.y_m) +
                   (a.z_m - b.z_m) * (a.z_m - b.z_m));
}
}  // namespace

Status PayloadAccumulator::configure(const PayloadConfig& config, std::size_t max_points_per_scan,
                                     std::size_t max_payload_points,
                                     std::size_t max_odometry_samples,
                                     PayloadBuffer payload_buffer) {
  if (max_odometry_samples < 4) {
    return fail(ErrorCode::kInvalidArgument,
                "accumulator: need room for at least 4 odometry poses");
  }
  config_ = config;
  odometry_.allocate(max_odometry_samples);
  path_distance_m_.allocate(max_odometry_samples);
  scan_buffer_.allocate(max_points_per_scan);
  max_payload_points_ = max_payload_points;
  payload_buffer_ = payload_buffer;
  payload_points_.allocate(payload_buffer == PayloadBuffer::kOwn ? max_payload_points : 0);
  path_.allocate(static_cast<std::size_t>(config.path_length_m * 2.0) + 64);
  corrections_.allocate(config.registration.max_iterations > 0 ? max_odometry_samples : 0);
  if (auto s = registration_.configure(config.registration, max_points_per_scan); !s) return s;
  stats_ = {};
  started_ = false;
  return {};
}

void PayloadAccumulator::add_odometry(const StampedPose& pose) {
  if (!odometry_.empty() && pose.stamp_ns <= odometry_.back().stamp_ns) return;
  if (odometry_.full()) {
    // Keep the current payload's samples (and one before them); drop the oldest.
    const std::size_t keep_from = payload_first_odometry_ > 0 ? payload_first_odometry_ - 1 : 0;
    const std::size_t drop = keep_from > 0 ? keep_from : odometry_.size() / 2;
    std::move(odometry_.begin() + static_cast<std::ptrdiff_t>(drop), odometry_.end(),
              odometry_.begin());
    std::move(path_distance_m_.begin() + static_cast<std::ptrdiff_t>(drop), path_distance_m_.end(),
              path_distance_m_.begin());
    odometry_.truncate(odometry_.size() - drop);
    path_distance_m_.truncate(path_distance_m_.size() - drop);
    payload_first_odometry_ = payload_first_odometry_ > drop ? payload_first_odometry_ - drop : 0;
  }
  const double cumulative =
      odometry_.empty() ? 0.0
                        : path_distance_m_.back() + distance(odometry_.back().pose.translation_m,
                                                             pose.pose.translation_m);
  (void)odometry_.try_push_back(pose);
  (void)path_distance_m_.try_push_back(cumulative);
}

StampNs PayloadAccumulator::latest_odometry_ns() const {
  return odometry_.empty() ? 0 : odometry_.back().stamp_ns;
}

std::optional<Pose> PayloadAccumulator::odometry_at(StampNs stamp_ns) const {
  if (odometry_.empty() || stamp_ns < odometry_[0].stamp_ns ||
      stamp_ns > odometry_.back().stamp_ns) {
    return std::nullopt;
  }
  const auto upper =
      std::upper_bound(odometry_.begin(), odometry_.end(), stamp_ns,
                       [](StampNs s, const StampedPose& p) { return s < p.stamp_ns; });
  if (upper == odometry_.begin()) return odometry_[0].pose;
  if (upper == odometry_.end()) return odometry_.back().pose;
  return interpolate(*(upper - 1), *upper, stamp_ns);
}

void PayloadAccumulator::add_scan(const ScanHeader& header, std::span<const LidarPoint> points,
                                  PointSink& sink) {
  ++stats_.scans;
  stats_.points_in += points.size();
  scan_buffer_.clear();
  const double min_range2 = config_.min_range_m * config_.min_range_m;
  const double max_range2 = config_.range_crop_m * config_.range_crop_m;
  StampNs cached_bucket = -1;
  bool cached_valid = false;
  Eigen::Isometry3d cached = Eigen::Isometry3d::Identity();
  for (const LidarPoint& p : points) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m)) {
      ++stats_.dropped_non_finite;
      continue;
    }
    const double r2 = static_cast<double>(p.x_m) * p.x_m + static_cast<double>(p.y_m) * p.y_m +
                      static_cast<double>(p.z_m) * p.z_m;
    if (r2 < min_range2) {
      ++stats_.dropped_min_range;
      continue;
    }
    if (r2 > max_range2) {
      ++stats_.dropped_max_range;
      continue;
    }
    const StampNs t = header.stamp_ns + p.time_offset_ns;
    const StampNs bucket = t / kDeskewBucketNs;
    if (bucket != cached_bucket) {
      cached_bucket = bucket;
      const auto pose = odometry_at(bucket * kDeskewBucketNs + kDeskewBucketNs / 2);
      cached_valid = pose.has_value();
      if (cached_valid) {
        if (!started_) {
          started_ = true;
          anchor_ = pose->translation_m;
          first_stamp_ns_ = t;
          payload_first_odometry_ = static_cast<std::size_t>(
              std::upper_bound(odometry_.begin(), odometry_.end(), t,
                               [](StampNs s, const StampedPose& q) { return s < q.stamp_ns; }) -
              odometry_.begin());
          if (payload_first_odometry_ > 0) --payload_first_odometry_;
          registration_.reset();
          corrections_.clear();
        }
        cached = to_isometry(*pose);
        cached.translation() -= Eigen::Vector3d(anchor_.x_m, anchor_.y_m, anchor_.z_m);
      }
    }
    if (!cached_valid) {
      ++stats_.dropped_no_odometry;
      continue;
    }
    const Eigen::Vector3d q = cached * Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
    if (!scan_buffer_.try_push_back(
            {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())})) {
      ++stats_.dropped_sink_full;
      continue;
    }
    last_stamp_ns_ = std::max(last_stamp_ns_, t);
  }
  if (registration_.enabled() && !scan_buffer_.empty()) {
    const Eigen::Vector3d sensor = cached.translation();
    const Eigen::Isometry3d& correction = registration_.register_scan(scan_buffer_.span(), sensor);
    if (corrections_.full()) {
      // A payload longer than the odometry buffer: the oldest scan's correction gives way.
      std::move(corrections_.begin() + 1, corrections_.end(), corrections_.begin());
      corrections_.pop_back();
    }
    // Keyed by the scan's last firing, where `sensor` (the last deskew pose) was.
    (void)corrections_.try_push_back({last_stamp_ns_, from_isometry(correction)});
  }
  stats_.dropped_sink_full += sink.add(scan_buffer_.span());
}

Eigen::Isometry3d PayloadAccumulator::correction_at(StampNs stamp_ns) const {
  if (corrections_.empty()) return Eigen::Isometry3d::Identity();
  const auto upper =
      std::upper_bound(corrections_.begin(), corrections_.end(), stamp_ns,
                       [](StampNs s, const ScanCorrection& c) { return s < c.stamp_ns; });
  if (upper == corrections_.begin()) return to_isometry(upper->correction);
  if (upper == corrections_.end()) return to_isometry((upper - 1)->correction);
  const bool later = upper->stamp_ns - stamp_ns < stamp_ns - (upper - 1)->stamp_ns;
  return to_isometry(later ? upper->correction : (upper - 1)->correction);
}

bool PayloadAccumulator::payload_complete() const {
  if (!started_ || odometry_.empty()) return false;
  if (config_.cut == PayloadCut::kTime) {
    return to_seconds(last_stamp_ns_ - first_stamp_ns_) >= config_.duration_s;
  }
  // Distance walked between the payload's first and last point (odometry may run ahead).
  const std::size_t first = std::min(payload_first_odometry_, odometry_.size() - 1);
  const auto upper =
      std::upper_bound(odometry_.begin(), odometry_.end(), last_stamp_ns_,
                       [](StampNs s, const StampedPose& p) { return s < p.stamp_ns; });
  const auto last = static_cast<std::size_t>(upper - odometry_.begin());
  if (last == 0) return false;
  return path_distance_m_[last - 1] - path_distance_m_[first] >= config_.path_length_m;
}

std::optional<PayloadView> PayloadAccumulator::finish(PointSink& sink) {
  if (payload_buffer_ != PayloadBuffer::kOwn) return std::nullopt;  // finish(sink, out) only
  return finish(sink, payload_points_);
}

std::optional<PayloadView> PayloadAccumulator::finish(PointSink& sink, FixedVector<Point3f>& out) {
  if (!started_) return std::nullopt;
  const std::size_t first = std::min(payload_first_odometry_, odometry_.size() - 1);
  // The odometry samples inside the payload's time span, and the distance walked in it.
  std::size_t last = first;
  while (last + 1 < odometry_.size() && odometry_[last + 1].stamp_ns <= last_stamp_ns_) ++last;
  const double d0 = path_distance_m_[first];
  const double walked = path_distance_m_[last] - d0;
  // Centre stamp: half of the path (or half of the time for a standing sensor).
  StampNs centre = first_stamp_ns_ + (last_stamp_ns_ - first_stamp_ns_) / 2;
  if (walked > 0.5) {
    for (std::size_t i = first; i < last; ++i) {
      if (path_distance_m_[i + 1] - d0 >= walked / 2) {
        const double span = path_distance_m_[i + 1] - path_distance_m_[i];
        const double f = span > 0 ? (walked / 2 - (path_distance_m_[i] - d0)) / span : 0.0;
        centre = odometry_[i].stamp_ns +
                 static_cast<StampNs>(
                     f * static_cast<double>(odometry_[i + 1].stamp_ns - odometry_[i].stamp_ns));
        break;
      }
    }
  }
  const auto centre_pose = odometry_at(centre);
  if (!centre_pose) return std::nullopt;
  // sensor_from_anchor = (T_odom_sensor(centre))^-1 shifted by the anchor.
  // With registration, the sensor at the centre is where the matched scans put it.
  Eigen::Isometry3d odom_from_sensor = to_isometry(*centre_pose);
  odom_from_sensor.translation() -= Eigen::Vector3d(anchor_.x_m, anchor_.y_m, anchor_.z_m);
  odom_from_sensor = correction_at(centre) * odom_from_sensor;
  const Eigen::Isometry3d sensor_from_anchor = odom_from_sensor.inverse();

  sink.finish(out);
  const double crop2 = config_.range_crop_m * config_.range_crop_m;
  std::size_t kept = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Point3f& p = out[i];
    const Eigen::Vector3d s = sensor_from_anchor * Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
    if (s.squaredNorm() > crop2) {
      ++stats_.dropped_crop;
      continue;
    }
    out[kept++] = {static_cast<float>(s.x()), static_cast<float>(s.y()), static_cast<float>(s.z())};
  }
  out.truncate(kept);

  // One sensor position per metre of path, in the payload's sensor frame.
  path_.clear();
  double next_sample_m = 0.0;
  for (std::size_t i = first; i <= last && !path_.full(); ++i) {
    if (path_distance_m_[i] - d0 + 1e-9 < next_sample_m && i != last) continue;
    const Point3d& t = odometry_[i].pose.translation_m;
    const Eigen::Vector3d s =
        sensor_from_anchor *
        (correction_at(odometry_[i].stamp_ns) *
         Eigen::Vector3d(t.x_m - anchor_.x_m, t.y_m - anchor_.y_m, t.z_m - anchor_.z_m));
    (void)path_.try_push_back(
        {static_cast<float>(s.x()), static_cast<float>(s.y()), static_cast<float>(s.z())});
    next_sample_m += 1.0;
  }

  PayloadView view;
  view.stamp_ns = centre;
  view.first_stamp_ns = first_stamp_ns_;
  view.last_stamp_ns = last_stamp_ns_;
  view.odom_pose = *centre_pose;
  view.points = out.span();
  view.path = path_.span();
  view.path_length_m = walked;
  ++stats_.payloads;
  started_ = false;
  payload_first_odometry_ = last;
  return view;
}

}  // namespace sylva
