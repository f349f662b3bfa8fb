// TaskPool (see task_pool.hpp).
#include "rt/task_pool.hpp"

#include <algorithm>

#include "core/base/alloc_guard.hpp"
#include "rt/thread_setup.hpp"

namespace sylva::rt {

TaskPool::TaskPool(std::size_t lanes, const std::string& name)
    : helper_count_(std::max<std::size_t>(lanes, 1) - 1),
      tasks_run_(helper_count_ + 1),
      allocations_(helper_count_ + 1) {
  for (auto& n : tasks_run_) n.store(0, std::memory_order_relaxed);
  for (auto& n : allocations_) n.store(0, std::memory_order_relaxed);
  for (std::size_t lane = 1; lane <= helper_count_; ++lane) {
    helpers_.emplace_back([this, lane, name] {
      name_this_thread(name + "-" + std::to_string(lane));
      // From here on a helper only waits and runs tasks: whatever it allocates is counted.
      alloc_guard::enter_steady_state();
      helper_main(lane);
    });
  }
}

TaskPool::~TaskPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : helpers_) t.join();
}

void TaskPool::drain(const Job& job, std::size_t lane) {
  std::uint64_t ran = 0;
  while (true) {
    const std::size_t i = next_.fetch_add(1, std::memory_order_relaxed);
    if (i >= job.count) break;
    job.fn(job.context, i, lane);
    ++ran;
  }
  tasks_run_[lane].fetch_add(ran, std::memory_order_relaxed);
  if (lane > 0) {
    allocations_[lane].store(alloc_guard::this_thread_steady_state_allocations(),
                             std::memory_order_relaxed);
  }
}

std::uint64_t TaskPool::helper_allocations() const noexcept {
  std::uint64_t sum = 0;
  for (std::size_t lane = 1; lane < allocations_.size(); ++lane) {
    sum += allocations_[lane].load(std::memory_order_relaxed);
  }
  return sum;
}

void TaskPool::run(std::size_t count, TaskFn fn, void* context) {
  if (count == 0) return;
  const Job job{fn, context, count};
  if (helper_count_ == 0 || count == 1) {
    drain_alone(job);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job_ = job;
    next_.store(0, std::memory_order_relaxed);
    joined_ = 0;
    ++generation_;
  }
  wake_.notify_all();
  drain(job, 0);
  // Every helper must have joined this job and left it: then none can still be inside it, and
  // none can join it late (after its context is gone).
  std::unique_lock<std::mutex> lock(mutex_);
  done_.wait(lock, [&] { return joined_ == helper_count_ && busy_ == 0; });
}

void TaskPool::drain_alone(const Job& job) {
  for (std::size_t i = 0; i < job.count; ++i) job.fn(job.context, i, 0);
  tasks_run_[0].fetch_add(job.count, std::memory_order_relaxed);
}

void TaskPool::helper_main(std::size_t lane) {
  std::uint64_t seen = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
    if (stop_) return;
    seen = generation_;
    const Job job = job_;
    ++joined_;
    ++busy_;
    lock.unlock();
    drain(job, lane);
    lock.lock();
    --busy_;
    if (busy_ == 0 && joined_ == helper_count_) done_.notify_one();
  }
}

}  // namespace sylva::rt
