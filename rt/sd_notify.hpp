// systemd's notification protocol (sd_notify(3)) without libsystemd: one datagram of
// "KEY=VALUE\n" lines to the AF_UNIX socket named by $NOTIFY_SOCKET (a path, or '@' for the
// abstract namespace). The protocol is a documented, stable one-datagram format; writing it
// ourselves keeps libsystemd (and its dependencies) out of a daemon that only needs READY=1,
// WATCHDOG=1, STOPPING=1 and STATUS=. Without $NOTIFY_SOCKET (not under systemd) every call is a
// successful no-op.
#pragma once

#include <cstdint>
#include <string_view>

#include "core/base/result.hpp"

namespace sylva::rt {

class SystemdNotifier {
 public:
  /// Reads $NOTIFY_SOCKET and $WATCHDOG_USEC once.
  SystemdNotifier();
  ~SystemdNotifier();
  SystemdNotifier(const SystemdNotifier&) = delete;
  SystemdNotifier& operator=(const SystemdNotifier&) = delete;

  /// Whether systemd asked for notifications.
  [[nodiscard]] bool enabled() const noexcept { return socket_fd_ >= 0; }
  /// The watchdog interval systemd expects (WATCHDOG_USEC), 0 when there is none.
  [[nodiscard]] std::uint64_t watchdog_usec() const noexcept { return watchdog_usec_; }

  /// Sends `state` (e.g. "READY=1\nSTATUS=running"). No allocation.
  Status notify(std::string_view state) noexcept;

 private:
  int socket_fd_ = -1;
  std::uint64_t watchdog_usec_ = 0;
  char address_[108] = {};
  std::uint32_t address_length_ = 0;
};

}  // namespace sylva::rt
