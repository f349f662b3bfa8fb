// Process figures (see process_stats.hpp).
#include "rt/process_stats.hpp"

#include <sys/resource.h>

#include <cstdio>
#include <cstring>

namespace sylva::rt {

ProcessStats read_process_stats() noexcept {
  ProcessStats stats;
  if (std::FILE* f = std::fopen("/proc/self/status", "r"); f != nullptr) {
    char line[256];
    while (std::fgets(line, sizeof(line), f) != nullptr) {
      unsigned long long kb = 0;
      if (std::sscanf(line, "VmHWM: %llu kB", &kb) == 1)
        stats.peak_rss_mb = static_cast<double>(kb) / 1024.0;
      if (std::sscanf(line, "VmRSS: %llu kB", &kb) == 1)
        stats.rss_mb = static_cast<double>(kb) / 1024.0;
    }
    std::fclose(f);
  }
  rusage usage{};
  if (getrusage(RUSAGE_SELF, &usage) == 0) {
    stats.user_cpu_s = static_cast<double>(usage.ru_utime.tv_sec) +
                       static_cast<double>(usage.ru_utime.tv_usec) * 1e-6;
    stats.system_cpu_s = static_cast<double>(usage.ru_stime.tv_sec) +
                         static_cast<double>(usage.ru_stime.tv_usec) * 1e-6;
  }
  return stats;
}

}  // namespace sylva::rt
