// TaskRunner: how a core algorithm hands independent pieces of work to the caller's threads.
//
// Core is single-threaded and owns no threads; where its work splits into independent tasks (the
// per-cluster cylinder fits of a payload), it calls run() on a runner the caller passes in. The
// base class runs the tasks in order on the calling thread; rt/ provides one that spreads them over
// worker threads. A task gets its index and a *lane* < lanes(): no two tasks that run at the same
// time share a lane, so per-lane scratch needs no locks. Results must not depend on which lane or
// thread ran a task (each task writes only its own outputs).
#pragma once

#include <cstddef>

namespace sylva {

class TaskRunner {
 public:
  /// fn(context, task, lane): one task. A plain function pointer, so run() never allocates.
  using TaskFn = void (*)(void* context, std::size_t task, std::size_t lane);

  virtual ~TaskRunner() = default;
  /// Tasks that may run at the same time (1 for the base class).
  [[nodiscard]] virtual std::size_t lanes() const noexcept { return 1; }
  /// Runs fn for every task in [0, count) and returns when all are done.
  virtual void run(std::size_t count, TaskFn fn, void* context) {
    for (std::size_t i = 0; i < count; ++i) fn(context, i, 0);
  }
};

}  // namespace sylva
