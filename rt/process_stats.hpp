// Process-wide resource figures for the benchmark harness: peak and current RSS from
// /proc/self/status (VmHWM, VmRSS) and CPU time from getrusage.
#pragma once

#include <cstdint>

namespace sylva::rt {

struct ProcessStats {
  double peak_rss_mb = 0.0;  ///< VmHWM; 0 when /proc is unavailable
  double rss_mb = 0.0;       ///< VmRSS
  double user_cpu_s = 0.0;
  double system_cpu_s = 0.0;
};

/// Reads the figures now (opens /proc/self/status: not for a hot path).
ProcessStats read_process_stats() noexcept;

}  // namespace sylva::rt
