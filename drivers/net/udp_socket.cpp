// UDP receiver (recvmmsg, SO_TIMESTAMPNS, SO_RXQ_OVFL) and sender.
#include "drivers/net/udp_socket.hpp"

#include <arpa/inet.h>
#include <linux/sock_diag.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <utility>

namespace sylva::net {
namespace {

std::string errno_text(int err) { return std::string(std::strerror(err)); }

// Control space per datagram: one timespec (SO_TIMESTAMPNS) and one u32 (SO_RXQ_OVFL).
constexpr std::size_t kControlBytes =
    CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t));

Result<in_addr> resolve_ipv4(const std::string& host, const std::string& what) {
  in_addr addr{};
  if (inet_pton(AF_INET, host.c_str(), &addr) == 1) return addr;
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &found);
  if (rc != 0 || found == nullptr) {
    return fail(ErrorCode::kInvalidArgument,
                what + ": cannot resolve '" + host + "': " + gai_strerror(rc));
  }
  sockaddr_in resolved{};
  std::memcpy(&resolved, found->ai_addr, sizeof(resolved));
  freeaddrinfo(found);
  return resolved.sin_addr;
}

}  // namespace

StampNs realtime_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<StampNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

Result<std::pair<std::string, std::uint16_t>> parse_host_port(const std::string& text,
                                                              const std::string& what) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) {
    return fail(ErrorCode::kInvalidArgument, what + ": expected HOST:PORT, found '" + text + "'");
  }
  long port = 0;
  for (std::size_t i = colon + 1; i < text.size(); ++i) {
    const char c = text[i];
    if (c < '0' || c > '9' || port > 65535) {
      return fail(
          ErrorCode::kInvalidArgument,
          what + ": expected a port number in [1, 65535], found '" + text.substr(colon + 1) + "'");
    }
    port = port * 10 + (c - '0');
  }
  if (port < 1 || port > 65535) {
    return fail(
        ErrorCode::kInvalidArgument,
        what + ": expected a port number in [1, 65535], found '" + text.substr(colon + 1) + "'");
  }
  return std::pair<std::string, std::uint16_t>{text.substr(0, colon),
                                               static_cast<std::uint16_t>(port)};
}

Result<UdpReceiver> UdpReceiver::open(const UdpReceiverOptions& options) {
  const std::string where = "udp " + options.bind_address + ":" + std::to_string(options.port);
  if (options.batch_datagrams == 0 || options.max_datagram_bytes == 0) {
    return fail(ErrorCode::kInvalidArgument, where + ": batch and datagram sizes must be > 0");
  }
  auto addr = resolve_ipv4(options.bind_address, where);
  if (!addr) return std::move(addr).error();

  UdpReceiver r;
  r.fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (r.fd_ < 0) return fail(ErrorCode::kIo, where + ": socket: " + errno_text(errno));
  // No SO_REUSEADDR: UDP has no TIME_WAIT to wait out, and on Linux it would let a second
  // daemon bind the same port and silently take part of the packets.
  if (Status s = r.configure(where, options); !s) return std::move(s).error();
  sockaddr_in bind_to{};
  bind_to.sin_family = AF_INET;
  bind_to.sin_port = htons(options.port);
  bind_to.sin_addr = *addr;
  if (::bind(r.fd_, reinterpret_cast<const sockaddr*>(&bind_to), sizeof(bind_to)) != 0) {
    return fail(ErrorCode::kIo, where + ": bind: " + errno_text(errno));
  }
  sockaddr_in bound{};
  socklen_t len = sizeof(bound);
  if (getsockname(r.fd_, reinterpret_cast<sockaddr*>(&bound), &len) != 0) {
    return fail(ErrorCode::kIo, where + ": getsockname: " + errno_text(errno));
  }
  r.port_ = ntohs(bound.sin_port);
  r.allocate(options);
  return r;
}

Status UdpReceiver::configure(const std::string& where, const UdpReceiverOptions& options) {
  const int one = 1;
  int want = options.receive_buffer_bytes;
  // SO_RCVBUFFORCE passes net.core.rmem_max when CAP_NET_ADMIN is held; else the capped request.
  if (setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &want, sizeof(want)) != 0) {
    if (setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &want, sizeof(want)) != 0) {
      return fail(ErrorCode::kIo,
                  where + ": SO_RCVBUF " + std::to_string(want) + ": " + errno_text(errno));
    }
  }
  int granted = 0;
  socklen_t len = sizeof(granted);
  if (getsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &granted, &len) == 0) granted_rcvbuf_ = granted;
  if (options.kernel_timestamps) {
    kernel_timestamps_ = setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof(one)) == 0;
  }
  rxq_ovfl_ = setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof(one)) == 0;
  return ok_status();
}

void UdpReceiver::allocate(const UdpReceiverOptions& options) {
  batch_ = options.batch_datagrams;
  max_bytes_ = options.max_datagram_bytes;
  storage_.resize(static_cast<std::size_t>(batch_) * max_bytes_);
  control_.resize(static_cast<std::size_t>(batch_) * kControlBytes);
  headers_.resize(static_cast<std::size_t>(batch_) *
                  (sizeof(mmsghdr) + sizeof(iovec) + sizeof(sockaddr_in)));
  datagrams_.resize(batch_);
}

Result<UdpReceiver> UdpReceiver::open_unix(const std::string& path,
                                           const UdpReceiverOptions& options) {
  const std::string where = "unix datagram socket " + path;
  if (options.batch_datagrams == 0 || options.max_datagram_bytes == 0) {
    return fail(ErrorCode::kInvalidArgument, where + ": batch and datagram sizes must be > 0");
  }
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    return fail(ErrorCode::kInvalidArgument, where + ": expected a path of 1 to " +
                                                 std::to_string(sizeof(addr.sun_path) - 1) +
                                                 " bytes");
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  UdpReceiver r;
  r.fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (r.fd_ < 0) return fail(ErrorCode::kIo, where + ": socket: " + errno_text(errno));
  if (Status s = r.configure(where, options); !s) return std::move(s).error();
  // A socket file left by a previous run would make bind fail with EADDRINUSE.
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0 && S_ISSOCK(st.st_mode)) ::unlink(path.c_str());
  if (::bind(r.fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    return fail(ErrorCode::kIo, where + ": bind: " + errno_text(errno));
  }
  r.unix_path_ = path;
  r.allocate(options);
  return r;
}

UdpReceiver::UdpReceiver(UdpReceiver&& other) noexcept { *this = std::move(other); }

UdpReceiver& UdpReceiver::operator=(UdpReceiver&& other) noexcept {
  if (this == &other) return *this;
  close_fd();
  fd_ = std::exchange(other.fd_, -1);
  port_ = other.port_;
  granted_rcvbuf_ = other.granted_rcvbuf_;
  kernel_timestamps_ = other.kernel_timestamps_;
  rxq_ovfl_ = other.rxq_ovfl_;
  kernel_drops_raw_ = other.kernel_drops_raw_;
  have_drops_raw_ = other.have_drops_raw_;
  kernel_drops_ = other.kernel_drops_;
  max_bytes_ = other.max_bytes_;
  storage_ = std::move(other.storage_);
  control_ = std::move(other.control_);
  headers_ = std::move(other.headers_);
  datagrams_ = std::move(other.datagrams_);
  batch_ = other.batch_;
  unix_path_ = std::exchange(other.unix_path_, std::string());
  return *this;
}

UdpReceiver::~UdpReceiver() { close_fd(); }

void UdpReceiver::close_fd() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!unix_path_.empty()) ::unlink(unix_path_.c_str());
  unix_path_.clear();
}

Result<std::span<const Datagram>> UdpReceiver::receive(int timeout_ms) {
  if (fd_ < 0) return fail(ErrorCode::kInternal, "udp receiver: receive on a closed socket");
  if (timeout_ms != 0) {
    pollfd p{fd_, POLLIN, 0};
    const int rc = ::poll(&p, 1, timeout_ms);
    if (rc < 0) {
      if (errno == EINTR) return std::span<const Datagram>{};
      return fail(ErrorCode::kIo,
                  "udp port " + std::to_string(port_) + ": poll: " + errno_text(errno));
    }
    if (rc == 0) {
      refresh_kernel_drops();
      return std::span<const Datagram>{};
    }
  }
  // The header area holds batch_ mmsghdr, then batch_ iovec, then batch_ sockaddr_in; all three
  // types have alignment <= 8 and vector storage is suitably aligned for any of them.
  auto* msgs = reinterpret_cast<mmsghdr*>(static_cast<void*>(headers_.data()));
  auto* iovs = reinterpret_cast<iovec*>(static_cast<void*>(msgs + batch_));
  auto* addrs = reinterpret_cast<sockaddr_in*>(static_cast<void*>(iovs + batch_));
  for (std::uint32_t i = 0; i < batch_; ++i) {
    iovs[i].iov_base = storage_.data() + static_cast<std::size_t>(i) * max_bytes_;
    iovs[i].iov_len = max_bytes_;
    msghdr& h = msgs[i].msg_hdr;
    h = msghdr{};
    h.msg_name = &addrs[i];
    h.msg_namelen = sizeof(sockaddr_in);
    h.msg_iov = &iovs[i];
    h.msg_iovlen = 1;
    h.msg_control = control_.data() + static_cast<std::size_t>(i) * kControlBytes;
    h.msg_controllen = kControlBytes;
    msgs[i].msg_len = 0;
  }
  // MSG_TRUNC: msg_len reports the datagram's real length even when it did not fit.
  const int n = ::recvmmsg(fd_, msgs, batch_, MSG_DONTWAIT | MSG_TRUNC, nullptr);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
      refresh_kernel_drops();
      return std::span<const Datagram>{};
    }
    return fail(ErrorCode::kIo,
                "udp port " + std::to_string(port_) + ": recvmmsg: " + errno_text(errno));
  }
  StampNs user_stamp = 0;
  for (int i = 0; i < n; ++i) {
    const msghdr& h = msgs[i].msg_hdr;
    Datagram& d = datagrams_[static_cast<std::size_t>(i)];
    d.wire_bytes = msgs[i].msg_len;
    d.truncated = (h.msg_flags & MSG_TRUNC) != 0 || d.wire_bytes > max_bytes_;
    const std::size_t kept = d.wire_bytes < max_bytes_ ? d.wire_bytes : max_bytes_;
    d.bytes = std::span<const std::byte>(storage_.data() + static_cast<std::size_t>(i) * max_bytes_,
                                         kept);
    d.kernel_stamp = false;
    d.source_ipv4 = ntohl(addrs[i].sin_addr.s_addr);
    d.source_port = ntohs(addrs[i].sin_port);
    for (cmsghdr* c = CMSG_FIRSTHDR(const_cast<msghdr*>(&h)); c != nullptr;
         c = CMSG_NXTHDR(const_cast<msghdr*>(&h), c)) {
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
        d.receive_stamp_ns = static_cast<StampNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
        d.kernel_stamp = true;
      } else if (c->cmsg_type == SO_RXQ_OVFL) {
        std::uint32_t drops = 0;
        std::memcpy(&drops, CMSG_DATA(c), sizeof(drops));
        // The kernel reports a cumulative u32; the difference survives its wrap.
        if (have_drops_raw_)
          kernel_drops_ += static_cast<std::uint32_t>(drops - kernel_drops_raw_);
        else
          kernel_drops_ += drops;
        kernel_drops_raw_ = drops;
        have_drops_raw_ = true;
      }
    }
    if (!d.kernel_stamp) {
      if (user_stamp == 0) user_stamp = realtime_now_ns();
      d.receive_stamp_ns = user_stamp;
    }
  }
  return std::span<const Datagram>(datagrams_.data(), static_cast<std::size_t>(n));
}

void UdpReceiver::refresh_kernel_drops() {
  // SK_MEMINFO_DROPS counts every datagram the socket dropped (buffer full, and others), the
  // same events SO_RXQ_OVFL reports per datagram; the larger of the two is the truth so far.
  std::uint32_t info[SK_MEMINFO_VARS] = {};
  socklen_t len = sizeof(info);
  if (getsockopt(fd_, SOL_SOCKET, SO_MEMINFO, info, &len) == 0 &&
      len >= sizeof(std::uint32_t) * (SK_MEMINFO_DROPS + 1)) {
    const std::uint64_t drops = info[SK_MEMINFO_DROPS];
    if (drops > kernel_drops_) kernel_drops_ = drops;
  }
}

Result<UdpSender> UdpSender::open(const std::string& host, std::uint16_t port) {
  const std::string where = "udp " + host + ":" + std::to_string(port);
  auto addr = resolve_ipv4(host, where);
  if (!addr) return std::move(addr).error();
  UdpSender s;
  s.destination_ = where;
  s.fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (s.fd_ < 0) return fail(ErrorCode::kIo, where + ": socket: " + errno_text(errno));
  const int send_buffer = 4 * 1024 * 1024;
  (void)setsockopt(s.fd_, SOL_SOCKET, SO_SNDBUF, &send_buffer, sizeof(send_buffer));
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(port);
  to.sin_addr = *addr;
  if (::connect(s.fd_, reinterpret_cast<const sockaddr*>(&to), sizeof(to)) != 0) {
    return fail(ErrorCode::kIo, where + ": connect: " + errno_text(errno));
  }
  return s;
}

Result<UdpSender> UdpSender::open_unix(const std::string& path) {
  const std::string where = "unix datagram socket " + path;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    return fail(ErrorCode::kInvalidArgument, where + ": path too long or empty");
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  UdpSender s;
  s.destination_ = where;
  s.fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (s.fd_ < 0) return fail(ErrorCode::kIo, where + ": socket: " + errno_text(errno));
  if (::connect(s.fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    return fail(ErrorCode::kIo, where + ": connect: " + errno_text(errno));
  }
  return s;
}

UdpSender::UdpSender(UdpSender&& other) noexcept { *this = std::move(other); }

UdpSender& UdpSender::operator=(UdpSender&& other) noexcept {
  if (this == &other) return *this;
  if (fd_ >= 0) ::close(fd_);
  fd_ = std::exchange(other.fd_, -1);
  refused_ = other.refused_;
  destination_ = std::move(other.destination_);
  return *this;
}

UdpSender::~UdpSender() {
  if (fd_ >= 0) ::close(fd_);
}

Status UdpSender::send(std::span<const std::byte> bytes) {
  for (;;) {
    const ssize_t sent = ::send(fd_, bytes.data(), bytes.size(), 0);
    if (sent >= 0) return ok_status();
    if (errno == EINTR) continue;
    if (errno == ECONNREFUSED) {
      ++refused_;
      return ok_status();
    }
    if (errno == EAGAIN || errno == ENOBUFS) {
      // The local queue is full: wait for room rather than drop (a sender never loses data).
      pollfd p{fd_, POLLOUT, 0};
      (void)::poll(&p, 1, 100);
      continue;
    }
    return fail(ErrorCode::kIo, destination_ + ": send: " + errno_text(errno));
  }
}

}  // namespace sylva::net
