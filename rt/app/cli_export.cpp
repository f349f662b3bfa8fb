// `sylva export --store DIR --out OUT`: the marteloscope exports from a tree store (the mission
// rebuilt from it, rt/pipeline/store_replay.hpp); `sylva report OUT`: the HTML report of a result
// folder (rt/pipeline/report.hpp).
#include <cstdio>
#include <iostream>

#include "rt/app/cli.hpp"
#include "rt/pipeline/marteloscope_adapter.hpp"
#include "rt/pipeline/report.hpp"
#include "rt/pipeline/store_replay.hpp"

namespace sylva::cli {
namespace {

struct ExportArgs {
  std::string store;
  std::string out;
  std::string config;
  bool no_clouds = false;
};

int run_export(const ExportArgs& args) {
  auto config = load_config_or_default(args.config);
  if (!config) {
    std::cerr << "sylva export: " << config.error().describe() << "\n";
    return kExitUsage;
  }
  ReplayedMission mission;
  if (auto s = mission.rebuild_from(args.store, *config); !s) {
    std::cerr << "sylva export: " << s.error().describe() << "\n";
    return kExitFailure;
  }
  ExportOptions options;
  options.clouds = config->drivers.output.export_clouds && !args.no_clouds;
  const exports::Marteloscope model = build_marteloscope(mission.state(), *config, options);
  std::vector<std::string> written;
  if (auto s = write_exports(model, args.out, &written); !s) {
    std::cerr << "sylva export: " << s.error().describe() << "\n";
    return kExitFailure;
  }
  std::size_t reconstructed = 0;
  for (const auto& t : model.trees) reconstructed += t.reconstructed ? 1 : 0;
  std::printf(
      "sylva export: %s: %llu payloads, %llu clusters (%llu without pose), %zu trees (%zu "
      "reconstructed)\n",
      args.store.c_str(), static_cast<unsigned long long>(mission.payloads()),
      static_cast<unsigned long long>(mission.trees().stats().clusters_added),
      static_cast<unsigned long long>(mission.clusters_rejected()), model.trees.size(),
      reconstructed);
  std::string names;
  for (const std::string& w : written) names += (names.empty() ? "" : ", ") + w;
  std::printf("  wrote %s/{%s}\n", args.out.c_str(), names.c_str());
  return kExitOk;
}

void add_export_command(CLI::App& app, CliState& state) {
  auto* cmd = app.add_subcommand(
      "export",
      "Write the marteloscope exports (trees.csv, marteloscope.gpkg, trees.las, stems/crowns/\n"
      "terrain.ply, dtm.tif) from a tree store (sylva process --store, the daemon's state)");
  static ExportArgs args;
  cmd->add_option("--store", args.store, "tree store folder")->required();
  cmd->add_option("--out", args.out, "output folder")->required();
  cmd->add_option("--config", args.config, "configuration file (default: the embedded one)");
  cmd->add_flag("--no-clouds", args.no_clouds, "skip trees.las (the segmented tree points)");
  cmd->callback([&state] { state.exit_status = run_export(args); });
}

void add_report_command(CLI::App& app, CliState& state) {
  auto* cmd = app.add_subcommand(
      "report",
      "Write OUT/report.html: plot map, DBH and height histograms, the tree table, and with\n"
      "--truth the DBH scatter against it; one self-contained file");
  static std::string out;
  static ReportOptions options;
  cmd->add_option("out", out, "result folder (sylva process / sylva export)")->required();
  cmd->add_option("--truth", options.truth_dir, "truth folder (sylva simulate): DBH scatter");
  cmd->add_option("--metrics", options.metrics_prefix,
                  "metrics prefix from `sylva eval --out` (default OUT/metrics): its .md is shown");
  cmd->callback([&state] {
    if (auto s = write_html_report(out, options); !s) {
      std::cerr << "sylva report: " << s.error().describe() << "\n";
      state.exit_status = kExitFailure;
      return;
    }
    std::printf("sylva report: wrote %s/report.html\n", out.c_str());
    state.exit_status = kExitOk;
  });
}

}  // namespace

SYLVA_REGISTER_COMMAND(25, add_export_command);
SYLVA_REGISTER_COMMAND(75, add_report_command);

}  // namespace sylva::cli
