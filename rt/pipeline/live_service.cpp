// LiveViewService (see live_service.hpp).
#include "rt/pipeline/live_service.hpp"

#include <chrono>
#include <filesystem>
#include <thread>

namespace sylva {
namespace {

constexpr std::size_t kWarningsShown = 10;  // the newest mission warnings in the status

/// Free space of the file system holding `path` (or its nearest existing parent), MB; < 0 unknown.
double free_mb(const std::string& path) {
  std::filesystem::path p = path.empty() ? std::filesystem::path(".") : std::filesystem::path(path);
  std::error_code ec;
  while (!p.empty() && !std::filesystem::exists(p, ec)) p = p.parent_path();
  if (p.empty()) p = ".";
  const std::filesystem::space_info info = std::filesystem::space(p, ec);
  if (ec) return -1.0;
  return static_cast<double>(info.available) / (1024.0 * 1024.0);
}

}  // namespace

LiveViewService::~LiveViewService() {
  if (!started_) return;
  if (config_.drivers.live_view.linger_s > 0.0) {
    std::this_thread::sleep_for(std::chrono::duration<double>(config_.drivers.live_view.linger_s));
  }
  server_.stop();
}

std::string LiveViewService::url() const {
  const std::string host = bind_address_ == "0.0.0.0" || bind_address_.empty()
                               ? std::string("127.0.0.1")
                               : bind_address_;
  return "http://" + host + ":" + std::to_string(port()) + "/";
}

Status LiveViewService::start(const SylvaConfig& config, Runtime& runtime,
                              const std::string& output_directory) {
  config_ = config;
  output_directory_ = output_directory;
  const LiveViewConfig& v = config.drivers.live_view;
  bind_address_ = v.bind_address;
  http::LiveServerOptions options;
  options.bind_address = v.bind_address;
  options.port = v.port;
  options.kept_versions = static_cast<std::size_t>(std::max(v.kept_versions, 1));
  options.page_html = http::live_page_html();
  if (auto s = server_.start(options); !s) return s;
  started_ = true;
  last_.payload_deadline_s = config.runtime.scheduler.payload_deadline_s;
  PayloadReport initial;
  initial.deadline_s = config.runtime.scheduler.payload_deadline_s;
  publish(runtime.mission(), initial);  // before the threads start: nothing else touches it
  last_.finished = false;
  runtime.set_payload_hook(
      [this](Mission& mission, const PayloadReport& report) { publish(mission, report); });
  return {};
}

void LiveViewService::publish(Mission& mission, const PayloadReport& report) {
  LiveStatus& s = last_;
  s.version = version_.load(std::memory_order_relaxed) + 1;
  s.published_unix_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count();
  s.finished = report.finished;
  s.payloads = report.payloads;
  if (report.timing != nullptr) {  // the final call keeps the last payload's timing
    s.have_payload = true;
    s.payload = *report.timing;
    s.payload_latency_s = report.latency_s;
  }
  s.payload_deadline_s = report.deadline_s;
  s.degradation_level = rt::to_string(report.level);
  s.highest_level = rt::to_string(report.highest_level);
  s.deadline_misses = report.deadline_misses;
  s.scans_dropped_ingest = report.scans_dropped_ingest;
  s.scans_dropped_by_ladder = report.scans_dropped_by_ladder;
  s.payloads_dropped = report.payloads_dropped;
  s.payloads_without_pose = mission.counters().payloads_skipped_no_pose;
  s.payload_errors = mission.counters().payload_errors;
  s.disk_path = output_directory_;
  s.disk_free_mb = free_mb(output_directory_);
  s.disk_warning_free_mb = config_.drivers.live_view.disk_warning_free_mb;
  const auto& warnings = mission.warnings();
  const std::size_t first = warnings.size() > kWarningsShown ? warnings.size() - kWarningsShown : 0;
  s.mission_warnings.assign(warnings.begin() + static_cast<std::ptrdiff_t>(first), warnings.end());

  LiveViewDocumentsText text = build_live_view(mission_state(mission, {}), s, config_);
  auto documents = std::make_shared<http::LiveDocuments>();
  documents->version = s.version;
  documents->published_unix_ms = s.published_unix_ms;
  documents->status_json = std::move(text.status_json);
  documents->trees_json = std::move(text.trees_json);
  documents->trajectory_json = std::move(text.trajectory_json);
  documents->terrain_json = std::move(text.terrain_json);
  server_.publish(std::move(documents));
  version_.store(s.version, std::memory_order_relaxed);
}

}  // namespace sylva
