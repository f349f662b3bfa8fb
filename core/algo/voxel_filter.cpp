// VoxelFilter: packed keys, each scan sorted and reduced as it is added, runs merged (and their
// shared voxels folded) as a binary counter, one tournament-tree merge of the runs left at
// finish() with the centroid of each voxel written as its entries come out.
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
         storage_bytes_at(head_.get(), leaves * sizeof(head_[0])) +
         storage_bytes_at(end_.get(), leaves * sizeof(end_[0])) +
         storage_bytes_at(head_key_.get(), leaves * sizeof(head_key_[0])) +
         storage_bytes_at(tree_.get(), 2 * leaves * sizeof(tree_[0]));
}

bool VoxelFilter::key_of(const Point3f& p, std::uint64_t& key) const noexcept {
  Entry entry{};
  key = 0;
  if (!entry_of(p, entry)) return false;
  key = entry.key;
  return true;
}

bool VoxelFilter::entry_of(const Point3f& p, Entry& entry) const noexcept {
  const double c[3] = {(static_cast<double>(p.x_m) - origin_m_.x_m) * inv_voxel_size_,
                       (static_cast<double>(p.y_m) - origin_m_.y_m) * inv_voxel_size_,
                       (static_cast<double>(p.z_m) - origin_m_.z_m) * inv_voxel_size_};
  float offset[3];
  std::uint64_t key = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const double f = std::floor(c[axis]);
    // Compare in double before converting, so huge values never overflow the integer cast.
    if (!(f >= -static_cast<double>(kKeyHalfRange)) || !(f < static_cast<double>(kKeyHalfRange))) {
      return false;
    }
    const auto biased = static_cast<std::uint64_t>(static_cast<std::int64_t>(f) + kKeyHalfRange);
    key |= biased << (kKeyBits * axis);
    offset[axis] = static_cast<float>((c[axis] - f) * voxel_size_m_);
  }
  entry = Entry{key, offset[0], offset[1], offset[2], 1};
  return true;
}

namespace {

/// Folds `from` into `into` (the same voxel).
template <typename E>
void fold(E& into, const E& from) noexcept {
  into.sx += from.sx;
  into.sy += from.sy;
  into.sz += from.sz;
  into.count += from.count;
}

}  // namespace

std::size_t VoxelFilter::open_run_limit() const noexcept {
  const std::size_t free = entries_.capacity() - entries_.size();
  // The open run takes at most half the free room, so that merging it into the run before it
  // always finds its copy's scratch in the other half.
  return run_begin_.empty() || last_run_unsorted_ ? free : free / 2;
}

void VoxelFilter::add(std::span<const Point3f> points) noexcept {
  stats_.added += points.size();
  std::size_t first = entries_.size();  // the open run: this scan's entries, not yet sorted
  std::size_t limit = open_run_limit();
  for (const Point3f& p : points) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m)) {
      ++stats_.dropped_non_finite;
      continue;
    }
    Entry entry{};
    if (!entry_of(p, entry)) {
      ++stats_.dropped_out_of_range;
      continue;
    }
    if (entries_.size() - first >= limit) {
      // Fold what the open run holds into the runs before it, and start another.
      close_run(first);
      first = entries_.size();
      limit = open_run_limit();
      if (limit == 0) {
        ++stats_.dropped_capacity;
        continue;
      }
    }
    (void)entries_.try_push_back(entry);  // within the limit: there is room
    ++stats_.accepted;
  }
  close_run(first);
}

void VoxelFilter::close_run(std::size_t first) noexcept {
  if (entries_.size() == first) return;
  if (last_run_unsorted_ || !run_begin_.try_push_back(first)) {
    last_run_unsorted_ = true;  // out of runs: these points join the last run, sorted by finish()
    return;
  }
  // std::sort is an in-place introsort: it never allocates (std::stable_sort would).
  Entry* const begin = entries_.data() + first;
  Entry* const end = entries_.data() + entries_.size();
  std::sort(begin, end, [](const Entry& a, const Entry& b) { return a.key < b.key; });
  Entry* out = begin;  // fold equal keys: the run holds each voxel once
  for (const Entry* e = begin + 1; e != end; ++e) {
    if (e->key == out->key) {
      fold(*out, *e);
    } else {
      *++out = *e;
    }
  }
  entries_.truncate(static_cast<std::size_t>(out + 1 - entries_.data()));
  merge_tail_runs();
}

std::size_t VoxelFilter::run_size(std::size_t r) const noexcept {
  const std::size_t end = r + 1 < run_begin_.size() ? run_begin_[r + 1] : entries_.size();
  return end - run_begin_[r];
}

void VoxelFilter::merge_tail_runs() noexcept {
  // Keep the runs' sizes growing geometrically towards the oldest (as a binary counter does), so
  // about log2(scans) runs are left for finish(). The scratch is the unused tail of the entry
  // buffer; a merge whose smaller run does not fit there is left for later. Once less than a
  // quarter of the buffer is free, runs merge whatever their sizes: every merge folds the voxels
  // both hold, and the newest run (at most half the free room, see open_run_limit()) always fits.
  while (run_begin_.size() >= 2 && !last_run_unsorted_) {
    const std::size_t b = run_begin_.size() - 1;
    const std::size_t size_a = run_size(b - 1), size_b = run_size(b);
    const std::size_t free = entries_.capacity() - entries_.size();
    const bool tight = free < entries_.capacity() / 4;
    if (!tight && size_a > 2 * size_b) return;
    if (std::min(size_a, size_b) > free) return;
    merge_last_two();
  }
}

void VoxelFilter::merge_last_two() noexcept {
  const std::size_t b = run_begin_.size() - 1;
  const std::size_t size_a = run_size(b - 1), size_b = run_size(b);
  Entry* const base = entries_.data();
  Entry* const a = base + run_begin_[b - 1];
  Entry* const mid = base + run_begin_[b];
  Entry* const end = base + entries_.size();
  Entry* const scratch = end;  // inside the allocation, beyond the size: trivially copyable
  // Each run holds a voxel once, so a voxel meets itself at most once: fold it into the entry
  // just written.
  if (size_a <= size_b) {
    // Run a out, then forward; the output never overtakes run b's next entry.
    std::uninitialized_copy(a, mid, scratch);
    const Entry* x = scratch;
    const Entry* const x_end = scratch + size_a;
    const Entry* y = mid;
    Entry* out = a;
    const auto put = [&](const Entry& e) {
      if (out != a && out[-1].key == e.key) {
        fold(out[-1], e);
      } else {
        *out++ = e;
      }
    };
    while (x != x_end && y != end) put((y->key < x->key) ? *y++ : *x++);
    while (x != x_end) put(*x++);
    while (y != end) put(*y++);  // in place while nothing folded; moved down once something has
    entries_.truncate(static_cast<std::size_t>(out - base));
  } else {
    // Run b out, then backward; the output never overtakes run a's next entry. It ends at `end`
    // and is moved down to `a` when voxels were folded.
    std::uninitialized_copy(mid, end, scratch);
    const Entry* x = mid;               // one past a's remaining entries
    const Entry* y = scratch + size_b;  // one past b's remaining entries
    Entry* out = end;
    const auto put = [&](const Entry& e) {
      if (out != end && out->key == e.key) {
        fold(*out, e);
      } else {
        *--out = e;
      }
    };
    while (x != a && y != scratch) put((y[-1].key < x[-1].key) ? *--x : *--y);
    while (y != scratch) put(*--y);
    while (x != a) put(*--x);
    const auto merged = static_cast<std::size_t>(end - out);
    if (out != a) std::copy(out, end, a);  // forward copy into a lower range: safe
    entries_.truncate(static_cast<std::size_t>(a - base) + merged);
  }
  run_begin_.pop_back();
}

Result<VoxelStats> VoxelFilter::finish(FixedVector<Point3f>& out) {
  if (last_run_unsorted_) {
    std::sort(entries_.begin() + static_cast<std::ptrdiff_t>(run_begin_.back()), entries_.end(),
              [](const Entry& a, const Entry& b) { return a.key < b.key; });
    last_run_unsorted_ = false;
  }
  const std::size_t voxels = merge_runs(out, 0);
  if (voxels > out.capacity()) {
    // More voxels than the output holds: write an even thinning of them instead (a second merge,
    // only in this case), so no part of the payload is lost as a whole; the rest is counted.
    (void)merge_runs(out, voxels);
    stats_.thinned_voxels = voxels - out.size();
  }
  stats_.kept = out.size();
  const VoxelStats result = stats_;
  entries_.clear();
  run_begin_.clear();
  stats_ = {};
  return result;
}

std::size_t VoxelFilter::merge_runs(FixedVector<Point3f>& out, std::size_t total) {
  const std::size_t runs = run_begin_.size();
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
  const std::size_t cap = out.capacity();
  std::size_t voxels = 0;
  while (true) {
    const std::uint32_t run = tree_[1];
    const std::uint64_t key = head_key_[run];
    if (key == kNoKey) break;
    // Every entry of this voxel: run by run (the winner keeps winning while its head has the key,
    // since every lower run's head is larger).
    double sx = 0.0, sy = 0.0, sz = 0.0;
    std::uint64_t n = 0;
    while (head_key_[tree_[1]] == key) {
      const std::uint32_t r = tree_[1];
      std::size_t i = head_[r];
      const std::size_t end = end_[r];
      do {
        sx += entries_[i].sx;
        sy += entries_[i].sy;
        sz += entries_[i].sz;
        n += entries_[i].count;
        ++i;
      } while (i < end && entries_[i].key == key);
      head_[r] = i;
      head_key_[r] = i < end ? entries_[i].key : kNoKey;
      for (std::size_t node = (leaves + r) >> 1; node >= 1; node >>= 1) tree_[node] = winner(node);
    }
    const std::size_t j = voxels++;
    // total > 0: keep voxel j when floor(j * cap / total) advances (exactly cap of them).
    const bool keep = total == 0 ? !out.full() : (j * cap) / total != ((j + 1) * cap) / total;
    if (!keep) continue;
    const double count = static_cast<double>(n);
    double corner[3];
    for (int axis = 0; axis < 3; ++axis) {
      const auto biased = static_cast<std::int64_t>((key >> (kKeyBits * axis)) & kKeyMask);
      corner[axis] = static_cast<double>(biased - kKeyHalfRange) * voxel_size_m_;
    }
    (void)out.try_push_back(Point3f{static_cast<float>(origin_m_.x_m + corner[0] + sx / count),
                                    static_cast<float>(origin_m_.y_m + corner[1] + sy / count),
                                    static_cast<float>(origin_m_.z_m + corner[2] + sz / count)});
  }
  return voxels;
}

}  // namespace sylva
