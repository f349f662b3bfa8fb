// TaskPool: a TaskRunner (core/base/task_runner.hpp) over helper threads owned here, in rt/.
//
// TaskPool(lanes) starts lanes - 1 helper threads at construction (start-up); run() publishes the
// tasks, the calling thread works on them as lane 0 and each helper as its own lane, tasks being
// claimed one at a time from an atomic counter, and run() returns when every task is done and
// every helper has left the job (so no helper can touch a finished job's context). run() never
// allocates. One caller at a time (the payload worker); not reentrant.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/base/task_runner.hpp"

namespace sylva::rt {

class TaskPool final : public TaskRunner {
 public:
  /// lanes >= 1; the helpers are named `name`-1, `name`-2, ... (visible in top).
  explicit TaskPool(std::size_t lanes, const std::string& name = "sylva-seg");
  ~TaskPool() override;
  TaskPool(const TaskPool&) = delete;
  TaskPool& operator=(const TaskPool&) = delete;

  [[nodiscard]] std::size_t lanes() const noexcept override { return helper_count_ + 1; }
  void run(std::size_t count, TaskFn fn, void* context) override;

  /// Heap allocations the helper threads made in their tasks so far (they are steady-state
  /// threads from their start; the caller's own, lane 0, count on the caller's thread).
  [[nodiscard]] std::uint64_t helper_allocations() const noexcept;
  /// Tasks each lane has run so far (tests: that the helpers really took part).
  [[nodiscard]] std::uint64_t tasks_run(std::size_t lane) const noexcept {
    return lane < lanes() ? tasks_run_[lane].load(std::memory_order_relaxed) : 0;
  }

 private:
  struct Job {
    TaskFn fn = nullptr;
    void* context = nullptr;
    std::size_t count = 0;
  };
  void helper_main(std::size_t lane);
  void drain(const Job& job, std::size_t lane);
  void drain_alone(const Job& job);

  const std::size_t helper_count_;
  std::mutex mutex_;
  std::condition_variable wake_;  // helpers: a new job (or stop)
  std::condition_variable done_;  // the caller: every helper has left the job
  Job job_;
  std::uint64_t generation_ = 0;
  std::size_t joined_ = 0;  // helpers that took the current generation
  std::size_t busy_ = 0;    // helpers still working on it
  bool stop_ = false;
  std::atomic<std::size_t> next_{0};
  std::vector<std::atomic<std::uint64_t>> tasks_run_;
  // Relaxed: written by each helper after a job, read after run() returned (its mutex orders it).
  std::vector<std::atomic<std::uint64_t>> allocations_;
  std::vector<std::thread> helpers_;
};

}  // namespace sylva::rt
