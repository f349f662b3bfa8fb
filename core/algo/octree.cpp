// Octree: recursive octant split by counting sort, stack-based sphere queries.
#include "core/algo/octree.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace sylva {

namespace {
constexpr float kInfinity = std::numeric_limits<float>::infinity();
}  // namespace

void Octree::configure(std::size_t max_points, std::size_t leaf_size, int max_depth) {
  capacity_ = max_points;
  leaf_size_ = std::max<std::size_t>(leaf_size, 1);
  max_depth_ = std::clamp(max_depth, 0, kMaxDepthLimit);
  points_.assign(max_points, Point3f{});
  sorted_points_.assign(max_points, Point3f{});
  order_.assign(max_points, 0);
  scratch_.assign(max_points, 0);
  nodes_.assign(max_points * static_cast<std::size_t>(max_depth_ + 1) + 1, Node{});
  counts_.assign(max_points, 0);
  size_ = 0;
  node_count_ = 0;
}

bool Octree::build(std::span<const Point3f> points) {
  size_ = 0;
  node_count_ = 0;
  if (points.size() > capacity_ || points.empty()) return false;
  float lo[3] = {points[0].x_m, points[0].y_m, points[0].z_m};
  float hi[3] = {lo[0], lo[1], lo[2]};
  for (std::size_t i = 0; i < points.size(); ++i) {
    const float c[3] = {points[i].x_m, points[i].y_m, points[i].z_m};
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(c[a])) return false;
      lo[a] = std::min(lo[a], c[a]);
      hi[a] = std::max(hi[a], c[a]);
    }
    points_[i] = points[i];
    order_[i] = static_cast<std::uint32_t>(i);
  }
  size_ = points.size();
  Node& root = nodes_[0];
  float half = 0.0f;
  for (int a = 0; a < 3; ++a) {
    root.centre[a] = 0.5f * (lo[a] + hi[a]);
    half = std::max(half, 0.5f * (hi[a] - lo[a]));
  }
  // A little slack so points on the upper faces fall inside under float rounding.
  root.half = half * 1.0001f + 1e-6f;
  root.begin = 0;
  root.end = static_cast<std::uint32_t>(size_);
  std::fill(std::begin(root.children), std::end(root.children), -1);
  root.leaf = true;
  node_count_ = 1;
  split(0, 0);
  // The points in node order: a leaf's scan reads them contiguously.
  for (std::size_t s = 0; s < size_; ++s) sorted_points_[s] = points_[order_[s]];
  return true;
}

void Octree::split(std::uint32_t node_index, int depth) {
  const Node node = nodes_[node_index];
  if (node.end - node.begin <= leaf_size_ || depth >= max_depth_) return;
  auto octant = [&](std::uint32_t i) {
    const Point3f& p = points_[i];
    return (p.x_m >= node.centre[0] ? 1 : 0) | (p.y_m >= node.centre[1] ? 2 : 0) |
           (p.z_m >= node.centre[2] ? 4 : 0);
  };
  std::array<std::uint32_t, 9> start{};
  for (std::uint32_t s = node.begin; s < node.end; ++s)
    ++start[static_cast<std::size_t>(octant(order_[s])) + 1];
  for (std::size_t o = 1; o < 9; ++o) start[o] += start[o - 1];
  std::array<std::uint32_t, 8> fill{};
  for (std::size_t o = 0; o < 8; ++o) fill[o] = start[o];
  for (std::uint32_t s = node.begin; s < node.end; ++s) {
    const std::uint32_t i = order_[s];
    scratch_[node.begin + fill[static_cast<std::size_t>(octant(i))]++] = i;
  }
  std::copy(scratch_.begin() + node.begin, scratch_.begin() + node.end,
            order_.begin() + node.begin);
  const float child_half = 0.5f * node.half;
  for (std::size_t o = 0; o < 8; ++o) {
    if (start[o + 1] == start[o]) continue;
    const auto child_index = static_cast<std::uint32_t>(node_count_++);
    Node& child = nodes_[child_index];
    child.centre[0] = node.centre[0] + ((o & 1) ? child_half : -child_half);
    child.centre[1] = node.centre[1] + ((o & 2) ? child_half : -child_half);
    child.centre[2] = node.centre[2] + ((o & 4) ? child_half : -child_half);
    child.half = child_half;
    child.begin = node.begin + start[o];
    child.end = node.begin + start[o + 1];
    std::fill(std::begin(child.children), std::end(child.children), -1);
    child.leaf = true;
    nodes_[node_index].children[o] = static_cast<std::int32_t>(child_index);
    nodes_[node_index].leaf = false;
    split(child_index, depth + 1);
  }
}

template <bool kSum>
std::uint32_t Octree::query(const Point3f& q, float radius, double* sum) const {
  if (size_ == 0 || !(radius >= 0.0f)) return 0;
  const float r2 = radius * radius;
  const float qc[3] = {q.x_m, q.y_m, q.z_m};
  std::array<std::uint32_t, 7 * kMaxDepthLimit + 16> stack;  // not cleared: read only below top
  std::size_t top = 0;
  stack[top++] = 0;
  std::uint32_t count = 0;
  auto take = [&](std::uint32_t i) {
    ++count;
    if constexpr (kSum) {
      sum[0] += points_[i].x_m;
      sum[1] += points_[i].y_m;
      sum[2] += points_[i].z_m;
    }
  };
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    float near2 = 0.0f, far2 = 0.0f;
    // Pruning uses a slightly larger cube: child centres are rounded, and a point on a face must
    // not be pruned. The leaf test below is exact.
    const float loose_half = node.half * 1.0001f + 1e-7f;
    for (int a = 0; a < 3; ++a) {
      const float d = std::abs(qc[a] - node.centre[a]);
      const float out = std::max(0.0f, d - loose_half);
      near2 += out * out;
      far2 += (d + loose_half) * (d + loose_half);
    }
    if (near2 > r2) continue;
    if (far2 <= r2 && !kSum) {  // the whole cube is inside the sphere
      count += node.end - node.begin;
      continue;
    }
    if (node.leaf) {
      for (std::uint32_t s = node.begin; s < node.end; ++s) {
        const Point3f& p = sorted_points_[s];
        const float dx = p.x_m - qc[0], dy = p.y_m - qc[1], dz = p.z_m - qc[2];
        if (dx * dx + dy * dy + dz * dz <= r2) take(order_[s]);
      }
      continue;
    }
    for (std::int32_t c : node.children) {
      if (c >= 0) stack[top++] = static_cast<std::uint32_t>(c);
    }
  }
  return count;
}

std::uint32_t Octree::count_within(const Point3f& query_point, float radius) const {
  return query<false>(query_point, radius, nullptr);
}

std::uint32_t Octree::sum_within(const Point3f& query_point, float radius, double sum[3]) const {
  sum[0] = sum[1] = sum[2] = 0.0;
  return query<true>(query_point, radius, sum);
}

void Octree::counts_within(float radius, std::span<std::uint32_t> out) const {
  std::fill(out.begin(), out.end(), 0u);
  if (size_ == 0 || !(radius >= 0.0f) || out.size() < size_) return;  // (too short: all 0)
  const float r2 = radius * radius;
  std::array<std::uint32_t, 7 * kMaxDepthLimit + 16> stack;  // not cleared: read only below top
  for (std::size_t l = 0; l < node_count_; ++l) {
    const Node& leaf = nodes_[l];
    if (!leaf.leaf) continue;
    // The leaf's points' bounding box. Per axis, the nearest and farthest a leaf point can be
    // from a node's centre come from the same subtractions as a point's own test (query<>), at
    // the box's faces; the slack grows with the coordinates (rounding of those subtractions far
    // from the origin) and with the cube. So a box test only decides pairs that every one of the
    // leaf's points would decide alike, and every count is the exact one of the float test.
    float lo[3] = {kInfinity, kInfinity, kInfinity}, hi[3] = {-kInfinity, -kInfinity, -kInfinity};
    for (std::uint32_t s = leaf.begin; s < leaf.end; ++s) {
      const float c[3] = {sorted_points_[s].x_m, sorted_points_[s].y_m, sorted_points_[s].z_m};
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], c[a]);
        hi[a] = std::max(hi[a], c[a]);
      }
    }
    float magnitude = 0.0f;
    for (int a = 0; a < 3; ++a) magnitude = std::max({magnitude, std::abs(lo[a]), std::abs(hi[a])});
    const float coordinate_slack = 2e-6f * magnitude;  // ~16 float steps at that magnitude
    std::size_t top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& node = nodes_[stack[--top]];
      float near2 = 0.0f, far2 = 0.0f;
      const float loose_half = node.half * 1.0001f + 1e-7f + coordinate_slack;
      for (int a = 0; a < 3; ++a) {
        const float c = node.centre[a];
        const float nearest = std::max({0.0f, lo[a] - c, c - hi[a]});
        const float farthest = std::max(std::abs(hi[a] - c), std::abs(c - lo[a]));
        const float out_a = std::max(0.0f, nearest - loose_half);
        near2 += out_a * out_a;
        far2 += (farthest + loose_half) * (farthest + loose_half);
      }
      if (near2 > r2) continue;  // every pair farther than the radius
      if (far2 <= r2) {          // every pair within it
        for (std::uint32_t s = leaf.begin; s < leaf.end; ++s)
          out[order_[s]] += node.end - node.begin;
        continue;
      }
      if (node.leaf) {
        for (std::uint32_t s = leaf.begin; s < leaf.end; ++s) {
          const Point3f& q = sorted_points_[s];
          std::uint32_t count = 0;
          for (std::uint32_t t = node.begin; t < node.end; ++t) {
            const Point3f& p = sorted_points_[t];
            const float dx = p.x_m - q.x_m, dy = p.y_m - q.y_m, dz = p.z_m - q.z_m;
            count += dx * dx + dy * dy + dz * dz <= r2 ? 1u : 0u;
          }
          out[order_[s]] += count;
        }
        continue;
      }
      for (std::int32_t c : node.children) {
        if (c >= 0) stack[top++] = static_cast<std::uint32_t>(c);
      }
    }
  }
}

Octree::DensestSphere Octree::densest_sphere(float radius) {
  DensestSphere best;
  counts_within(radius, counts_);
  for (std::size_t i = 0; i < size_; ++i) {
    const std::uint32_t count = counts_[i];
    if (!best.found || count > best.count) {
      best.found = true;
      best.index = static_cast<std::uint32_t>(i);
      best.count = count;
    }
  }
  if (!best.found) return best;
  double sum[3];
  const std::uint32_t count = sum_within(points_[best.index], radius, sum);
  const double n = static_cast<double>(std::max<std::uint32_t>(count, 1));
  best.mean = Point3f{static_cast<float>(sum[0] / n), static_cast<float>(sum[1] / n),
                      static_cast<float>(sum[2] / n)};
  return best;
}

}  // namespace sylva
