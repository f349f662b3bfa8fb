// The live view's HTTP server (drivers/http/live_server.hpp), over real sockets on 127.0.0.1:
// the page, the documents of the latest or a kept version, 404/400/503, server-sent events for
// each publish (within a second), at most 12 event streams, a bind failure naming the
// configuration keys, and stop() with a client still subscribed.
#include <gtest/gtest.h>
#include <httplib.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "drivers/http/live_server.hpp"

namespace sylva::http {
namespace {

std::shared_ptr<const LiveDocuments> documents(std::uint64_t version) {
  auto d = std::make_shared<LiveDocuments>();
  d->version = version;
  d->published_unix_ms = 1000 + static_cast<std::int64_t>(version);
  const std::string v = std::to_string(version);
  d->status_json = "{\"version\": " + v + ", \"doc\": \"status\"}";
  d->trees_json = "{\"version\": " + v + ", \"doc\": \"trees\"}";
  d->trajectory_json = "{\"version\": " + v + ", \"doc\": \"trajectory\"}";
  d->terrain_json = "{\"version\": " + v + ", \"doc\": \"terrain\"}";
  return d;
}

LiveServerOptions loopback(std::size_t kept = 2) {
  LiveServerOptions o;
  o.bind_address = "127.0.0.1";
  o.port = 0;
  o.kept_versions = kept;
  o.page_html = live_page_html();
  return o;
}

TEST(LiveServer, ServesThePageAndTheKeptVersions) {
  LiveServer server;
  ASSERT_TRUE(server.start(loopback(2)));
  ASSERT_GT(server.port(), 0);
  httplib::Client client("127.0.0.1", server.port());
  auto r = client.Get("/api/status");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503);  // nothing published yet
  server.publish(documents(1));
  server.publish(documents(2));
  server.publish(documents(2));  // not newer: ignored
  r = client.Get("/api/trees");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, "{\"version\": 2, \"doc\": \"trees\"}");
  EXPECT_EQ(r->get_header_value("X-Sylva-Version"), "2");
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
  for (const char* doc : {"status", "trajectory", "terrain"}) {
    r = client.Get((std::string("/api/") + doc + "?version=1").c_str());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->body, "{\"version\": 1, \"doc\": \"" + std::string(doc) + "\"}");
  }
  server.publish(documents(3));  // keeps 2: version 1 goes
  r = client.Get("/api/trees?version=1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  r = client.Get("/api/trees?version=2");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  r = client.Get("/api/trees?version=x1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  r = client.Get("/no/such/page");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  r = client.Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_NE(r->body.find("data-tree-id"), std::string::npos);
  EXPECT_NE(r->body.find("new EventSource(\"/events\")"), std::string::npos);
  // Self-contained: no external scripts, styles or images.
  EXPECT_EQ(r->body.find("src=\"http"), std::string::npos);
  EXPECT_EQ(r->body.find("href=\"http"), std::string::npos);
  const LiveServerCounters c = server.counters();
  EXPECT_EQ(c.published, 3u);
  EXPECT_GE(c.not_found, 2u);
  server.stop();
  EXPECT_FALSE(client.Get("/api/status"));  // gone
}

TEST(LiveServer, SendsAnEventPerPublishWithinASecond) {
  LiveServer server;
  ASSERT_TRUE(server.start(loopback()));
  server.publish(documents(1));
  std::string received;
  std::atomic<bool> got_three{false};
  std::chrono::steady_clock::time_point published_at, received_at;
  std::thread reader([&] {
    httplib::Client client("127.0.0.1", server.port());
    client.set_read_timeout(5, 0);
    client.Get("/events", [&](const char* data, std::size_t n) {
      received.append(data, n);
      if (received.find("id: 3\n") != std::string::npos) {
        received_at = std::chrono::steady_clock::now();
        got_three = true;
        return false;
      }
      return true;
    });
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  server.publish(documents(2));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  published_at = std::chrono::steady_clock::now();
  server.publish(documents(3));
  reader.join();
  ASSERT_TRUE(got_three) << received;
  EXPECT_LT(std::chrono::duration<double>(received_at - published_at).count(), 1.0);
  EXPECT_NE(received.find("retry: 1000\n"), std::string::npos);
  EXPECT_NE(received.find("event: snapshot\nid: 1\ndata: {\"version\": 1, \"published_unix_ms\": "
                          "1001}\n\n"),
            std::string::npos)
      << received;
  EXPECT_NE(received.find("id: 2\n"), std::string::npos);
  EXPECT_GE(server.counters().events_sent, 3u);
}

TEST(LiveServer, StopEndsASubscribedStream) {
  LiveServer server;
  ASSERT_TRUE(server.start(loopback()));
  server.publish(documents(1));
  std::atomic<bool> ended{false};
  std::thread reader([&] {
    httplib::Client client("127.0.0.1", server.port());
    client.set_read_timeout(30, 0);
    client.Get("/events", [&](const char*, std::size_t) { return true; });
    ended = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  server.stop();
  reader.join();
  EXPECT_TRUE(ended);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
}

TEST(LiveServer, EventStreamsAreCappedSoTheDocumentsStayServed) {
  LiveServer server;
  ASSERT_TRUE(server.start(loopback()));
  server.publish(documents(1));
  std::atomic<int> subscribed{0};
  std::vector<std::thread> readers;
  for (int i = 0; i < 12; ++i) {
    readers.emplace_back([&] {
      httplib::Client client("127.0.0.1", server.port());
      client.set_read_timeout(30, 0);
      bool counted = false;
      client.Get("/events", [&](const char*, std::size_t) {
        if (!counted) ++subscribed;
        counted = true;
        return true;
      });
    });
  }
  for (int i = 0; i < 100 && subscribed < 12; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(subscribed, 12);
  httplib::Client client("127.0.0.1", server.port());
  auto r = client.Get("/events");  // the 13th: refused at once, not queued
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503);
  r = client.Get("/api/trees");  // the documents are still served
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  server.stop();
  for (std::thread& t : readers) t.join();
}

TEST(LiveServer, ABindFailureNamesTheKeysAndTheAddress) {
  LiveServer first;
  ASSERT_TRUE(first.start(loopback()));
  LiveServer second;
  LiveServerOptions same = loopback();
  same.port = first.port();
  const Status taken = second.start(same);
  ASSERT_FALSE(taken);
  EXPECT_EQ(taken.error().code, ErrorCode::kConfig);
  const std::string where = "127.0.0.1:" + std::to_string(first.port());
  EXPECT_NE(taken.error().message.find(where), std::string::npos) << taken.error().message;
  EXPECT_NE(taken.error().message.find("live_view.bind_address"), std::string::npos);
  EXPECT_NE(taken.error().message.find("live_view.port"), std::string::npos);
  LiveServer foreign;
  LiveServerOptions elsewhere = loopback();
  elsewhere.bind_address = "192.0.2.1";  // TEST-NET-1: never an address of this machine
  const Status not_local = foreign.start(elsewhere);
  ASSERT_FALSE(not_local);
  EXPECT_NE(not_local.error().message.find("192.0.2.1"), std::string::npos);
  LiveServerOptions empty = loopback();
  empty.bind_address = "";
  const Status no_address = LiveServer().start(empty);
  ASSERT_FALSE(no_address);
  EXPECT_NE(no_address.error().message.find("live_view.bind_address"), std::string::npos);
}

}  // namespace
}  // namespace sylva::http
