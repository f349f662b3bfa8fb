// LiveViewService: the live view of `sylva run` (issue 8), the glue between the Runtime and the
// HTTP server. start() binds the server (drivers/http/live_server.hpp) and sets the Runtime's
// payload hook: after every payload, on the mission thread, the documents are built from the
// Mission's state (rt/pipeline/live_view.hpp) and published: one pointer swap, no waiting on
// clients. The destructor keeps serving live_view.linger_s more seconds, then stops the server.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "drivers/http/live_server.hpp"
#include "rt/pipeline/live_view.hpp"
#include "rt/pipeline/runtime.hpp"

namespace sylva {

class LiveViewService {
 public:
  LiveViewService() = default;
  ~LiveViewService();
  LiveViewService(const LiveViewService&) = delete;
  LiveViewService& operator=(const LiveViewService&) = delete;

  /// Binds live_view.bind_address:port (kConfig naming both on failure), publishes the initial
  /// (empty) snapshot and hooks into `runtime`, which must be configured and not yet started.
  /// `output_directory` is where the free disk space is watched.
  Status start(const SylvaConfig& config, Runtime& runtime, const std::string& output_directory);
  /// The bound port (live_view.port = 0 picks one).
  [[nodiscard]] int port() const { return server_.port(); }
  [[nodiscard]] std::string url() const;
  /// Snapshots published so far.
  [[nodiscard]] std::uint64_t published() const { return version_.load(std::memory_order_relaxed); }

 private:
  void publish(Mission& mission, const PayloadReport& report);

  SylvaConfig config_{};
  std::string output_directory_;
  std::string bind_address_;
  http::LiveServer server_;
  bool started_ = false;
  std::atomic<std::uint64_t> version_{0};
  LiveStatus last_{};  // the latest payload's status (mission thread only)
};

}  // namespace sylva
