// The allocation guard: makes "nothing allocates after start-up" checkable.
//
// A thread calls enter_steady_state() once its stage is configured; from then on every heap
// allocation it makes is counted. The counting is done by replacement operator new / malloc in
// alloc_guard_hooks.cpp, an object library linked into the tests, the benchmarks and the sylva
// binary (so `sylva bench deadline` reports the count). Without the hooks, hooks_installed() is
// false and the counters stay at zero; tests assert hooks_installed() so they cannot pass
// vacuously. Thread-safety: the per-thread flag is thread_local; the totals are relaxed atomics.
#pragma once

#include <cstdint>

namespace sylva::alloc_guard {

/// Marks the calling thread steady-state: its allocations are counted from now on.
void enter_steady_state() noexcept;
/// Ends the calling thread's steady state (shutdown, reconfiguration).
void leave_steady_state() noexcept;
/// Whether the calling thread is marked steady-state.
[[nodiscard]] bool in_steady_state() noexcept;

/// Allocations made by steady-state threads since start (all threads).
[[nodiscard]] std::uint64_t steady_state_allocations() noexcept;
/// Allocations made by the calling thread while it was steady-state.
[[nodiscard]] std::uint64_t this_thread_steady_state_allocations() noexcept;
/// True when the replacement allocation functions are linked into this program.
[[nodiscard]] bool hooks_installed() noexcept;

/// Allocations a steady-state thread made inside a LibraryScope (a third-party library's own
/// allocator, e.g. Embree's BVH builds, whose memory is bounded through its memory monitor):
/// counted apart from steady_state_allocations(), not in it.
[[nodiscard]] std::uint64_t library_allocations() noexcept;
[[nodiscard]] std::uint64_t this_thread_library_allocations() noexcept;

/// Called by the hooks on every allocation; public only so the hooks can reach it.
void note_allocation() noexcept;

/// RAII: the calling thread's allocations inside are a library's own (see library_allocations).
class LibraryScope {
 public:
  LibraryScope() noexcept;
  ~LibraryScope();
  LibraryScope(const LibraryScope&) = delete;
  LibraryScope& operator=(const LibraryScope&) = delete;

 private:
  bool was_inside_;
};

/// RAII: marks the calling thread steady-state for its lifetime.
class SteadyStateScope {
 public:
  SteadyStateScope() noexcept : was_steady_(in_steady_state()) { enter_steady_state(); }
  ~SteadyStateScope() {
    if (!was_steady_) leave_steady_state();
  }
  SteadyStateScope(const SteadyStateScope&) = delete;
  SteadyStateScope& operator=(const SteadyStateScope&) = delete;

 private:
  bool was_steady_;
};

/// Counts the calling thread's steady-state allocations made inside `fn`.
template <typename Fn>
std::uint64_t count_allocations(Fn&& fn) {
  const std::uint64_t before = this_thread_steady_state_allocations();
  {
    SteadyStateScope scope;
    fn();
  }
  return this_thread_steady_state_allocations() - before;
}

}  // namespace sylva::alloc_guard
