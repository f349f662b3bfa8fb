// StemCurveSlots (see stem_curve_slots.hpp).
#include "rt/pipeline/stem_curve_slots.hpp"

#include <algorithm>

#include "core/base/buffer_bytes.hpp"

namespace sylva {

void StemCurveSlots::configure(std::size_t rows_per_tree, std::size_t reserved_trees,
                               std::size_t max_trees) {
  rows_per_tree_ = rows_per_tree;
  chunks_.clear();
  const std::size_t reserved_chunks = (reserved_trees + kTreesPerChunk - 1) / kTreesPerChunk;
  chunks_.reserve(std::max(reserved_chunks, (max_trees + kTreesPerChunk - 1) / kTreesPerChunk));
  for (std::size_t c = 0; c < reserved_chunks; ++c) {
    chunks_.push_back(
        std::make_unique_for_overwrite<StemCurveRow[]>(kTreesPerChunk * rows_per_tree));
  }
  slot_of_tree_.assign(max_trees, kNoSlot);
  slots_used_ = 0;
  rows_cut_.store(0, std::memory_order_relaxed);
}

void StemCurveSlots::reserve_slot(std::uint32_t tree_id) {
  if (tree_id >= slot_of_tree_.size()) slot_of_tree_.resize(tree_id + 1, kNoSlot);
  std::uint32_t& slot = slot_of_tree_[tree_id];
  if (slot != kNoSlot) return;
  if (slots_used_ / kTreesPerChunk >= chunks_.size()) {
    chunks_.push_back(
        std::make_unique_for_overwrite<StemCurveRow[]>(kTreesPerChunk * rows_per_tree_));
  }
  slot = slots_used_++;
}

std::span<const StemCurveRow> StemCurveSlots::store(std::uint32_t tree_id,
                                                    std::span<const StemCurveRow> rows) {
  reserve_slot(tree_id);
  const std::uint32_t slot = slot_of_tree_[tree_id];
  StemCurveRow* base =
      chunks_[slot / kTreesPerChunk].get() + (slot % kTreesPerChunk) * rows_per_tree_;
  const std::size_t n = std::min(rows.size(), rows_per_tree_);
  rows_cut_.fetch_add(rows.size() - n, std::memory_order_relaxed);
  std::copy_n(rows.begin(), n, base);
  return {base, n};
}

std::span<const StemCurveRow> StemCurveSlots::translate(std::uint32_t tree_id, std::size_t rows,
                                                        double dx_m, double dy_m) {
  if (tree_id >= slot_of_tree_.size() || slot_of_tree_[tree_id] == kNoSlot) return {};
  const std::uint32_t slot = slot_of_tree_[tree_id];
  StemCurveRow* base =
      chunks_[slot / kTreesPerChunk].get() + (slot % kTreesPerChunk) * rows_per_tree_;
  const std::size_t n = std::min(rows, rows_per_tree_);
  for (std::size_t i = 0; i < n; ++i) {
    base[i].x_m += dx_m;
    base[i].y_m += dy_m;
  }
  return {base, n};
}

std::uint64_t StemCurveSlots::buffer_bytes() const noexcept {
  std::uint64_t bytes = sylva::buffer_bytes(slot_of_tree_);
  const std::uint64_t chunk_bytes =
      static_cast<std::uint64_t>(kTreesPerChunk) * rows_per_tree_ * sizeof(StemCurveRow);
  for (const auto& chunk : chunks_) bytes += storage_bytes_at(chunk.get(), chunk_bytes);
  return bytes;
}

}  // namespace sylva
