// `sylva process`: offline processing of a recording or a registered cloud, the same stage code
// as the online path, in lockstep as fast as the machine allows.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "rt/app/cli.hpp"
#include "rt/pipeline/marteloscope_adapter.hpp"
#include "rt/pipeline/mission.hpp"
#include "rt/pipeline/recording_input.hpp"
#include "rt/pipeline/store_replay.hpp"
#include "rt/thread_setup.hpp"

namespace sylva::cli {
namespace {

struct ProcessArgs {
  std::string recording;
  std::string cloud;
  std::string trajectory;
  std::string out;
  std::string config;
  bool no_realign = false;
  bool odometry_only = false;
  bool reconstruct_all = false;
  bool covered_only = false;
  bool no_clouds = false;
  std::string store;
};

void print_summary(const Mission& mission, double seconds) {
  std::uint32_t alive = 0, reconstructed = 0, with_dbh = 0, below_caliper = 0, saplings = 0,
                few_payloads = 0, thin_cylinders = 0;
  double dbh_sum = 0;
  for (const TreeRecord& t : mission.trees().trees()) {
    if (!t.alive) continue;
    switch (mission.listing(t)) {
      case TreeListing::kListed:
        break;
      case TreeListing::kBelowCaliper:
        ++below_caliper;
        continue;
      case TreeListing::kSapling:
        ++saplings;
        continue;
      case TreeListing::kTooFewPayloads:
        ++few_payloads;
        continue;
      case TreeListing::kCylindersBelowCaliper:
        ++thin_cylinders;
        continue;
    }
    ++alive;
    if (t.id < mission.results().size() && mission.results()[t.id].reconstructed) {
      ++reconstructed;
      if (mission.results()[t.id].traits.has_dbh) {
        ++with_dbh;
        dbh_sum += mission.results()[t.id].traits.dbh_m;
      }
    }
  }
  const MissionCounters& c = mission.counters();
  std::printf(
      "sylva process: %llu payloads, %llu clusters, %u trees (%u reconstructed, %u with DBH, mean "
      "DBH %.3f m) in %.1f s; not listed: %u thinner stems below the caliper limit, %u short "
      "thin stems (saplings), %u seen by fewer than reconstruction.min_listed_payloads payloads, "
      "%u "
      "thin stems whose segmentation cylinders are below the caliper limit\n",
      static_cast<unsigned long long>(c.payloads), static_cast<unsigned long long>(c.clusters),
      alive, reconstructed, with_dbh, with_dbh ? dbh_sum / with_dbh : 0.0, seconds, below_caliper,
      saplings, few_payloads, thin_cylinders);
  const TreeManagerStats& tm = mission.trees().stats();
  std::printf(
      "  tree database: %llu of %llu cluster points stored (tree_manager.max_cluster_points); "
      "%llu realignments, %llu clusters re-associated, %llu merges (%llu of fitted stems that "
      "coincide)\n",
      static_cast<unsigned long long>(mission.trees().stored_points()),
      static_cast<unsigned long long>(mission.trees().point_capacity()),
      static_cast<unsigned long long>(tm.realignments),
      static_cast<unsigned long long>(tm.reassociations),
      static_cast<unsigned long long>(tm.merges), static_cast<unsigned long long>(tm.stem_merges));
  if (c.payloads_skipped_no_pose + c.payload_errors + c.clusters_rejected + c.voxel_dropped +
          c.voxels_thinned + c.band_points_thinned + c.clusters_left_out >
      0) {
    std::printf(
        "  dropped: %llu payloads without pose, %llu payload errors, %llu clusters rejected, %llu "
        "points beyond the voxel buffer, %llu voxels beyond payload.max_points, %llu band points "
        "beyond segmentation.max_band_points, "
        "%llu clusters beyond reconstruction.max_tree_points\n",
        static_cast<unsigned long long>(c.payloads_skipped_no_pose),
        static_cast<unsigned long long>(c.payload_errors),
        static_cast<unsigned long long>(c.clusters_rejected),
        static_cast<unsigned long long>(c.voxel_dropped),
        static_cast<unsigned long long>(c.voxels_thinned),
        static_cast<unsigned long long>(c.band_points_thinned),
        static_cast<unsigned long long>(c.clusters_left_out));
  }
  const AccumulatorStats a = mission.accumulator_stats();
  if (a.points_in > 0) {
    std::printf(
        "  points: %llu in; dropped %llu non-finite, %llu too close, %llu beyond range, %llu "
        "without odometry, %llu cropped, %llu without room in the scan or voxel buffer\n",
        static_cast<unsigned long long>(a.points_in),
        static_cast<unsigned long long>(a.dropped_non_finite),
        static_cast<unsigned long long>(a.dropped_min_range),
        static_cast<unsigned long long>(a.dropped_max_range),
        static_cast<unsigned long long>(a.dropped_no_odometry),
        static_cast<unsigned long long>(a.dropped_crop),
        static_cast<unsigned long long>(a.dropped_sink_full));
  }
  const RegistrationStats& r = a.registration;
  if (r.scans_first + r.scans_registered + r.scans_few_matches + r.scans_step_too_large > 0) {
    std::printf(
        "  registration: %llu scans matched to their payload, %llu first of a payload; kept the "
        "previous correction for %llu with too few planes and %llu whose correction jumped; %llu "
        "points without room in the plane map\n",
        static_cast<unsigned long long>(r.scans_registered),
        static_cast<unsigned long long>(r.scans_first),
        static_cast<unsigned long long>(r.scans_few_matches),
        static_cast<unsigned long long>(r.scans_step_too_large),
        static_cast<unsigned long long>(r.map_full));
  }
}

int run_process(const ProcessArgs& args) {
  auto config = load_config_or_default(args.config);
  if (!config) {
    std::cerr << "sylva process: " << config.error().describe() << "\n";
    return kExitUsage;
  }
  // Before the mission's buffers exist (the daemon does the same).
  if (auto s = rt::configure_allocator(config->runtime.memory.malloc_mmap_threshold_kb); !s) {
    std::cerr << "sylva process: warning: " << s.error().message << "\n";
  }
  if (args.recording.empty() == args.cloud.empty()) {
    std::cerr << "sylva process: give exactly one of --recording or --cloud\n";
    return kExitUsage;
  }
  if (!args.trajectory.empty() && args.cloud.empty()) {
    std::cerr << "sylva process: --trajectory goes with --cloud\n";
    return kExitUsage;
  }
  MissionOptions options;
  options.realign_on_pose_graph = !args.no_realign;
  options.use_pose_graph = !args.odometry_only;
  // A cloud without a trajectory is one static scan: no path (so no coverage), and its points are
  // not range-cropped.
  const bool static_scan = !args.cloud.empty() && args.trajectory.empty();
  options.reconstruct_all_at_end = args.reconstruct_all || !args.covered_only || static_scan;
  options.uncropped_payloads = static_scan;
  Mission mission;
  if (auto s = mission.configure(*config, options); !s) {
    std::cerr << "sylva process: " << s.error().describe() << "\n";
    return kExitFailure;
  }
  std::unique_ptr<store::TreeStore> tree_store;
  std::unique_ptr<StoreRecorder> recorder;
  if (!args.store.empty()) {
    auto opened = store::TreeStore::open(args.store);
    if (!opened) {
      std::cerr << "sylva process: " << opened.error().describe() << "\n";
      return kExitFailure;
    }
    auto count = (*opened)->payload_count();
    if (!count || *count > 0) {
      std::cerr << "sylva process: " << (*opened)->path()
                << ": the store already holds a mission; give an empty --store folder\n";
      return kExitUsage;
    }
    tree_store = std::move(*opened);
    recorder = std::make_unique<StoreRecorder>(*tree_store, mission);
  }
  const auto start = std::chrono::steady_clock::now();
  Point3d output_offset_m{};
  if (!args.recording.empty()) {
    // Progress on a terminal only; a log gets the summary lines below.
    const bool tty = isatty(STDERR_FILENO) != 0;
    auto report =
        process_recording(args.recording, mission, [tty](std::uint64_t messages, std::uint64_t) {
          if (tty)
            std::fprintf(stderr, "\r  %llu messages", static_cast<unsigned long long>(messages));
        });
    if (tty) std::fprintf(stderr, "\n");
    if (!report) {
      std::cerr << "sylva process: " << report.error().describe() << "\n";
      return kExitFailure;
    }
    std::printf(
        "sylva process: %s: %llu packets (%llu bad, %llu lost), %llu scans, %llu odometry, %llu "
        "pose-graph updates\n",
        args.recording.c_str(), static_cast<unsigned long long>(report->packets),
        static_cast<unsigned long long>(report->bad_packets),
        static_cast<unsigned long long>(report->lost_packets),
        static_cast<unsigned long long>(report->scans),
        static_cast<unsigned long long>(report->odometry),
        static_cast<unsigned long long>(report->pose_graph_updates));
    if (report->truncated) {
      std::printf("sylva process: warning: the recording is %s; processed everything before it\n",
                  report->truncation.c_str());
    }
  } else {
    auto report = process_cloud(args.cloud, args.trajectory, *config, mission);
    if (!report) {
      std::cerr << "sylva process: " << report.error().describe() << "\n";
      return kExitFailure;
    }
    std::printf(
        "sylva process: %s (%s): %llu points (%llu non-finite dropped), offset (%.1f, %.1f, %.1f), "
        "%llu payloads\n",
        args.cloud.c_str(), report->format.c_str(), static_cast<unsigned long long>(report->points),
        static_cast<unsigned long long>(report->non_finite), report->offset_m.x_m,
        report->offset_m.y_m, report->offset_m.z_m,
        static_cast<unsigned long long>(report->payloads));
    output_offset_m = report->offset_m;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (auto s = mission.write_timings(args.out); !s) {
    std::cerr << "sylva process: " << s.error().describe() << "\n";
    return kExitFailure;
  }
  if (recorder) {
    if (auto s = recorder->finish(output_offset_m, options.reconstruct_all_at_end); !s) {
      std::cerr << "sylva process: " << s.error().describe() << "\n";
      return kExitFailure;
    }
    std::printf("sylva process: tree store %s: %llu payloads stored durably, %llu failed\n",
                tree_store->path().c_str(), static_cast<unsigned long long>(recorder->appended()),
                static_cast<unsigned long long>(recorder->failures()));
  }
  ExportOptions export_options;
  export_options.clouds = config->drivers.output.export_clouds && !args.no_clouds;
  const exports::Marteloscope model =
      build_marteloscope(mission_state(mission, output_offset_m), *config, export_options);
  std::vector<std::string> written;
  if (auto s = write_exports(model, args.out, &written); !s) {
    std::cerr << "sylva process: exports: " << s.error().describe() << "\n";
    return kExitFailure;
  }
  print_summary(mission, seconds);
  if (!args.cloud.empty() && mission.counters().clusters == 0) {
    const SegmentationConfig& seg = config->method.segmentation;
    std::printf(
        "  no stem found in %s: no height band held a cylinder of at least "
        "segmentation.min_cluster_points = %d points, each core point with "
        "segmentation.dbscan_min_points = %d neighbours within dbscan_eps_m = %.2f m. The "
        "defaults suit payloads integrated over 20 m of walk at 1 cm voxels; a sparser "
        "cloud (a few points per 10 cm of stem) needs the sparse-cloud preset: --config "
        "config/sparse_cloud.toml (docs/SEGMENTATION.md, \"Sparse clouds\")\n",
        args.cloud.c_str(), seg.min_cluster_points, seg.dbscan_min_points, seg.dbscan_eps_m);
  }
  std::string names = "timings.json";
  for (const std::string& w : written) names += ", " + w;
  std::printf("  wrote %s/{%s}\n", args.out.c_str(), names.c_str());
  return kExitOk;
}

void add_process_command(CLI::App& app, CliState& state) {
  auto* cmd = app.add_subcommand(
      "process",
      "Process a recording (MCAP) or a registered point cloud offline into a tree list:\n"
      "trees.csv, stem_curve.csv, terrain.csv and timings.json in --out");
  static ProcessArgs args;
  cmd->add_option("--recording", args.recording, "recording from `sylva simulate` or `sylva run`");
  cmd->add_option("--cloud", args.cloud, "registered cloud (LAS, PLY, PCD, XYZ)");
  cmd->add_option(
      "--trajectory", args.trajectory,
      "TUM trajectory of --cloud (same frame); without it the cloud is one static scan");
  cmd->add_option("--out", args.out, "output folder")->required();
  cmd->add_option("--config", args.config, "configuration file (default: the embedded one)");
  cmd->add_flag(
      "--no-realign", args.no_realign,
      "ignore pose-graph updates in the Tree Manager (the paper's loop-closure ablation)");
  cmd->add_flag("--odometry-only", args.odometry_only,
                "ignore the recording's pose graph: place everything with the drifting odometry");
  cmd->add_flag("--reconstruct-all", args.reconstruct_all,
                "at the end, reconstruct every tree even without the coverage criteria (the "
                "default; kept for scripts)");
  cmd->add_flag("--covered-only", args.covered_only,
                "reconstruct only trees that met the coverage criteria during the walk (the "
                "paper's behaviour); by default the rest are reconstructed at the end too, with "
                "their coverage angle in trees.csv");
  cmd->add_flag("--no-clouds", args.no_clouds,
                "skip trees.las, the segmented tree points (the largest export)");
  cmd->add_option("--store", args.store,
                  "also record every payload in a crash-safe tree store in this (empty) folder; "
                  "`sylva export --store` writes the exports from it");
  cmd->callback([&state] { state.exit_status = run_process(args); });
}

}  // namespace

SYLVA_REGISTER_COMMAND(20, add_process_command);

}  // namespace sylva::cli
