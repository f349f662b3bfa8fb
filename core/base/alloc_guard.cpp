// Counters of the allocation guard (see alloc_guard.hpp). Never allocates itself.
#include "core/base/alloc_guard.hpp"

#include <atomic>

namespace sylva::alloc_guard {
namespace {
// initial-exec: the flag is read inside malloc, where a lazily allocated TLS block would recurse.
thread_local bool t_steady __attribute__((tls_model("initial-exec"))) = false;
thread_local std::uint64_t t_count __attribute__((tls_model("initial-exec"))) = 0;
thread_local bool t_in_library __attribute__((tls_model("initial-exec"))) = false;
thread_local std::uint64_t t_library_count __attribute__((tls_model("initial-exec"))) = 0;
// Relaxed: a statistic read after the threads of interest have been joined or quiesced.
std::atomic<std::uint64_t> g_count{0};
std::atomic<std::uint64_t> g_library_count{0};
}  // namespace

// Defined (strongly) by alloc_guard_hooks.cpp when the hooks are linked.
extern "C" __attribute__((weak)) int sylva_alloc_guard_hooks_linked;

void enter_steady_state() noexcept { t_steady = true; }
void leave_steady_state() noexcept { t_steady = false; }
bool in_steady_state() noexcept { return t_steady; }
std::uint64_t steady_state_allocations() noexcept {
  return g_count.load(std::memory_order_relaxed);
}
std::uint64_t this_thread_steady_state_allocations() noexcept { return t_count; }
bool hooks_installed() noexcept { return &sylva_alloc_guard_hooks_linked != nullptr; }

std::uint64_t library_allocations() noexcept {
  return g_library_count.load(std::memory_order_relaxed);
}
std::uint64_t this_thread_library_allocations() noexcept { return t_library_count; }

LibraryScope::LibraryScope() noexcept : was_inside_(t_in_library) { t_in_library = true; }
LibraryScope::~LibraryScope() { t_in_library = was_inside_; }

void note_allocation() noexcept {
  if (!t_steady) return;
  if (t_in_library) {
    ++t_library_count;
    g_library_count.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  ++t_count;
  g_count.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace sylva::alloc_guard
