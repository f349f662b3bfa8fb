// LiveServer: the HTTP side of the live view (cpp-httplib 0.11 from Debian; the one file that
// includes it is live_server.cpp).
//
// The server never sees the pipeline: the mission thread builds each snapshot's documents (the
// JSON bodies and nothing else, rt/pipeline/live_view.hpp) and publish()es them as one immutable
// LiveDocuments behind a shared_ptr. publish() swaps the pointer under a mutex and wakes the
// server-sent-event streams; request threads copy the pointer under the same mutex and then read
// the documents without any lock. The last `kept_versions` snapshots stay available so a client
// can ask for exactly the version it was told about (`?version=N`).
//
// Routes: GET /                 the page (given at start, served as is)
//         GET /events           text/event-stream: a `snapshot` event (id = version, data =
//                       {"version", "published_unix_ms"}) per published version; a slow
//                       client gets the latest only; `retry: 1000` for reconnects; at most 12
//                       streams at once (503 beyond), so the documents always have workers
//         GET /api/status|trees|trajectory|terrain[?version=N]  the JSON documents
//             (latest, or version N while it is among the kept ones; 404 once it is not, 503
//             before the first publish; header X-Sylva-Version names the version served)
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/base/result.hpp"

namespace sylva::http {

/// One snapshot's documents, immutable once published.
struct LiveDocuments {
  std::uint64_t version = 0;
  std::int64_t published_unix_ms = 0;  ///< when it was built (sent with its event)
  std::string status_json;
  std::string trees_json;
  std::string trajectory_json;
  std::string terrain_json;
};

struct LiveServerOptions {
  std::string bind_address = "127.0.0.1";
  int port = 8080;  ///< 0 = any free port (port() tells which)
  std::size_t kept_versions = 64;
  std::string page_html;
};

struct LiveServerCounters {
  std::uint64_t requests = 0;
  std::uint64_t not_found = 0;  ///< unknown path or a version no longer kept
  std::uint64_t events_sent = 0;
  std::uint64_t published = 0;
};

/// The page served at `/` (live_page.cpp): one self-contained HTML file, inline script and SVG, no
/// external resources. It reads /api/status, then the other documents of the same ?version=, and
/// again on each `snapshot` event; each tree is an SVG element with data-tree-id and data-state,
/// and <body data-version> is the version drawn.
const char* live_page_html();

class LiveServer {
 public:
  LiveServer();
  ~LiveServer();
  LiveServer(const LiveServer&) = delete;
  LiveServer& operator=(const LiveServer&) = delete;

  /// Binds and starts serving on its own thread. A bind failure is a kConfig error naming
  /// live_view.bind_address and live_view.port.
  Status start(const LiveServerOptions& options);
  /// Makes `documents` the latest version (versions must increase); any thread.
  void publish(std::shared_ptr<const LiveDocuments> documents);
  /// Ends the event streams and the server thread (also done by the destructor).
  void stop();

  [[nodiscard]] int port() const noexcept;
  [[nodiscard]] LiveServerCounters counters() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sylva::http
