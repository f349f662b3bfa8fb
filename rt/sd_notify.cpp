// sd_notify protocol writer (see sd_notify.hpp).
#include "rt/sd_notify.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <string>

namespace sylva::rt {

SystemdNotifier::SystemdNotifier() {
  const char* path = std::getenv("NOTIFY_SOCKET");
  if (const char* usec = std::getenv("WATCHDOG_USEC"); usec != nullptr) {
    watchdog_usec_ = std::strtoull(usec, nullptr, 10);
  }
  if (path == nullptr || path[0] == '\0') return;
  const std::size_t length = std::strlen(path);
  if ((path[0] != '/' && path[0] != '@') || length >= sizeof(sockaddr_un::sun_path)) return;
  std::memcpy(address_, path, length);
  if (address_[0] == '@') address_[0] = '\0';  // abstract namespace
  address_length_ = static_cast<std::uint32_t>(length);
  socket_fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
}

SystemdNotifier::~SystemdNotifier() {
  if (socket_fd_ >= 0) ::close(socket_fd_);
}

Status SystemdNotifier::notify(std::string_view state) noexcept {
  if (socket_fd_ < 0) return {};
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::memcpy(address.sun_path, address_, address_length_);
  const auto size = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + address_length_);
  const ssize_t sent = ::sendto(socket_fd_, state.data(), state.size(), MSG_NOSIGNAL,
                                reinterpret_cast<const sockaddr*>(&address), size);
  if (sent < 0) {
    return fail(ErrorCode::kIo,
                std::string("sd_notify: sendto $NOTIFY_SOCKET failed: ") + std::strerror(errno));
  }
  return {};
}

}  // namespace sylva::rt
