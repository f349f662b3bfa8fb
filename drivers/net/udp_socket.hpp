// UDP (and Unix datagram) sockets for the sensor and pose drivers: a receiver that binds, sizes its
// kernel buffer, receives in batches (recvmmsg) with kernel receive timestamps (SO_TIMESTAMPNS,
// falling back to a user-space CLOCK_REALTIME read when the kernel gives none) and the kernel's own
// drop counter (SO_RXQ_OVFL); and a plain sender for tests, replay and the reference pose sender.
//
// All buffers are allocated by open(); receive() and send() do not allocate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/base/result.hpp"
#include "core/base/types.hpp"

namespace sylva::net {

struct UdpReceiverOptions {
  std::string bind_address = "0.0.0.0";  ///< IPv4 address; "0.0.0.0" = every interface
  std::uint16_t port = 0;                ///< 0 = an ephemeral port (tests), see UdpReceiver::port()
  std::int32_t receive_buffer_bytes = 8 * 1024 * 1024;  ///< SO_RCVBUF request
  std::uint32_t batch_datagrams = 64;                   ///< datagrams per recvmmsg call
  std::uint32_t max_datagram_bytes = 2048;              ///< larger datagrams arrive truncated
  bool kernel_timestamps = true;                        ///< ask for SO_TIMESTAMPNS
};

/// One received datagram. `bytes` points into the receiver and is valid until the next receive().
struct Datagram {
  std::span<const std::byte> bytes;
  std::size_t wire_bytes = 0;     ///< its length on the wire: > bytes.size() when truncated
  bool truncated = false;         ///< did not fit max_datagram_bytes (MSG_TRUNC)
  StampNs receive_stamp_ns = 0;   ///< CLOCK_REALTIME, ns since the Unix epoch
  bool kernel_stamp = false;      ///< receive_stamp_ns came from the kernel (else user space)
  std::uint32_t source_ipv4 = 0;  ///< host byte order
  std::uint16_t source_port = 0;
};

class UdpReceiver {
 public:
  /// Creates, configures and binds the socket; fails with kIo naming the call and the address.
  static Result<UdpReceiver> open(const UdpReceiverOptions& options);
  /// The same for a Unix datagram socket bound at `path` (a stale socket file there is removed;
  /// bind_address and port are ignored). Datagrams carry no source address.
  static Result<UdpReceiver> open_unix(const std::string& path, const UdpReceiverOptions& options);

  UdpReceiver(UdpReceiver&& other) noexcept;
  UdpReceiver& operator=(UdpReceiver&& other) noexcept;
  UdpReceiver(const UdpReceiver&) = delete;
  UdpReceiver& operator=(const UdpReceiver&) = delete;
  ~UdpReceiver();

  /// Waits up to `timeout_ms` (0 = do not wait, -1 = forever) for datagrams and returns those
  /// that are queued, at most batch_datagrams. Empty on timeout or EINTR. No allocation.
  Result<std::span<const Datagram>> receive(int timeout_ms);

  /// The bound port (the ephemeral one when options.port was 0).
  [[nodiscard]] std::uint16_t port() const { return port_; }
  /// SO_RCVBUF as the kernel granted it (Linux reports twice the usable size, and caps the
  /// request at net.core.rmem_max unless SO_RCVBUFFORCE is permitted).
  [[nodiscard]] std::int32_t granted_receive_buffer_bytes() const { return granted_rcvbuf_; }
  /// Whether the kernel accepted SO_TIMESTAMPNS (datagrams may still lack a stamp).
  [[nodiscard]] bool kernel_timestamps() const { return kernel_timestamps_; }
  /// Datagrams the kernel dropped because the socket buffer was full, cumulative: from
  /// SO_RXQ_OVFL on each datagram, and from SO_MEMINFO when a receive finds nothing (drops at
  /// the end of a burst are followed by no datagram that could report them).
  [[nodiscard]] std::uint64_t kernel_drops() const { return kernel_drops_; }
  [[nodiscard]] int fd() const { return fd_; }

 private:
  UdpReceiver() = default;
  void close_fd();
  Status configure(const std::string& where, const UdpReceiverOptions& options);
  void refresh_kernel_drops();
  void allocate(const UdpReceiverOptions& options);

  int fd_ = -1;
  std::uint16_t port_ = 0;
  std::int32_t granted_rcvbuf_ = 0;
  bool kernel_timestamps_ = false;
  bool rxq_ovfl_ = false;
  std::uint32_t kernel_drops_raw_ = 0;
  bool have_drops_raw_ = false;
  std::uint64_t kernel_drops_ = 0;
  std::uint32_t max_bytes_ = 0;
  std::vector<std::byte> storage_;
  std::vector<std::byte> control_;
  std::vector<std::byte> headers_;  ///< mmsghdr[batch], iovec[batch], sockaddr_in[batch]
  std::vector<Datagram> datagrams_;
  std::uint32_t batch_ = 0;
  std::string unix_path_;  ///< unlinked on destruction
};

/// A connected UDP socket that sends datagrams to one destination.
class UdpSender {
 public:
  /// `host` is a dotted IPv4 address or a name resolvable without allocation concerns (start-up).
  static Result<UdpSender> open(const std::string& host, std::uint16_t port);
  /// A sender to the Unix datagram socket at `path`.
  static Result<UdpSender> open_unix(const std::string& path);

  UdpSender(UdpSender&& other) noexcept;
  UdpSender& operator=(UdpSender&& other) noexcept;
  UdpSender(const UdpSender&) = delete;
  UdpSender& operator=(const UdpSender&) = delete;
  ~UdpSender();

  /// Sends one datagram; ECONNREFUSED (no receiver yet, reported by a previous datagram's ICMP)
  /// is counted in refused() and not an error, since UDP receivers come and go.
  Status send(std::span<const std::byte> bytes);
  [[nodiscard]] std::uint64_t refused() const { return refused_; }

 private:
  UdpSender() = default;
  int fd_ = -1;
  std::uint64_t refused_ = 0;
  std::string destination_;
};

/// "a.b.c.d:port" -> address and port; kInvalidArgument naming `what` otherwise.
Result<std::pair<std::string, std::uint16_t>> parse_host_port(const std::string& text,
                                                              const std::string& what);

/// CLOCK_REALTIME now, ns.
StampNs realtime_now_ns();

}  // namespace sylva::net
