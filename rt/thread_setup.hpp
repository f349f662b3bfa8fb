// Real-time set-up of the calling thread and the process: priority, affinity, locked memory.
//
// Each call reports what it could not do as a Status whose message the caller logs as a warning:
// without CAP_SYS_NICE the pipeline runs with normal scheduling, which is correct but not
// real-time.
#pragma once

#include <string>

#include "core/base/result.hpp"
#include "rt/rt_config.hpp"

namespace sylva::rt {

/// Names the calling thread (visible in top, gdb, perf); at most 15 characters are kept.
void name_this_thread(const std::string& name);
/// SCHED_FIFO at config.priority (if > 0) and pinning to config.cpu (if >= 0).
Status apply_thread_config(const ThreadConfig& config, const std::string& thread_name);
/// mlockall(MCL_CURRENT | MCL_FUTURE); pre-faults `prefault_stack_bytes` of the caller's stack.
Status lock_process_memory(std::size_t prefault_stack_bytes = 256 * 1024);
/// Fixes glibc's mmap threshold at `mmap_threshold_kb` (memory.malloc_mmap_threshold_kb; 0 leaves
/// glibc's default). Call before the buffers are allocated. A failure is a warning. Under ASan or
/// TSan, whose allocator replaces glibc's, it does nothing.
Status configure_allocator(std::uint32_t mmap_threshold_kb);

}  // namespace sylva::rt
