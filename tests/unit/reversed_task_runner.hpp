// ReversedTaskRunner: a TaskRunner for tests that claims three lanes and runs the tasks last to
// first on the calling thread, each on another lane, so that any dependence of a result on task
// order or lane shows (core/base/task_runner.hpp asks that there be none).
#pragma once

#include <cstddef>

#include "core/base/task_runner.hpp"

namespace sylva::test_support {

class ReversedTaskRunner final : public TaskRunner {
 public:
  [[nodiscard]] std::size_t lanes() const noexcept override { return 3; }
  void run(std::size_t count, TaskFn fn, void* context) override {
    for (std::size_t i = count; i-- > 0;) fn(context, i, (count - i) % 3);
    tasks += count;
  }
  std::size_t tasks = 0;  ///< tasks run so far
};

}  // namespace sylva::test_support
