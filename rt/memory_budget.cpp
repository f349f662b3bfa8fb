// The memory budget check (see memory_budget.hpp).
#include "rt/memory_budget.hpp"

#include <cstdio>

namespace sylva::rt {
namespace {

std::string mb(std::uint64_t bytes) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.1f MB", static_cast<double>(bytes) / (1024.0 * 1024.0));
  return buffer;
}

}  // namespace

std::uint64_t MemoryBudget::total_bytes() const noexcept {
  std::uint64_t total = 0;
  for (const BudgetItem& item : items_) total += item.bytes;
  return total;
}

std::string MemoryBudget::describe() const {
  std::string text;
  for (const BudgetItem& item : items_) text += "  " + item.name + ": " + mb(item.bytes) + "\n";
  text += "  total: " + mb(total_bytes()) + "\n";
  return text;
}

Status MemoryBudget::check(double budget_mb) const {
  const double total_mb = static_cast<double>(total_bytes()) / (1024.0 * 1024.0);
  if (total_mb <= budget_mb) return {};
  char head[160];
  std::snprintf(head, sizeof(head),
                "memory.memory_budget_mb: the buffers need %.1f MB but the budget is %.1f MB; "
                "lower the capacities or raise the budget:\n",
                total_mb, budget_mb);
  return fail(ErrorCode::kCapacity, head + describe());
}

}  // namespace sylva::rt
