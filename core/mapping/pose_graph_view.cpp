// PoseGraphView (see pose_graph_view.hpp).
#include "core/mapping/pose_graph_view.hpp"

#include <algorithm>

#include "core/geometry/pose_math.hpp"

namespace sylva {

namespace {
bool by_stamp(const StampedPose& a, const StampedPose& b) { return a.stamp_ns < b.stamp_ns; }
}  // namespace

PoseGraphView::PoseGraphView(std::uint64_t version, std::vector<StampedPose> keyframes)
    : version_(version), keyframes_(std::move(keyframes)) {
  if (!std::is_sorted(keyframes_.begin(), keyframes_.end(), by_stamp)) {
    std::stable_sort(keyframes_.begin(), keyframes_.end(), by_stamp);
  }
}

void PoseGraphView::update(std::uint64_t version, std::span<const StampedPose> keyframes) {
  version_ = version;
  keyframes_.assign(keyframes.begin(), keyframes.end());
  if (!std::is_sorted(keyframes_.begin(), keyframes_.end(), by_stamp)) {
    std::stable_sort(keyframes_.begin(), keyframes_.end(), by_stamp);
  }
}

void PoseGraphView::append(const StampedPose& keyframe) {
  if (!keyframes_.empty() && keyframe.stamp_ns <= keyframes_.back().stamp_ns) return;
  keyframes_.push_back(keyframe);
}

void PoseGraphView::reserve(std::size_t keyframes) { keyframes_.reserve(keyframes); }

std::optional<Pose> PoseGraphView::pose_at(StampNs stamp_ns, StampNs tolerance_ns) const {
  return pose_in(keyframes_, stamp_ns, tolerance_ns);
}

std::optional<Pose> PoseGraphView::pose_in(std::span<const StampedPose> keyframes, StampNs stamp_ns,
                                           StampNs tolerance_ns) {
  if (keyframes.empty()) return std::nullopt;
  if (stamp_ns <= keyframes.front().stamp_ns) {
    if (keyframes.front().stamp_ns - stamp_ns > tolerance_ns) return std::nullopt;
    return keyframes.front().pose;
  }
  if (stamp_ns >= keyframes.back().stamp_ns) {
    if (stamp_ns - keyframes.back().stamp_ns > tolerance_ns) return std::nullopt;
    return keyframes.back().pose;
  }
  const auto upper =
      std::upper_bound(keyframes.begin(), keyframes.end(), StampedPose{stamp_ns, {}}, by_stamp);
  const StampedPose& b = *upper;
  const StampedPose& a = *(upper - 1);
  return interpolate(a, b, stamp_ns);
}

}  // namespace sylva
