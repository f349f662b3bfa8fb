// VoxelFilter: packed keys, each scan sorted as it is added, one tournament-tree merge of the
// sorted runs at finish() with the centroid of each voxel written as its entries come out.
#include "core/algo/voxel_filter.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <string>

#include "core/base/buffer_bytes.hpp"

namespace sylva {

Status VoxelFilter::configure(std::size_t capacity_points, double voxel_size_m, Point3d origin_m,
                              std::size_t max_runs) {
  if (!(voxel_size_m > 0.0) || !std::isfinite(voxel_size_m)) {
    return fail(
        ErrorCode::kInvalidArgument,
        "voxel_size_m: expected a positive finite size, found " + std::to_string(voxel_size_m));
  }
  if (capacity_points == 0) {
    return fail(ErrorCode::kInvalidArgument, "capacity_points: expected > 0, found 0");
  }
  if (max_runs == 0 || max_runs > (std::size_t{1} << 30)) {
    return fail(ErrorCode::kInvalidArgument,
                "max_runs: expected 1 .. 2^30, found " + std::to_string(max_runs));
  }
  entries_.allocate(capacity_points);
  run_begin_.allocate(max_runs);
  const std::size_t leaves = std::bit_ceil(max_runs);
  head_ = std::make_unique<std::size_t[]>(leaves);
  end_ = std::make_unique<std::size_t[]>(leaves);
  head_key_ = std::make_unique<std::uint64_t[]>(leaves);
  tree_ = std::make_unique<std::uint32_t[]>(2 * leaves);
  last_run_unsorted_ = false;
  voxel_size_m_ = voxel_size_m;
  inv_voxel_size_ = 1.0 / voxel_size_m;
  origin_m_ = origin_m;
  stats_ = {};
  return ok_status();
}

std::uint64_t VoxelFilter::buffer_bytes() const noexcept {
  // The merge tree's arrays, sized in configure(): head_, end_ and head_key_ per leaf, tree_ two.
  const std::uint64_t leaves = head_ ? std::bit_ceil(run_begin_.capacity()) : 0;
  return buffer_bytes_of(entries_, run_begin_) +
         leaves *
             (sizeof(head_[0]) + sizeof(end_[0]) + sizeof(head_key_[0]) + 2 * sizeof(tree_[0]));
}

bool VoxelFilter::key_of(const Point3f& p, std::uint64_t& key) const noexcept {
  const double c[3] = {(static_cast<double>(p.x_m) - origin_m_.x_m) * inv_voxel_size_,
                       (static_cast<double>(p.y_m) - origin_m_.y_m) * inv_voxel_size_,
                       (static_cast<double>(p.z_m) - origin_m_.z_m) * inv_voxel_size_};
  key = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const double f = std::floor(c[axis]);
    // Compare in double before converting, so huge values never overflow the integer cast.
    if (!(f >= -static_cast<double>(kKeyHalfRange)) || !(f < static_cast<double>(kKeyHalfRange))) {
      return false;
    }
    const auto biased = static_cast<std::uint64_t>(static_cast<std::int64_t>(f) + kKeyHalfRange);
    key |= biased << (kKeyBits * axis);
  }
  return true;
}

void VoxelFilter::add(std::span<const Point3f> points) noexcept {
  stats_.added += points.size();
  const std::size_t first = entries_.size();
  for (const Point3f& p : points) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m)) {
      ++stats_.dropped_non_finite;
      continue;
    }
    std::uint64_t key = 0;
    if (!key_of(p, key)) {
      ++stats_.dropped_out_of_range;
      continue;
    }
    if (!entries_.try_push_back(Entry{key, p})) {
      ++stats_.dropped_capacity;
      continue;
    }
    ++stats_.accepted;
  }
  if (entries_.size() == first) return;
  const auto key_less = [](const Entry& a, const Entry& b) { return a.key < b.key; };
  if (last_run_unsorted_ || !run_begin_.try_push_back(first)) {
    last_run_unsorted_ = true;  // out of runs: these points join the last run, sorted by finish()
    return;
  }
  // std::sort is an in-place introsort: it never allocates (std::stable_sort would).
  std::sort(entries_.begin() + static_cast<std::ptrdiff_t>(first), entries_.end(), key_less);
  merge_tail_runs();
}

std::size_t VoxelFilter::run_size(std::size_t r) const noexcept {
  const std::size_t end = r + 1 < run_begin_.size() ? run_begin_[r + 1] : entries_.size();
  return end - run_begin_[r];
}

void VoxelFilter::merge_tail_runs() noexcept {
  // Keep the runs' sizes growing geometrically towards the oldest (as a binary counter does), so
  // about log2(scans) runs are left for finish(). The scratch is the unused tail of the entry
  // buffer; a merge whose smaller run does not fit there is left for finish().
  while (run_begin_.size() >= 2) {
    const std::size_t b = run_begin_.size() - 1;
    const std::size_t size_a = run_size(b - 1), size_b = run_size(b);
    if (size_a > 2 * size_b) return;
    const std::size_t free = entries_.capacity() - entries_.size();
    if (std::min(size_a, size_b) > free) return;
    Entry* const base = entries_.data();
    Entry* const a = base + run_begin_[b - 1];
    Entry* const mid = base + run_begin_[b];
    Entry* const end = base + entries_.size();
    Entry* const scratch = end;  // inside the allocation, beyond the size: trivially copyable
    if (size_a <= size_b) {
      // Run a out, then forward: a's entries first on equal keys (the order they were added).
      std::uninitialized_copy(a, mid, scratch);
      const Entry* x = scratch;
      const Entry* const x_end = scratch + size_a;
      const Entry* y = mid;
      Entry* out = a;
      while (x != x_end && y != end) *out++ = (y->key < x->key) ? *y++ : *x++;
      while (x != x_end) *out++ = *x++;  // the rest of b is in place already
    } else {
      // Run b out, then backward: b's entries last on equal keys.
      std::uninitialized_copy(mid, end, scratch);
      const Entry* x = mid;               // one past a's remaining entries
      const Entry* y = scratch + size_b;  // one past b's remaining entries
      Entry* out = end;
      while (x != a && y != scratch) {
        *--out = (y[-1].key < x[-1].key) ? *--x : *--y;
      }
      while (y != scratch) *--out = *--y;  // the rest of a is in place already
    }
    run_begin_.pop_back();
  }
}

Result<VoxelStats> VoxelFilter::finish(FixedVector<Point3f>& out) {
  const auto key_less = [](const Entry& a, const Entry& b) { return a.key < b.key; };
  const std::size_t runs = run_begin_.size();
  if (last_run_unsorted_) {
    std::sort(entries_.begin() + static_cast<std::ptrdiff_t>(run_begin_.back()), entries_.end(),
              key_less);
    last_run_unsorted_ = false;
  }
  // The tournament tree: leaves [leaves, 2 leaves) are the runs (padding runs are empty); node n
  // holds the run with the smallest head key below it, the lower run on ties, so equal keys come
  // out run by run, in the order they were added.
  const std::size_t leaves = runs == 0 ? 1 : std::bit_ceil(runs);
  for (std::size_t r = 0; r < leaves; ++r) {
    head_[r] = r < runs ? run_begin_[r] : 0;
    end_[r] = r < runs ? (r + 1 < runs ? run_begin_[r + 1] : entries_.size()) : 0;
    head_key_[r] = head_[r] < end_[r] ? entries_[head_[r]].key : kNoKey;
  }
  const auto winner = [&](std::size_t node) -> std::uint32_t {
    const std::uint32_t a = tree_[2 * node], b = tree_[2 * node + 1];
    return head_key_[b] < head_key_[a] ? b : a;
  };
  for (std::size_t r = 0; r < leaves; ++r) tree_[leaves + r] = static_cast<std::uint32_t>(r);
  for (std::size_t node = leaves - 1; node >= 1; --node) tree_[node] = winner(node);

  out.clear();
  std::size_t voxels = 0;
  bool overflow = false;
  while (true) {
    const std::uint32_t run = tree_[1];
    const std::uint64_t key = head_key_[run];
    if (key == kNoKey) break;
    // Every entry of this voxel: run by run (the winner keeps winning while its head has the key,
    // since every lower run's head is larger).
    double sx = 0.0, sy = 0.0, sz = 0.0;
    std::size_t n = 0;
    while (head_key_[tree_[1]] == key) {
      const std::uint32_t r = tree_[1];
      std::size_t i = head_[r];
      const std::size_t end = end_[r];
      do {
        sx += entries_[i].point.x_m;
        sy += entries_[i].point.y_m;
        sz += entries_[i].point.z_m;
        ++n;
        ++i;
      } while (i < end && entries_[i].key == key);
      head_[r] = i;
      head_key_[r] = i < end ? entries_[i].key : kNoKey;
      for (std::size_t node = (leaves + r) >> 1; node >= 1; node >>= 1) tree_[node] = winner(node);
    }
    ++voxels;
    if (overflow) continue;
    const double count = static_cast<double>(n);
    if (!out.try_push_back(Point3f{static_cast<float>(sx / count), static_cast<float>(sy / count),
                                   static_cast<float>(sz / count)})) {
      overflow = true;
    }
  }
  if (overflow) {
    out.clear();  // the entries and runs are untouched: finish() may be called again
    return fail(ErrorCode::kCapacity, "voxel filter: " + std::to_string(voxels) +
                                          " voxels do not fit an output of capacity " +
                                          std::to_string(out.capacity()));
  }
  stats_.kept = out.size();
  const VoxelStats result = stats_;
  entries_.clear();
  run_begin_.clear();
  stats_ = {};
  return result;
}

}  // namespace sylva
