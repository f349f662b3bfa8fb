// The fixed memory budget: every buffer the runtime sizes at start-up is listed with its bytes,
// and the sum is checked against memory.memory_budget_mb before anything runs.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/base/result.hpp"

namespace sylva::rt {

struct BudgetItem {
  std::string name;  ///< e.g. "scan slots (64 x 131072 points x 24 B)"
  std::uint64_t bytes = 0;
};

class MemoryBudget {
 public:
  void add(std::string name, std::uint64_t bytes) { items_.push_back({std::move(name), bytes}); }
  [[nodiscard]] std::uint64_t total_bytes() const noexcept;
  [[nodiscard]] const std::vector<BudgetItem>& items() const noexcept { return items_; }
  /// kCapacity naming the total, the budget and every item when the sum does not fit.
  [[nodiscard]] Status check(double budget_mb) const;
  /// One line per item and the total, for logs and the benchmark report.
  [[nodiscard]] std::string describe() const;

 private:
  std::vector<BudgetItem> items_;
};

}  // namespace sylva::rt
