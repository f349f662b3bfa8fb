// LiveServer (see live_server.hpp): the one file that includes cpp-httplib.
#include "drivers/http/live_server.hpp"

#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

namespace sylva::http {
namespace {

constexpr auto kEventKeepAlive = std::chrono::seconds(10);  // a comment line on a quiet stream
constexpr int kReconnectMs = 1000;                          // the `retry:` the streams announce
constexpr std::size_t kWorkerThreads = 16;  // each open event stream holds one worker
constexpr int kMaxEventStreams = 12;        // the other workers stay free for the documents

std::string event_text(const LiveDocuments& d) {
  return "event: snapshot\nid: " + std::to_string(d.version) +
         "\ndata: {\"version\": " + std::to_string(d.version) +
         ", \"published_unix_ms\": " + std::to_string(d.published_unix_ms) + "}\n\n";
}

}  // namespace

struct LiveServer::Impl {
  httplib::Server server;
  std::thread thread;
  std::atomic<bool> listen_returned{false};
  int port = 0;
  std::size_t kept_versions = 64;
  std::string page_html;

  mutable std::mutex mutex;  // guards `history` and `stopping` (never held while doing I/O)
  std::condition_variable changed;
  std::deque<std::shared_ptr<const LiveDocuments>> history;  // oldest first
  bool stopping = false;

  std::atomic<std::uint64_t> requests{0}, not_found{0}, events_sent{0}, published{0};
  std::atomic<int> open_streams{0};

  std::shared_ptr<const LiveDocuments> latest() const {
    std::lock_guard lock(mutex);
    return history.empty() ? nullptr : history.back();
  }
  std::shared_ptr<const LiveDocuments> find(std::uint64_t version) const {
    std::lock_guard lock(mutex);
    for (const auto& d : history) {
      if (d->version == version) return d;
    }
    return nullptr;
  }
  void serve_document(const httplib::Request& req, httplib::Response& res,
                      std::string LiveDocuments::*member);
  void serve_events(httplib::Response& res);
};

void LiveServer::Impl::serve_document(const httplib::Request& req, httplib::Response& res,
                                      std::string LiveDocuments::*member) {
  ++requests;
  std::shared_ptr<const LiveDocuments> d;
  if (req.has_param("version")) {
    const std::string text = req.get_param_value("version");
    std::uint64_t version = 0;
    bool ok = !text.empty() && text.size() <= 19;
    for (const char c : text) ok = ok && c >= '0' && c <= '9';
    if (ok) {
      for (const char c : text) version = version * 10 + static_cast<std::uint64_t>(c - '0');
      d = find(version);
    }
    if (d == nullptr) {
      ++not_found;
      res.status = ok ? 404 : 400;
      // (The text is echoed only when it is all digits: nothing to escape.)
      res.set_content(ok ? "{\"error\": \"version " + text + " is not kept (any more, or yet)\"}\n"
                         : std::string("{\"error\": \"?version= takes a number\"}\n"),
                      "application/json");
      return;
    }
  } else {
    d = latest();
  }
  if (d == nullptr) {
    res.status = 503;
    res.set_content("{\"error\": \"nothing published yet\"}\n", "application/json");
    return;
  }
  res.set_header("Cache-Control", "no-store");
  res.set_header("X-Sylva-Version", std::to_string(d->version));
  res.set_content((*d).*member, "application/json");
}

void LiveServer::Impl::serve_events(httplib::Response& res) {
  ++requests;
  if (open_streams.fetch_add(1) >= kMaxEventStreams) {
    --open_streams;
    res.status = 503;
    res.set_header("Retry-After", "5");
    res.set_content("{\"error\": \"too many open event streams\"}\n", "application/json");
    return;
  }
  res.set_header("Cache-Control", "no-store");
  res.set_header("X-Accel-Buffering", "no");
  auto last_sent = std::make_shared<std::uint64_t>(0);
  auto first = std::make_shared<bool>(true);
  res.set_chunked_content_provider(
      "text/event-stream",
      [this, last_sent, first](std::size_t, httplib::DataSink& sink) {
        std::string text;
        if (*first) {
          *first = false;
          text = "retry: " + std::to_string(kReconnectMs) + "\n\n";
        }
        std::shared_ptr<const LiveDocuments> d;
        {
          std::unique_lock lock(mutex);
          const auto fresh = [&] {
            return stopping || (!history.empty() && history.back()->version > *last_sent);
          };
          if (text.empty()) changed.wait_for(lock, kEventKeepAlive, fresh);
          if (stopping) return false;
          if (!history.empty() && history.back()->version > *last_sent) d = history.back();
        }
        if (d != nullptr) {
          // Only the latest version: a slow client skips versions rather than queueing them.
          text += event_text(*d);
          *last_sent = d->version;
          ++events_sent;
        } else if (text.empty()) {
          text = ": keep-alive\n\n";
        }
        return sink.write(text.data(), text.size());
      },
      [this](bool) { --open_streams; });
}

LiveServer::LiveServer() : impl_(std::make_unique<Impl>()) {}

LiveServer::~LiveServer() { stop(); }

Status LiveServer::start(const LiveServerOptions& options) {
  Impl& m = *impl_;
  if (m.thread.joinable()) return fail(ErrorCode::kInvalidArgument, "live view: already started");
  m.kept_versions = std::max<std::size_t>(options.kept_versions, 1);
  m.page_html = options.page_html;
  m.server.new_task_queue = [] { return new httplib::ThreadPool(kWorkerThreads); };
  // httplib's default also sets SO_REUSEPORT, which lets a second daemon bind the same port and
  // silently share its clients: only SO_REUSEADDR (a restart need not wait for TIME_WAIT).
  m.server.set_socket_options([](socket_t sock) {
    int yes = 1;
    (void)setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  m.server.set_keep_alive_timeout(5);
  m.server.set_read_timeout(5);
  m.server.set_write_timeout(5);
  m.server.Get("/", [&m](const httplib::Request&, httplib::Response& res) {
    ++m.requests;
    res.set_header("Cache-Control", "no-store");
    res.set_content(m.page_html, "text/html; charset=utf-8");
  });
  m.server.Get("/events",
               [&m](const httplib::Request&, httplib::Response& res) { m.serve_events(res); });
  const std::pair<const char*, std::string LiveDocuments::*> documents[] = {
      {"/api/status", &LiveDocuments::status_json},
      {"/api/trees", &LiveDocuments::trees_json},
      {"/api/trajectory", &LiveDocuments::trajectory_json},
      {"/api/terrain", &LiveDocuments::terrain_json},
  };
  for (const auto& [path, member] : documents) {
    m.server.Get(path, [&m, member = member](const httplib::Request& req, httplib::Response& res) {
      m.serve_document(req, res, member);
    });
  }
  m.server.set_error_handler([&m](const httplib::Request&, httplib::Response& res) {
    if (res.status == 404) {
      ++m.not_found;
      res.set_content(
          "{\"error\": \"no such path; try /, /events or /api/{status,trees,"
          "trajectory,terrain}\"}\n",
          "application/json");
    }
  });
  const std::string where = options.bind_address + ":" + std::to_string(options.port);
  if (options.bind_address.empty()) {
    return fail(ErrorCode::kConfig,
                "live_view.bind_address is empty: an IP address such as 127.0.0.1 or 0.0.0.0");
  }
  if (options.port < 0 || options.port > 65535) {
    return fail(ErrorCode::kConfig,
                "live_view.port = " + std::to_string(options.port) + ": not a TCP port (0..65535)");
  }
  if (options.port == 0) {
    m.port = m.server.bind_to_any_port(options.bind_address);
  } else {
    m.port = m.server.bind_to_port(options.bind_address, options.port) ? options.port : -1;
  }
  if (m.port <= 0) {
    m.port = 0;
    return fail(ErrorCode::kConfig,
                "live view: cannot listen on " + where + " (live_view.bind_address = \"" +
                    options.bind_address + "\", live_view.port = " + std::to_string(options.port) +
                    "): the address is not local, or the port is taken or needs privileges");
  }
  {
    std::lock_guard lock(m.mutex);
    m.stopping = false;
  }
  m.listen_returned = false;
  m.thread = std::thread([&m] {
    m.server.listen_after_bind();
    m.listen_returned = true;
  });
  return {};
}

void LiveServer::publish(std::shared_ptr<const LiveDocuments> documents) {
  if (documents == nullptr) return;
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mutex);
    if (!m.history.empty() && documents->version <= m.history.back()->version) return;
    m.history.push_back(std::move(documents));
    while (m.history.size() > m.kept_versions) m.history.pop_front();
  }
  ++m.published;
  m.changed.notify_all();
}

void LiveServer::stop() {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mutex);
    m.stopping = true;
  }
  m.changed.notify_all();
  if (m.thread.joinable()) {
    // httplib's stop() does nothing before the accept loop runs: wait for it (or its end).
    while (!m.server.is_running() && !m.listen_returned) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    m.server.stop();
    m.thread.join();
  }
}

int LiveServer::port() const noexcept { return impl_->port; }

LiveServerCounters LiveServer::counters() const {
  const Impl& m = *impl_;
  return {m.requests.load(), m.not_found.load(), m.events_sent.load(), m.published.load()};
}

}  // namespace sylva::http
