// Thread and process real-time set-up (see thread_setup.hpp).
#include "rt/thread_setup.hpp"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <limits>

namespace sylva::rt {

void name_this_thread(const std::string& name) {
  pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
}

Status apply_thread_config(const ThreadConfig& config, const std::string& thread_name) {
  name_this_thread(thread_name);
  std::string problems;
  if (config.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<std::size_t>(config.cpu), &set);
    if (const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set); rc != 0) {
      problems += "cannot pin thread '" + thread_name + "' to CPU " + std::to_string(config.cpu) +
                  ": " + std::strerror(rc) + ". ";
    }
  }
  if (config.priority > 0) {
    sched_param param{};
    param.sched_priority = config.priority;
    if (const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param); rc != 0) {
      problems += "cannot give thread '" + thread_name + "' SCHED_FIFO priority " +
                  std::to_string(config.priority) + ": " + std::strerror(rc) +
                  " (needs CAP_SYS_NICE or LimitRTPRIO); running with normal scheduling.";
    }
  }
  if (!problems.empty()) return fail(ErrorCode::kUnsupported, problems);
  return {};
}

Status lock_process_memory(std::size_t prefault_stack_bytes) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    return fail(ErrorCode::kUnsupported,
                std::string("mlockall failed: ") + std::strerror(errno) +
                    " (needs CAP_IPC_LOCK or LimitMEMLOCK=infinity); memory may page");
  }
  // Touch the stack so its pages are resident before the steady state.
  volatile unsigned char* probe =
      static_cast<unsigned char*>(__builtin_alloca(prefault_stack_bytes));
  for (std::size_t i = 0; i < prefault_stack_bytes; i += 4096) probe[i] = 0;
  return {};
}

Status configure_allocator(std::uint32_t mmap_threshold_kb) {
  if (mmap_threshold_kb == 0) return {};
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // The sanitizer's allocator replaces glibc's (its mallopt is a stub that refuses everything):
  // nothing to configure.
  return {};
#else
  // An explicit threshold also stops glibc from raising it (and the trim threshold with it) each
  // time a mapped block is freed: without this, the Embree builds' and the pose-graph updates'
  // transient blocks (hundreds of kB to MBs) land in the heap once the threshold has risen, and
  // their pages stay resident after free (`hectare`: 160 MB of a 176 MB heap free at the end).
  const auto bytes = static_cast<int>(std::min<std::uint64_t>(
      std::uint64_t{mmap_threshold_kb} * 1024, std::numeric_limits<int>::max()));
  if (mallopt(M_MMAP_THRESHOLD, bytes) == 0) {
    return fail(ErrorCode::kUnsupported,
                "mallopt(M_MMAP_THRESHOLD, " + std::to_string(bytes) +
                    ") was refused (memory.malloc_mmap_threshold_kb); keeping the allocator's "
                    "default");
  }
  return {};
#endif
}

}  // namespace sylva::rt
