// `sylva demo`: the main job on the built-in simulated forest.
//
// Runs the three real steps one after the other, each as its own `sylva` subcommand (the same
// binary, so the demo exercises exactly what a user runs): `simulate` builds the `mixed`
// scenario (the paper's mixed plot: 50 m x 50 m, 70 trees) and records a walk through it,
// `process` runs the whole method on the recording and writes the exports, `eval` compares the
// tree list with the simulator's truth and prints the accuracy table, and `report` writes the
// HTML report with the DBH scatter against the truth.
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "rt/app/cli.hpp"
#include "rt/thread_setup.hpp"

namespace sylva::cli {
namespace {

struct DemoArgs {
  std::string scenario = "mixed";
  std::string out = "sylva-demo";
  std::string config;
  std::int64_t seed = 1;
};

/// Runs this binary with `args`, showing the command first; returns its exit status.
int run_shown(const std::vector<std::string>& args) {
  std::string shown = "sylva";
  for (const std::string& a : args) shown += " " + a;
  std::printf("\n$ %s\n", shown.c_str());
  return run_self(args);
}

int run_demo(const DemoArgs& args) {
  auto config = load_config_or_default(args.config);
  if (!config) {
    std::cerr << "sylva demo: " << config.error().describe() << "\n";
    return kExitUsage;
  }
  if (auto s = rt::configure_allocator(config->runtime.memory.malloc_mmap_threshold_kb); !s) {
    std::cerr << "sylva demo: warning: " << s.error().message << "\n";
  }
  std::printf("sylva demo: the '%s' scenario, seed %lld, into %s/\n", args.scenario.c_str(),
              static_cast<long long>(args.seed), args.out.c_str());
  const std::string sim_dir = args.out + "/simulation";
  const std::string result_dir = args.out + "/result";
  std::vector<std::string> config_args;
  if (!args.config.empty()) config_args = {"--config", args.config};

  std::vector<std::string> simulate = {
      "simulate", "--scenario", args.scenario, "--seed", std::to_string(args.seed),
      "--out",    sim_dir};
  if (int s = run_shown(simulate); s != kExitOk) return s;
  std::vector<std::string> process = {"process", "--recording", sim_dir + "/recording.mcap",
                                      "--out", result_dir};
  process.insert(process.end(), config_args.begin(), config_args.end());
  if (int s = run_shown(process); s != kExitOk) return s;
  std::vector<std::string> eval = {"eval",     "--truth", sim_dir + "/truth",   "--result",
                                   result_dir, "--out",   args.out + "/metrics"};
  if (int s = run_shown(eval); s != kExitOk) return s;
  std::vector<std::string> report = {"report",           result_dir,  "--truth",
                                     sim_dir + "/truth", "--metrics", args.out + "/metrics"};
  if (int s = run_self(report); s != kExitOk) return s;
  std::printf(
      "\nsylva demo: done. Tree list: %s/trees.csv; accuracy: %s/metrics.md; report: "
      "%s/report.html; GIS: %s/marteloscope.gpkg\n",
      result_dir.c_str(), args.out.c_str(), result_dir.c_str(), result_dir.c_str());
  return kExitOk;
}

void add_demo_command(CLI::App& app, CliState& state) {
  auto* demo = app.add_subcommand(
      "demo",
      "Run the main job on the built-in simulated forest: simulate the 'mixed' plot, process the\n"
      "recording into a tree list, and print its accuracy against the simulator's truth");
  static DemoArgs args;
  demo->add_option("--scenario", args.scenario, "scenario (default: mixed)");
  demo->add_option("--seed", args.seed, "scenario seed (default: 1)");
  demo->add_option("--out", args.out, "output folder (default: ./sylva-demo)");
  demo->add_option("--config", args.config,
                   "configuration file (default: the embedded config/sylva.toml)");
  demo->callback([&state] { state.exit_status = run_demo(args); });
}

}  // namespace

SYLVA_REGISTER_COMMAND(0, add_demo_command);

}  // namespace sylva::cli
