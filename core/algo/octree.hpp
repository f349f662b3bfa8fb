// Octree: a point octree over Hough-space votes (cx, cy, r as x, y, z of a Point3f), built into a
// node pool sized at configure, for fixed-radius neighbour counts and the densest sphere (RHT,
// Sec. III-E: the vote with the most votes within a fixed radius).
//
// Nodes are cubes; a node with more than leaf_size points (and depth < max_depth) is split into
// its non-empty octants. Non-empty nodes at one depth hold disjoint points, so at most
// n * (max_depth + 1) nodes exist: that is the pool. Queries walk the tree with a fixed stack,
// take whole nodes that lie inside the sphere and skip nodes outside it. Nothing allocates after
// configure. Distances are Euclidean over the three coordinates, "within" is inclusive (<=).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/base/types.hpp"

namespace sylva {

class Octree {
 public:
  static constexpr std::size_t kDefaultLeafSize = 8;
  static constexpr int kMaxDepthLimit = 24;  ///< bounds the query stack (7 * depth + 8 entries)

  struct DensestSphere {
    bool found = false;
    std::uint32_t index = 0;  ///< the vote with the most neighbours (lowest index among ties)
    std::uint32_t count = 0;  ///< its neighbours within the radius, itself included
    Point3f mean{};           ///< mean of those neighbours
  };

  Octree() = default;
  /// Sizes the pools for up to `max_points` points (allocates).
  explicit Octree(std::size_t max_points, std::size_t leaf_size = kDefaultLeafSize,
                  int max_depth = 16) {
    configure(max_points, leaf_size, max_depth);
  }
  /// Sizes the pools for up to `max_points` points (allocates; start-up only).
  void configure(std::size_t max_points, std::size_t leaf_size = kDefaultLeafSize,
                 int max_depth = 16);

  /// Copies and indexes `points`; false (empty tree) if more than the capacity or any point is not
  /// finite. Allocates nothing.
  [[nodiscard]] bool build(std::span<const Point3f> points);

  [[nodiscard]] std::size_t size() const { return size_; }
  [[nodiscard]] std::size_t capacity() const { return capacity_; }
  [[nodiscard]] std::size_t node_count() const { return node_count_; }

  /// Points within `radius` of `query` (inclusive).
  [[nodiscard]] std::uint32_t count_within(const Point3f& query, float radius) const;
  /// Sum of the points within `radius` of `query` and their count.
  std::uint32_t sum_within(const Point3f& query, float radius, double sum[3]) const;
  /// count_within(point i, radius) of every point i into out[i] (out.size() >= size(), else all
  /// 0), found a leaf at a time: one walk of the tree serves all of a leaf's points (their
  /// bounding box against each node), and only pairs the box test leaves open are measured.
  void counts_within(float radius, std::span<std::uint32_t> out) const;
  /// The point with the most neighbours within `radius`, and their mean (uses counts_within
  /// into a scratch of the octree's: not const, one caller at a time).
  [[nodiscard]] DensestSphere densest_sphere(float radius);

 private:
  struct Node {
    float centre[3];
    float half;
    std::uint32_t begin;  // range in order_
    std::uint32_t end;
    std::int32_t children[8];  // -1: no child
    bool leaf;                 // every child -1
  };
  void split(std::uint32_t node, int depth);
  template <bool kSum>
  std::uint32_t query(const Point3f& q, float radius, double* sum) const;

  std::size_t capacity_ = 0;
  std::size_t leaf_size_ = kDefaultLeafSize;
  int max_depth_ = 16;
  std::size_t size_ = 0;
  std::size_t node_count_ = 0;
  std::vector<Point3f> points_;
  std::vector<Point3f> sorted_points_;  // points_[order_[s]]: a node's points contiguous
  std::vector<std::uint32_t> order_;    // point indices, grouped by node
  std::vector<std::uint32_t> scratch_;  // for the octant counting sort
  std::vector<Node> nodes_;
  std::vector<std::uint32_t> counts_;  // densest_sphere's scratch: counts_within per point
};

}  // namespace sylva
