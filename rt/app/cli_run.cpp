// `sylva run` (the daemon) and `sylva bench deadline` (the deadline-and-memory harness): both
// drive the Runtime's threads from HAL back-ends chosen by the configuration ([sources]). The
// replay back-end plays a recording at --speed; the live back-ends (the UDP LiDAR driver and the
// pose-protocol receiver, drivers/live) are bound from [lidar] and [poses] at make_sources(). A
// live mission ends on SIGTERM or after sources.live_idle_end_s without a packet or pose.
//
// Signals: the first SIGTERM or SIGINT stops ingest; what is queued is processed, Mission::finish()
// runs, timings.json and the marteloscope exports are written, then exit 0. A second one exits
// at once (status 143). Under systemd (Type=notify) READY=1 follows start-up, WATCHDOG=1 is sent
// only while every worker makes progress, STOPPING=1 precedes the final flush.
//
// --store DIR: every payload is recorded durably in a tree store (StoreRecorder). A daemon that
// starts on a store whose mission did not end (a crash, a power loss, SIGKILL) resumes it:
// Mission::resume() restores the stored payloads and skips the scans they hold. A store whose
// mission ended is moved aside (DIR.finished-<unix seconds>) and a new mission begins.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include "drivers/hal/steady_clock.hpp"
#include "drivers/live/live_sources.hpp"
#include "drivers/replay/recording_replay.hpp"
#include "rt/app/cli.hpp"
#include "rt/json_string.hpp"
#include "rt/pipeline/live_service.hpp"
#include "rt/pipeline/marteloscope_adapter.hpp"
#include "rt/pipeline/peripherals.hpp"
#include "rt/pipeline/runtime.hpp"
#include "rt/pipeline/store_replay.hpp"
#include "rt/process_stats.hpp"
#include "rt/sd_notify.hpp"
#include "rt/thread_setup.hpp"

namespace sylva::cli {
namespace {

std::atomic<int> g_signals{0};

extern "C" void on_stop_signal(int) {
  // Async-signal-safe: an atomic and _exit only.
  if (g_signals.fetch_add(1, std::memory_order_relaxed) >= 1) _exit(128 + SIGTERM);
}

void install_signal_handlers() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

struct RunArgs {
  std::string config;
  std::string replay;
  double speed = -1.0;  // < 0: the configuration's sources.replay_speed
  std::string out;
  std::string store;
  std::string bench_json;
  bool check = false;
  bool reconstruct_all = false;
};

struct RunOutcome {
  int exit_status = kExitOk;
  double wall_s = 0.0;
  double speed = 1.0;
  double recording_s = 0.0;
  rt::ProcessStats process{};
  std::string recording;
  std::vector<std::string> written;
};

/// Opens the daemon's tree store and resumes the mission it holds (see the file comment).
Result<std::unique_ptr<store::TreeStore>> open_store_and_resume(const char* who,
                                                                const std::string& directory,
                                                                Mission& mission) {
  auto opened = store::TreeStore::open(directory);
  if (!opened) return std::move(opened).error();
  auto point = load_resume_point(**opened);
  if (!point) return std::move(point).error();
  if (point->finished) {
    opened->reset();  // closed before it moves
    // DIR.finished-<unix s>, with -2, -3, ... when missions end within one second.
    const std::string stem =
        directory + ".finished-" + std::to_string(static_cast<long long>(std::time(nullptr)));
    std::string aside = stem;
    for (int n = 2; std::filesystem::exists(aside); ++n) aside = stem + "-" + std::to_string(n);
    std::error_code error;
    std::filesystem::rename(directory, aside, error);
    if (error) {
      return fail(ErrorCode::kIo, directory + ": the store's mission has ended; moving it to " +
                                      aside + " for a new one failed: " + error.message());
    }
    std::fprintf(stderr, "%s: the mission in %s had ended: moved to %s; a new mission begins\n",
                 who, directory.c_str(), aside.c_str());
    return store::TreeStore::open(directory);
  }
  if (!point->contents.payloads.empty()) {
    if (auto s = mission.resume(point->contents, point->last_scan_ns); !s) {
      return std::move(s).error();
    }
    std::fprintf(stderr, "%s: resumed the mission in %s: %zu payloads, scans after %.3f s\n", who,
                 directory.c_str(), point->contents.payloads.size(),
                 to_seconds(mission.resumed_after_ns()));
    if (mission.resumed_after_ns() > point->last_scan_ns) {
      // A store written before the bound was committed with its payload (2026-12-24) may lag.
      std::fprintf(stderr,
                   "%s: warning: %s: meta 'last_scan_ns' (%.3f s) is older than the newest stored "
                   "payload; scans after that payload's centre stamp are taken again\n",
                   who, directory.c_str(), to_seconds(point->last_scan_ns));
    }
  }
  return std::move(*opened);
}

/// The back-ends the daemon reads: a recording replay, or the live sockets (with the idle end).
struct Sources {
  replay::RecordingReplay replay;
  std::optional<live::LiveSources> live;
  std::unique_ptr<live::IdleEnd> idle;
  [[nodiscard]] bool is_live() const { return live.has_value(); }
  hal::LidarSource& lidar() { return idle ? idle->lidar() : replay.lidar(); }
  hal::PoseSource& poses() { return idle ? idle->poses() : replay.poses(); }
};

/// The sources the configuration names (--replay always means the replay back-end).
Status make_sources(const SylvaConfig& config, const RunArgs& args, hal::Clock& clock,
                    Sources& sources, double& speed, std::string& path) {
  path = args.replay.empty() ? config.runtime.sources.replay_path : args.replay;
  speed = args.speed >= 0.0 ? args.speed : config.runtime.sources.replay_speed;
  if (args.replay.empty() && config.runtime.sources.backend == SourceBackend::kLive) {
    auto opened =
        live::open_live_sources(config.drivers, config.runtime.memory.max_keyframes, clock);
    if (!opened) return std::move(opened).error();
    sources.live = std::move(*opened);
    sources.idle = std::make_unique<live::IdleEnd>(*sources.live->lidar, *sources.live->poses,
                                                   clock, config.runtime.sources.live_idle_end_s);
    path = "live: " + sources.live->description;
    speed = 1.0;
    return {};
  }
  if (path.empty()) {
    return fail(ErrorCode::kConfig,
                "sources.backend = \"replay\" needs a recording: --replay REC.mcap or "
                "sources.replay_path");
  }
  replay::ReplayOptions options;
  options.speed = speed;
  options.max_keyframes = config.runtime.memory.max_keyframes;
  return sources.replay.open(path, clock, options);
}

/// What the live drivers counted, after the run (every datagram lands in one counter).
void print_live_counters(const char* who, const live::LiveSources& l) {
  const lidar::LidarDriverCounters& c = l.lidar->driver_counters();
  std::printf(
      "  %s live lidar: %llu datagrams: %llu packets, %llu truncated, %llu oversized, %llu "
      "corrupt, %llu duplicates, %llu stale; %llu lost, %llu reordered, %llu kernel drops, %llu "
      "link losses\n",
      who, static_cast<unsigned long long>(c.datagrams), static_cast<unsigned long long>(c.packets),
      static_cast<unsigned long long>(c.truncated), static_cast<unsigned long long>(c.oversized),
      static_cast<unsigned long long>(c.corrupt), static_cast<unsigned long long>(c.duplicates),
      static_cast<unsigned long long>(c.stale), static_cast<unsigned long long>(c.lost),
      static_cast<unsigned long long>(c.reordered), static_cast<unsigned long long>(c.kernel_drops),
      static_cast<unsigned long long>(c.link_losses));
  const pose::PoseReceiverCounters& p = l.poses->receiver_counters();
  std::printf(
      "  %s live poses: %llu datagrams: %llu odometry, %llu graph updates, %llu bad, %llu "
      "unsupported, %llu truncated; %llu lost, %llu reordered, %llu duplicates\n",
      who, static_cast<unsigned long long>(p.datagrams),
      static_cast<unsigned long long>(p.odometry), static_cast<unsigned long long>(p.graphs),
      static_cast<unsigned long long>(p.bad), static_cast<unsigned long long>(p.unsupported),
      static_cast<unsigned long long>(p.truncated), static_cast<unsigned long long>(p.lost),
      static_cast<unsigned long long>(p.reordered), static_cast<unsigned long long>(p.duplicates));
  if (!l.lidar->last_drop_reason().empty()) {
    std::printf("  %s live lidar: last drop: %s\n", who, l.lidar->last_drop_reason().c_str());
  }
  if (const lidar::Vlp16PositionReceiver* pr = l.lidar->position_receiver()) {
    const lidar::Vlp16PositionCounters& q = pr->counters();
    std::printf(
        "  %s live lidar position port %u: %llu datagrams: %llu packets, %llu bad; %llu valid "
        "fixes; last PPS %s, last fix %s\n",
        who, static_cast<unsigned>(pr->port()), static_cast<unsigned long long>(q.datagrams),
        static_cast<unsigned long long>(q.packets), static_cast<unsigned long long>(q.bad),
        static_cast<unsigned long long>(q.valid_fixes), lidar::pps_status_name(q.last_pps),
        q.last_fix_valid ? "valid" : "not valid");
    if (!pr->last_drop_reason().empty()) {
      std::printf("  %s live lidar position port: last drop: %s\n", who,
                  pr->last_drop_reason().c_str());
    }
  }
  if (!l.poses->last_drop_reason().empty()) {
    std::printf("  %s live poses: last drop: %s\n", who, l.poses->last_drop_reason().c_str());
  }
}

RunOutcome run_daemon(const char* who, const RunArgs& args, Runtime& runtime,
                      const SylvaConfig& config) {
  RunOutcome outcome;
  install_signal_handlers();  // first: a stop during start-up is a stop, not a kill
  if (auto s = rt::configure_allocator(config.runtime.memory.malloc_mmap_threshold_kb); !s) {
    std::cerr << who << ": warning: " << s.error().message << "\n";
  }
  hal::SteadyClock clock;
  Sources sources;
  if (auto s = make_sources(config, args, clock, sources, outcome.speed, outcome.recording); !s) {
    std::cerr << who << ": " << s.error().describe() << "\n";
    outcome.exit_status = kExitUsage;
    return outcome;
  }
  RuntimeOptions options;
  options.mission.reconstruct_all_at_end = args.reconstruct_all;
  if (sources.is_live()) {
    options.sensor_model = sources.live->lidar->sensor_model();
    options.calibration_csv = sources.live->calibration_csv;
  } else {
    options.lockstep = sources.replay.lockstep();
    options.sensor_model = sources.replay.sensor_model();
    options.calibration_csv = sources.replay.calibration_csv();
  }
  if (auto s = runtime.configure(config, options, sources.lidar(), sources.poses(), clock); !s) {
    std::cerr << who << ": " << s.error().describe() << "\n";
    outcome.exit_status = s.error().code == ErrorCode::kCapacity ? kExitUsage : kExitFailure;
    return outcome;
  }
  // --- Peripherals (issue 7; docs/RUNTIME.md "CAN bus and GPIO") --------------------------------
  // [can] and [gpio] opened before the threads start (an error names the key and the device: exit
  // 2); polled from the supervisor loop below without blocking; counters printed at the end.
  auto peripherals = Peripherals::open(config.drivers, clock);
  if (!peripherals) {
    std::cerr << who << ": " << peripherals.error().describe() << "\n";
    outcome.exit_status = kExitUsage;
    return outcome;
  }
  if (!(*peripherals)->description().empty()) {
    std::fprintf(stderr, "%s: peripherals: %s\n", who, (*peripherals)->description().c_str());
  }
  (void)(*peripherals)->poll(PeripheralInputs{});  // LED and status frame: "starting"
  // --- end of the peripherals --------------------------------------------------------------------
  std::unique_ptr<store::TreeStore> tree_store;
  std::unique_ptr<StoreRecorder> recorder;
  if (!args.store.empty()) {
    auto opened = open_store_and_resume(who, args.store, runtime.mission());
    if (!opened) {
      std::cerr << who << ": --store " << args.store << ": " << opened.error().describe() << "\n";
      outcome.exit_status = kExitFailure;
      return outcome;
    }
    tree_store = std::move(*opened);
    recorder = std::make_unique<StoreRecorder>(*tree_store, runtime.mission());
  }
  // --- Live view (issue 8; docs/RUNTIME.md "Live view") ------------------------------------------
  // Serves the mission's state over HTTP + server-sent events from here on: the Runtime's payload
  // hook publishes after each payload; leaving run_daemon (after the outputs) lingers
  // live_view.linger_s and stops the server.
  std::optional<LiveViewService> live_view;
  if (config.drivers.live_view.enabled) {
    live_view.emplace();
    const std::string& watched =
        args.out.empty() ? config.drivers.output.state_directory : args.out;
    if (auto s = live_view->start(config, runtime, watched); !s) {
      std::cerr << who << ": " << s.error().describe() << "\n";
      outcome.exit_status = kExitUsage;
      return outcome;
    }
    std::fprintf(stderr, "%s: live view: %s\n", who, live_view->url().c_str());
  }
  // --- end of the live view ----------------------------------------------------------------------
  if (config.runtime.memory.lock_memory) {
    if (auto s = rt::lock_process_memory(); !s) {
      std::cerr << who << ": warning: " << s.error().message << "\n";
    }
  }
  rt::SystemdNotifier notifier;
  const auto start = std::chrono::steady_clock::now();
  if (auto s = runtime.start(); !s) {
    std::cerr << who << ": " << s.error().describe() << "\n";
    outcome.exit_status = kExitFailure;
    return outcome;
  }
  (void)notifier.notify("READY=1\nSTATUS=processing " + outcome.recording);
  std::fprintf(stderr, "%s: running: %s at speed %g\n", who, outcome.recording.c_str(),
               outcome.speed);
  // Supervisor: signals, and the watchdog only while every worker makes progress.
  const auto watchdog_period =
      std::chrono::microseconds(std::max<std::uint64_t>(notifier.watchdog_usec() / 2, 100'000));
  auto next_watchdog = std::chrono::steady_clock::now();
  std::uint64_t last_ingest = runtime.ingest_heartbeat(),
                last_accumulator = runtime.accumulator_heartbeat(),
                last_mission = runtime.mission_heartbeat();
  bool stop_sent = false;
  while (!runtime.finished()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!stop_sent && g_signals.load(std::memory_order_relaxed) > 0) {
      stop_sent = true;
      std::fprintf(stderr, "%s: stop requested: finishing the queued data and the outputs\n", who);
      (void)notifier.notify("STOPPING=1\nSTATUS=finishing the mission");
      runtime.request_stop();
    }
    // --- Peripherals: CAN, LED, PPS; the mission button stops like SIGTERM -------------------
    if ((*peripherals)->poll(peripheral_inputs(runtime, stop_sent)).stop && !stop_sent) {
      stop_sent = true;
      std::fprintf(stderr, "%s: mission button: finishing the queued data and the outputs\n", who);
      (void)notifier.notify("STOPPING=1\nSTATUS=finishing the mission (button)");
      runtime.request_stop();
    }
    // --- end of the peripherals --------------------------------------------------------------
    if (notifier.watchdog_usec() > 0 && std::chrono::steady_clock::now() >= next_watchdog) {
      next_watchdog += watchdog_period;
      const std::uint64_t ingest = runtime.ingest_heartbeat();
      const std::uint64_t accumulator = runtime.accumulator_heartbeat();
      const std::uint64_t mission = runtime.mission_heartbeat();
      const bool ingest_alive = ingest != last_ingest || runtime.ingest_done();
      const bool accumulator_alive = accumulator != last_accumulator || runtime.accumulator_done();
      if (ingest_alive && accumulator_alive && mission != last_mission) {
        (void)notifier.notify("WATCHDOG=1");
      }
      last_ingest = ingest;
      last_accumulator = accumulator;
      last_mission = mission;
    }
  }
  const Status joined = runtime.join();
  outcome.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  outcome.process = rt::read_process_stats();
  if (!sources.is_live()) {
    outcome.recording_s = to_seconds(sources.replay.report().last_log_time_ns -
                                     sources.replay.report().first_log_time_ns);
  }
  (void)notifier.notify("STOPPING=1\nSTATUS=writing the outputs");
  if (sources.is_live()) {
    if (sources.idle->ended()) {
      std::fprintf(stderr,
                   "%s: nothing received for %g s (sources.live_idle_end_s): mission ended\n", who,
                   config.runtime.sources.live_idle_end_s);
    }
    print_live_counters(who, *sources.live);
  }
  (void)(*peripherals)->poll(peripheral_inputs(runtime, true));  // peripherals: LED "stopping"
  print_peripheral_counters(who, **peripherals);                 // peripherals: counters
  if (!joined) {
    std::cerr << who << ": " << joined.error().describe() << "\n";
    outcome.exit_status = kExitFailure;
  }
  if (!sources.is_live() && sources.replay.report().truncated) {
    std::cerr << who << ": warning: the recording is " << sources.replay.report().truncation
              << "; processed everything before it\n";
  }
  if (!runtime.report().thread_warnings.empty()) {
    std::cerr << who << ": warning: " << runtime.report().thread_warnings << "\n";
  }
  if (recorder) {
    if (auto s = recorder->finish(Point3d{}, args.reconstruct_all); !s) {
      std::cerr << who << ": tree store: " << s.error().describe() << "\n";
      outcome.exit_status = kExitFailure;
    }
    if (recorder->failures() > 0) {
      std::cerr << who << ": warning: tree store " << tree_store->path() << ": "
                << recorder->failures() << " writes failed (last: " << recorder->last_error()
                << ")\n";
    }
  }
  if (!args.out.empty()) {
    if (auto s = runtime.mission().write_timings(args.out); !s) {
      std::cerr << who << ": " << s.error().describe() << "\n";
      outcome.exit_status = kExitFailure;
    }
    ExportOptions export_options;
    export_options.clouds = config.drivers.output.export_clouds;
    const exports::Marteloscope model =
        build_marteloscope(mission_state(runtime.mission(), Point3d{}), config, export_options);
    if (auto s = write_exports(model, args.out, &outcome.written); !s) {
      std::cerr << who << ": exports: " << s.error().describe() << "\n";
      outcome.exit_status = kExitFailure;
    }
  }
  // The mission ended (a kill before this line leaves it to be resumed).
  if (recorder && joined && outcome.exit_status == kExitOk) {
    if (auto s = recorder->mark_finished(); !s) {
      std::cerr << who << ": tree store: " << s.error().describe() << "\n";
      outcome.exit_status = kExitFailure;
    }
  }
  return outcome;
}

std::uint32_t reconstructed_trees(const Mission& mission) {
  std::uint32_t n = 0;
  for (const TreeRecord& t : mission.trees().trees()) {
    if (t.alive && t.id < mission.results().size() && mission.results()[t.id].reconstructed) ++n;
  }
  return n;
}

std::uint32_t alive_trees(const Mission& mission) {
  std::uint32_t n = 0;
  for (const TreeRecord& t : mission.trees().trees()) n += t.alive ? 1U : 0U;
  return n;
}

/// The trees the tree list (trees.csv, the exports) holds: alive ones tree_listing() lists. The
/// two counts above are the tree database's, saplings and stems below the caliper included.
std::uint32_t listed_trees(const Mission& mission) {
  std::uint32_t n = 0;
  for (const TreeRecord& t : mission.trees().trees()) n += t.alive && mission.listed(t) ? 1U : 0U;
  return n;
}

void print_run_summary(const char* who, const RunOutcome& o, const Runtime& runtime) {
  const RunReport& r = runtime.report();
  std::printf(
      "%s: %s at speed %g: %llu packets (%llu bad, %llu lost), %llu scans (%llu dropped), %llu "
      "payloads, %u trees (%u reconstructed, %u in the tree list) in %.1f s\n",
      who, o.recording.c_str(), o.speed, static_cast<unsigned long long>(r.packets),
      static_cast<unsigned long long>(r.bad_packets),
      static_cast<unsigned long long>(r.lost_packets), static_cast<unsigned long long>(r.scans),
      static_cast<unsigned long long>(r.scans_dropped_no_slot + r.scans_dropped_by_ladder),
      static_cast<unsigned long long>(r.payloads), alive_trees(runtime.mission()),
      reconstructed_trees(runtime.mission()), listed_trees(runtime.mission()), o.wall_s);
  std::printf(
      "  scheduler: %llu deadline misses, highest step %s, %llu payloads dropped; payload latency "
      "p50 %.3f s p99 %.3f s\n",
      static_cast<unsigned long long>(r.deadline_misses), rt::to_string(r.highest_level),
      static_cast<unsigned long long>(r.payloads_dropped), r.payload_latency.p50_ms / 1e3,
      r.payload_latency.p99_ms / 1e3);
}

int run_run(const RunArgs& args) {
  auto config = load_config_or_default(args.config);
  if (!config) {
    std::cerr << "sylva run: " << config.error().describe() << "\n";
    return kExitUsage;
  }
  RunArgs a = args;
  if (a.out.empty()) a.out = config->drivers.output.state_directory;
  Runtime runtime;
  const RunOutcome outcome = run_daemon("sylva run", a, runtime, *config);
  if (outcome.exit_status == kExitUsage) return outcome.exit_status;
  print_run_summary("sylva run", outcome, runtime);
  std::string names = "timings.json";
  for (const std::string& w : outcome.written) names += ", " + w;
  std::printf("  wrote %s/{%s}\n", a.out.c_str(), names.c_str());
  return outcome.exit_status;
}

// --- The harness ------------------------------------------------------------------------------

std::string num(double v, int digits = 3) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
  return buffer;
}

std::string latency_json(const rt::LatencySummary& s) {
  return "{\"count\": " + std::to_string(s.count) + ", \"p50_ms\": " + num(s.p50_ms) +
         ", \"p95_ms\": " + num(s.p95_ms) + ", \"p99_ms\": " + num(s.p99_ms) +
         ", \"max_ms\": " + num(s.max_ms) + ", \"mean_ms\": " + num(s.mean_ms) + "}";
}

struct Check {
  std::string name;
  double value = 0.0;
  double budget = 0.0;
  bool ok = true;
};

std::vector<Check> budget_checks(const BudgetConfig& b, const RunReport& r, const RunOutcome& o) {
  std::vector<Check> checks;
  const auto add = [&](const char* name, double value, double budget) {
    if (budget < 0.0) return;
    checks.push_back({name, value, budget, value <= budget});
  };
  add("payload_latency_p50_s", r.payload_latency.p50_ms / 1e3, b.payload_latency_p50_s);
  add("payload_latency_p99_s", r.payload_latency.p99_ms / 1e3, b.payload_latency_p99_s);
  add("final_reconstruction_s", r.final_reconstruction_s, b.final_reconstruction_s);
  add("peak_rss_mb", o.process.peak_rss_mb, b.peak_rss_mb);
  add("deadline_misses", static_cast<double>(r.deadline_misses),
      static_cast<double>(b.max_deadline_misses));
  add("dropped_scans", static_cast<double>(r.scans_dropped_no_slot),
      static_cast<double>(b.max_dropped_scans));
  add("ingest_allocations", static_cast<double>(r.ingest_allocations),
      static_cast<double>(b.max_ingest_allocations));
  add("pipeline_allocations",
      static_cast<double>(r.accumulator_allocations + r.pipeline_allocations +
                          r.helper_allocations),
      static_cast<double>(b.max_pipeline_allocations));
  return checks;
}

constexpr double kMiB = 1024.0 * 1024.0;

/// The sized buffers' resident bytes summed (the measured ones).
double resident_mb(const std::vector<Runtime::BufferUse>& use) {
  double mb = 0.0;
  for (const Runtime::BufferUse& b : use) {
    if (b.resident_bytes) mb += static_cast<double>(*b.resident_bytes) / kMiB;
  }
  return mb;
}

std::string bench_json(const RunOutcome& o, const Runtime& runtime, const SylvaConfig& config,
                       const std::vector<Check>& checks,
                       const std::vector<Runtime::BufferUse>& use) {
  const RunReport& r = runtime.report();
  const double cpu_s = o.process.user_cpu_s + o.process.system_cpu_s;
  std::ostringstream j;
  j << "{\n  \"recording\": \"" << o.recording << "\",\n  \"speed\": " << o.speed
    << ",\n  \"recording_s\": " << num(o.recording_s, 2) << ",\n  \"wall_s\": " << num(o.wall_s, 2)
    << ",\n  \"cpu_s\": " << num(cpu_s, 2)
    << ",\n  \"cpu_cores_average\": " << num(o.wall_s > 0 ? cpu_s / o.wall_s : 0.0, 3)
    << ",\n  \"peak_rss_mb\": " << num(o.process.peak_rss_mb, 1)
    << ",\n  \"end_rss_mb\": " << num(o.process.rss_mb, 1)
    << ",\n  \"memory_budget_mb\": " << num(config.runtime.memory.memory_budget_mb, 1)
    << ",\n  \"sized_buffers_mb\": "
    << num(static_cast<double>(runtime.budget().total_bytes()) / kMiB, 1)
    << ",\n  \"sized_buffers_resident_mb\": " << num(resident_mb(use), 1)
    << ",\n  \"embree_high_water_mb\": "
    << num(static_cast<double>(runtime.mission().terrain().embree_high_water_bytes()) / kMiB, 1)
    << ",\n  \"buffers\": [";
  for (std::size_t i = 0; i < use.size(); ++i) {
    std::string name;
    rt::append_json_string(name, use[i].name);
    j << (i ? ",\n    " : "\n    ") << "{\"name\": " << name
      << ", \"reserved_mb\": " << num(static_cast<double>(use[i].reserved_bytes) / kMiB, 2)
      << ", \"resident_mb\": ";
    if (use[i].resident_bytes) {
      j << num(static_cast<double>(*use[i].resident_bytes) / kMiB, 2);
    } else {
      j << "null";
    }
    j << "}";
  }
  j << "]"
    << ",\n  \"payload_deadline_s\": " << config.runtime.scheduler.payload_deadline_s
    << ",\n  \"trees\": " << alive_trees(runtime.mission())
    << ",\n  \"trees_reconstructed\": " << reconstructed_trees(runtime.mission())
    << ",\n  \"trees_listed\": " << listed_trees(runtime.mission())
    << ",\n  \"counters\": {\"packets\": " << r.packets << ", \"bad_packets\": " << r.bad_packets
    << ", \"lost_packets\": " << r.lost_packets << ", \"scans\": " << r.scans
    << ", \"scans_dropped_ingest\": " << r.scans_dropped_no_slot
    << ", \"scans_dropped_by_ladder\": " << r.scans_dropped_by_ladder
    << ", \"scan_points_truncated\": " << r.scan_points_truncated
    << ", \"odometry_dropped\": " << r.odometry_dropped
    << ", \"graphs_dropped\": " << r.graphs_dropped << ", \"payloads\": " << r.payloads
    << ", \"payloads_assembled\": " << r.payloads_assembled
    << ", \"payloads_dropped\": " << r.payloads_dropped
    << ", \"overflow_drops\": " << r.overflow_drops
    << ", \"deadline_misses\": " << r.deadline_misses << "},\n  \"degradation\": {\"highest\": \""
    << rt::to_string(r.highest_level) << "\", \"steps_up\": {";
  for (std::size_t i = 1; i < rt::kDegradeLevels; ++i) {
    j << (i > 1 ? ", " : "") << "\"" << rt::to_string(static_cast<rt::DegradeLevel>(i))
      << "\": " << r.steps_up[i];
  }
  j << "}, \"steps_down\": {";
  for (std::size_t i = 1; i < rt::kDegradeLevels; ++i) {
    j << (i > 1 ? ", " : "") << "\"" << rt::to_string(static_cast<rt::DegradeLevel>(i))
      << "\": " << r.steps_down[i];
  }
  j << "}, \"events\": [";
  for (std::size_t i = 0; i < r.ladder_events.size(); ++i) {
    const LadderEvent& e = r.ladder_events[i];
    j << (i ? ", " : "") << "{\"payload\": " << e.payload << ", \"from\": \""
      << rt::to_string(e.from) << "\", \"to\": \"" << rt::to_string(e.to)
      << "\", \"latency_s\": " << num(e.latency_s) << "}";
  }
  j << "]},\n  \"queues\": {\"event_ring_high_water\": " << r.event_ring_high_water
    << ", \"event_ring_slots\": " << Runtime::kEventRingSlots
    << ", \"scan_slots_high_water\": " << r.scan_slots_high_water
    << ", \"scan_slots_used\": " << r.scan_slots_used
    << ", \"scan_slots\": " << config.runtime.memory.scan_slots
    << ", \"pending_scans_high_water\": " << r.pending_scans_high_water
    << ", \"payload_slots_high_water\": " << r.payload_slots_high_water
    << ", \"payload_slots\": " << config.runtime.scheduler.payload_queue_depth
    << "},\n  \"latency\": {"
    << "\n    \"ingest_batch\": " << latency_json(r.ingest_batch)
    << ",\n    \"accumulator\": " << latency_json(r.accumulator)
    << ",\n    \"pose_graph\": " << latency_json(r.pose_graph)
    << ",\n    \"payload_assembly\": " << latency_json(r.payload_assembly)
    << ",\n    \"segmentation\": " << latency_json(r.segmentation)
    << ",\n    \"tree_manager\": " << latency_json(r.tree_manager)
    << ",\n    \"terrain\": " << latency_json(r.terrain)
    << ",\n    \"reconstruction\": " << latency_json(r.reconstruction)
    << ",\n    \"idle_reconstruction\": " << latency_json(r.idle_reconstruction)
    << ",\n    \"payload\": " << latency_json(r.payload_latency) << "\n  },\n"
    << "  \"final_reconstruction_s\": " << num(r.final_reconstruction_s)
    << ",\n  \"allocations\": {\"hooks_installed\": " << (r.allocation_hooks ? "true" : "false")
    << ", \"ingest_steady_state\": " << r.ingest_allocations
    << ", \"accumulator_steady_state\": " << r.accumulator_allocations
    << ", \"pipeline_steady_state\": " << r.pipeline_allocations
    << ", \"helpers_steady_state\": " << r.helper_allocations
    << ", \"embree_steady_state\": " << r.embree_allocations
    << ", \"finish\": " << r.finish_allocations << "},\n  \"checks\": [";
  for (std::size_t i = 0; i < checks.size(); ++i) {
    j << (i ? ", " : "") << "{\"name\": \"" << checks[i].name
      << "\", \"value\": " << num(checks[i].value) << ", \"budget\": " << num(checks[i].budget)
      << ", \"ok\": " << (checks[i].ok ? "true" : "false") << "}";
  }
  j << "]\n}\n";
  return j.str();
}

std::string bench_markdown(const RunOutcome& o, const Runtime& runtime, const SylvaConfig& config,
                           const std::vector<Check>& checks,
                           const std::vector<Runtime::BufferUse>& use) {
  const RunReport& r = runtime.report();
  const double cpu_s = o.process.user_cpu_s + o.process.system_cpu_s;
  std::ostringstream m;
  m << "# sylva bench deadline: " << o.recording << " at speed " << o.speed << "\n\n"
    << "Recording " << num(o.recording_s, 1) << " s, wall " << num(o.wall_s, 1) << " s, CPU "
    << num(cpu_s, 1) << " s (" << num(o.wall_s > 0 ? cpu_s / o.wall_s : 0.0, 2)
    << " cores on average), peak RSS " << num(o.process.peak_rss_mb, 1) << " MB.\n\n"
    << "| stage | count | p50 ms | p95 ms | p99 ms | max ms |\n|---|---|---|---|---|---|\n";
  const auto row = [&](const char* name, const rt::LatencySummary& s) {
    m << "| " << name << " | " << s.count << " | " << num(s.p50_ms, 2) << " | " << num(s.p95_ms, 2)
      << " | " << num(s.p99_ms, 2) << " | " << num(s.max_ms, 2) << " |\n";
  };
  row("ingest batch", r.ingest_batch);
  row("accumulator (per scan; accumulator thread)", r.accumulator);
  row("pose graph", r.pose_graph);
  row("payload assembly (voxel finish, crop; accumulator thread)", r.payload_assembly);
  row("segmentation", r.segmentation);
  row("tree manager", r.tree_manager);
  row("terrain", r.terrain);
  row("reconstruction (after a payload)", r.reconstruction);
  row("reconstruction (one tree per lane, while idle)", r.idle_reconstruction);
  row("**payload latency**", r.payload_latency);
  m << "\nMission end -> last reconstruction: " << num(r.final_reconstruction_s) << " s. "
    << "Deadline misses: " << r.deadline_misses
    << ". Highest degradation step: " << rt::to_string(r.highest_level) << " (steps up:";
  for (std::size_t i = 1; i < rt::kDegradeLevels; ++i) m << " " << r.steps_up[i];
  m << "). Dropped: " << r.scans_dropped_no_slot << " scans at ingest, "
    << r.scans_dropped_by_ladder << " scans / " << r.payloads_dropped << " payloads by the ladder ("
    << r.overflow_drops << " slot-overflow drops). Queue high-water: event ring "
    << r.event_ring_high_water << "/" << Runtime::kEventRingSlots << ", scan slots "
    << r.scan_slots_high_water << " (" << r.scan_slots_used
    << " distinct slots ever filled), payload slots " << r.payload_slots_high_water << "/"
    << config.runtime.scheduler.payload_queue_depth << ". Steady-state "
    << "allocations: ingest " << r.ingest_allocations << ", accumulator thread "
    << r.accumulator_allocations << ", mission thread " << r.pipeline_allocations
    << (r.allocation_hooks ? "" : " (hooks not installed)") << ", its helper threads "
    << r.helper_allocations << " (and " << r.embree_allocations
    << " inside Embree's BVH builds, under its memory monitor).\n\n";
  // Where the resident memory is: the sized buffers at the end (their high-water marks).
  const double embree_mb =
      static_cast<double>(runtime.mission().terrain().embree_high_water_bytes()) / kMiB;
  const double sized_mb = resident_mb(use);
  m << "Memory at the end: the sized buffers hold " << num(sized_mb, 1)
    << " MB resident (pages stay resident once written, so each is its high-water mark); "
       "Embree's memory monitor peaked at "
    << num(embree_mb, 1) << " MB; the rest of the peak RSS, "
    << num(o.process.peak_rss_mb - sized_mb - embree_mb, 1)
    << " MB, is the libraries, thread stacks, the heap's small blocks and what was resident "
       "only before the end (RSS at the end: "
    << num(o.process.rss_mb, 1)
    << " MB).\n\n| buffer | reserved MB | resident MB |\n|---|---|---|\n";
  for (const Runtime::BufferUse& b : use) {
    m << "| " << b.name << " | " << num(static_cast<double>(b.reserved_bytes) / kMiB, 1) << " | "
      << (b.resident_bytes ? num(static_cast<double>(*b.resident_bytes) / kMiB, 1)
                           : std::string("not measured"))
      << " |\n";
  }
  m << "\n";
  if (!checks.empty()) {
    m << "| budget | value | limit | |\n|---|---|---|---|\n";
    for (const Check& c : checks) {
      m << "| " << c.name << " | " << num(c.value) << " | " << num(c.budget) << " | "
        << (c.ok ? "ok" : "**over**") << " |\n";
    }
  }
  return m.str();
}

Status write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::trunc);
  out << text;
  if (!out) return fail(ErrorCode::kIo, path + ": cannot write");
  return {};
}

int run_bench_deadline(const RunArgs& args) {
  auto config = load_config_or_default(args.config);
  if (!config) {
    std::cerr << "sylva bench deadline: " << config.error().describe() << "\n";
    return kExitUsage;
  }
  Runtime runtime;
  const RunOutcome outcome = run_daemon("sylva bench deadline", args, runtime, *config);
  if (outcome.exit_status == kExitUsage) return outcome.exit_status;
  print_run_summary("sylva bench deadline", outcome, runtime);
  const std::vector<Check> checks =
      budget_checks(config->runtime.budgets, runtime.report(), outcome);
  std::string md_path = args.bench_json;
  if (md_path.size() > 5 && md_path.substr(md_path.size() - 5) == ".json") {
    md_path.resize(md_path.size() - 5);
  }
  md_path += ".md";
  const std::vector<Runtime::BufferUse> use = runtime.buffer_use();  // the threads have stopped
  for (const auto& [path, text] :
       {std::pair{args.bench_json, bench_json(outcome, runtime, *config, checks, use)},
        std::pair{md_path, bench_markdown(outcome, runtime, *config, checks, use)}}) {
    if (auto s = write_text(path, text); !s) {
      std::cerr << "sylva bench deadline: " << s.error().describe() << "\n";
      return kExitFailure;
    }
  }
  std::printf("  wrote %s and %s\n", args.bench_json.c_str(), md_path.c_str());
  int status = outcome.exit_status;
  for (const Check& c : checks) {
    if (c.ok) continue;
    std::printf("  budget broken: %s = %s, budget %s\n", c.name.c_str(), num(c.value).c_str(),
                num(c.budget).c_str());
    if (args.check && status == kExitOk) status = kExitFailure;
  }
  return status;
}

void add_run_commands(CLI::App& app, CliState& state) {
  static RunArgs run;
  auto* cmd = app.add_subcommand(
      "run",
      "The daemon: the pipeline's threads fed by the configured back-ends ([sources]); with\n"
      "--replay a recording played at --speed (1 = real time, 0 = lockstep). SIGTERM finishes the\n"
      "queued data and writes trees.csv, stem_curve.csv, terrain.csv and timings.json to --out");
  cmd->add_option("--config", run.config, "configuration file (default: the embedded one)");
  cmd->add_option("--replay", run.replay, "recording (MCAP) to replay instead of live sensors");
  cmd->add_option("--speed", run.speed, "replay speed: 1 = real time, S = S x, 0 = lockstep")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--out", run.out, "output folder (default: output.state_directory)");
  cmd->add_option("--store", run.store,
                  "crash-safe tree store folder: every payload is recorded; a mission the store "
                  "holds that did not end is resumed");
  cmd->add_flag("--reconstruct-all", run.reconstruct_all,
                "at the end, reconstruct every tree even without the coverage criteria");
  cmd->callback([&state] { state.exit_status = run_run(run); });

  static RunArgs bench;
  auto* b = app.add_subcommand("bench", "Benchmarks of the daemon path");
  b->require_subcommand(1);
  auto* deadline = b->add_subcommand(
      "deadline",
      "Run the daemon path on a recording and write per-stage latencies, payload latency, "
      "deadline\n"
      "misses and degradation steps, drops, queue high-water marks, peak RSS, steady-state\n"
      "allocations and CPU use as JSON (--out) and Markdown (same name, .md)");
  deadline->add_option("--recording", bench.replay, "recording (MCAP)")->required();
  deadline->add_option("--speed", bench.speed, "replay speed (default 1 = real time; 0 = lockstep)")
      ->check(CLI::NonNegativeNumber);
  deadline->add_option("--out", bench.bench_json, "BENCH.json")->required();
  deadline->add_option("--config", bench.config, "configuration file (default: the embedded one)");
  deadline->add_option("--outputs", bench.out, "also write the tree outputs to this folder");
  deadline->add_flag("--check", bench.check, "exit 1 when a budget of [budgets] is broken");
  deadline->callback([&state] {
    if (bench.speed < 0.0) bench.speed = 1.0;
    state.exit_status = run_bench_deadline(bench);
  });
}

}  // namespace

SYLVA_REGISTER_COMMAND(60, add_run_commands);

}  // namespace sylva::cli
