// StemCurveSlots: where the trees' stem curves live, without an allocation per tree.
//
// Each tree gets a slot of `rows_per_tree` rows (the reconstructor's slice capacity) when its
// first reconstruction is attempted (a failed attempt keeps its slot); a later one overwrites it.
// Slots come from chunks of kTreesPerChunk that never move, so the span a TreeResult holds stays
// valid for the mission; configure() allocates the chunks for `reserved_trees` at once, and a
// mission that attempts more trees adds a chunk (an allocation the guard counts; nothing is lost).
// Not thread-safe: owned by the payload worker.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "core/stem/stem_reconstruction.hpp"

namespace sylva {

class StemCurveSlots {
 public:
  static constexpr std::size_t kTreesPerChunk = 256;

  /// Start-up: drops every curve, sizes the slots. Allocates.
  void configure(std::size_t rows_per_tree, std::size_t reserved_trees, std::size_t max_trees);
  /// Gives the tree its slot if it has none (this may add a chunk). Before store() from a
  /// helper thread: store() into an existing slot touches that slot only.
  void reserve_slot(std::uint32_t tree_id);
  /// Copies `rows` (at most rows_per_tree of them; the rest are cut and counted) into the tree's
  /// slot (reserve_slot() first when other threads store at the same time) and returns the
  /// stored curve.
  std::span<const StemCurveRow> store(std::uint32_t tree_id, std::span<const StemCurveRow> rows);

  /// Moves the first `rows` rows of the tree's stored curve by (dx, dy); returns them.
  std::span<const StemCurveRow> translate(std::uint32_t tree_id, std::size_t rows, double dx_m,
                                          double dy_m);

  [[nodiscard]] std::uint64_t rows_cut() const noexcept {
    return rows_cut_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint64_t buffer_bytes() const noexcept;

 private:
  static constexpr std::uint32_t kNoSlot = 0xFFFFFFFFu;
  std::size_t rows_per_tree_ = 0;
  std::vector<std::unique_ptr<StemCurveRow[]>> chunks_;
  std::vector<std::uint32_t> slot_of_tree_;
  std::uint32_t slots_used_ = 0;
  std::atomic<std::uint64_t> rows_cut_{0};  // relaxed: a statistic, read after the pass
};

}  // namespace sylva
