// `sylva study accuracy|loop-closure|fitters|coverage`: the paper's experiments, each one command
// writing a table (JSON + Markdown) and an SVG plot into --out (rt/pipeline/studies.hpp).
//
// Simulating and processing run this binary itself (`sylva simulate`, `sylva process`), one run
// after the other with a progress line each; their output goes to a log file beside each run.
// The evaluation is the one `sylva eval` runs, called in-process.
#include <cstdio>
#include <iostream>

#include "rt/app/cli.hpp"
#include "rt/pipeline/studies.hpp"

namespace sylva::cli {
namespace {

struct StudyArgs {
  std::vector<std::string> scenarios = {"conifer", "mixed", "deciduous"};
  std::vector<std::int64_t> seeds = {1, 2, 3};
  std::string out = "sylva-study";
  std::string config;
  double duration_s = -1.0;
  bool resimulate = false;
  bool reuse_runs = false;
  eval::EvaluationOptions evaluation;
};

enum class StudyKind { kAccuracy, kLoopClosure, kFitters, kCoverage };

int run_study(StudyKind kind, const StudyArgs& args) {
  const char* name = kind == StudyKind::kAccuracy      ? "accuracy"
                     : kind == StudyKind::kLoopClosure ? "loop-closure"
                     : kind == StudyKind::kFitters     ? "fitters"
                                                       : "coverage";
  if (!args.config.empty()) {
    if (auto config = load_config_or_default(args.config); !config) {
      std::cerr << "sylva study " << name << ": " << config.error().describe() << "\n";
      return kExitUsage;
    }
  }
  if (!(args.evaluation.match_radius_m > 0.0) || !(args.evaluation.min_dbh_m >= 0.0)) {
    std::cerr << "sylva study " << name << ": --match-radius-m must be > 0 and --min-dbh-m >= 0\n";
    return kExitUsage;
  }
  study::StudyOptions options;
  options.scenarios = args.scenarios;
  options.seeds = args.seeds;
  options.out_dir = args.out;
  options.config = args.config;
  options.duration_s = args.duration_s;
  options.resimulate = args.resimulate;
  options.reuse_runs = args.reuse_runs;
  options.evaluation = args.evaluation;

  std::vector<study::Variant> variants;
  switch (kind) {
    case StudyKind::kAccuracy:
      variants = {{"default", "default", {}, ""}};
      break;
    case StudyKind::kLoopClosure:
      variants = study::loop_closure_variants();
      break;
    case StudyKind::kFitters: {
      auto v = study::fitter_variants(args.config, args.out + "/configs");
      if (!v) {
        std::cerr << "sylva study " << name << ": " << v.error().describe() << "\n";
        return kExitFailure;
      }
      variants = std::move(*v);
      break;
    }
    case StudyKind::kCoverage:
      variants = {{"reconstruct-all", "reconstruct all", {"--reconstruct-all"}, ""}};
      break;
  }
  const auto progress = [](const std::string& line) {
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
  };
  auto runs = study::run_grid(name, options, variants, run_self, progress);
  if (!runs) {
    std::cerr << "sylva study " << name << ": " << runs.error().describe() << "\n";
    return kExitFailure;
  }
  Result<std::string> markdown = std::string();
  switch (kind) {
    case StudyKind::kAccuracy:
      markdown = study::write_accuracy(*runs, options);
      break;
    case StudyKind::kLoopClosure:
      markdown = study::write_loop_closure(*runs, variants, options);
      break;
    case StudyKind::kFitters:
      markdown = study::write_fitters(*runs, variants, options);
      break;
    case StudyKind::kCoverage:
      markdown = study::write_coverage(*runs, options);
      break;
  }
  if (!markdown) {
    std::cerr << "sylva study " << name << ": " << markdown.error().describe() << "\n";
    return kExitFailure;
  }
  std::string file = name;
  if (kind == StudyKind::kLoopClosure) file = "loop_closure";
  std::printf("\n%s\nsylva study %s: wrote %s/%s.json, %s/%s.md and the SVG plot\n",
              markdown->c_str(), name, args.out.c_str(), file.c_str(), args.out.c_str(),
              file.c_str());
  return kExitOk;
}

void add_study_options(CLI::App* cmd, StudyArgs& args, const char* default_out) {
  args.out = default_out;
  cmd->add_option("--scenarios", args.scenarios,
                  "comma-separated scenarios (default: conifer,mixed,deciduous)")
      ->delimiter(',');
  cmd->add_option("--seeds", args.seeds, "comma-separated seeds (default: 1,2,3)")
      ->delimiter(',')
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--out", args.out,
                  "study folder: simulations (reused when scenario and seed match), runs, tables "
                  "and plots")
      ->capture_default_str();
  cmd->add_option("--config", args.config,
                  "configuration for `sylva process` (default: the embedded one)");
  cmd->add_option("--duration-s", args.duration_s,
                  "simulate only this many seconds of each walk (default: the whole walk)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--resimulate", args.resimulate,
                "simulate again even when the folder holds a matching simulation");
  cmd->add_flag("--reuse-runs", args.reuse_runs,
                "keep results already in the folder that were made with the same arguments "
                "(resume an interrupted study; stale if the binary changed)");
  cmd->add_option("--match-radius-m", args.evaluation.match_radius_m,
                  "XY radius within which a detection matches a true tree (m)")
      ->capture_default_str();
  cmd->add_option("--min-dbh-m", args.evaluation.min_dbh_m,
                  "true trees with at least this DBH count (m)")
      ->capture_default_str();
}

void add_study_command(CLI::App& app, CliState& state) {
  auto* study = app.add_subcommand(
      "study",
      "The paper's experiments on simulated plots, each writing a table (JSON + Markdown) and an\n"
      "SVG plot: accuracy (Table 2), loop-closure (Table 3), fitters (Table 4), coverage (Fig. 9)");
  study->require_subcommand(1);
  struct Entry {
    const char* name;
    const char* help;
    StudyKind kind;
    const char* out;
  };
  static const Entry entries[] = {
      {"accuracy",
       "Recall, precision, DBH, stem-curve, height and terrain errors per plot and seed, beside "
       "the paper's Table 2 and the issue's targets; DBH scatter plot",
       StudyKind::kAccuracy, "sylva-study"},
      {"loop-closure",
       "With and without loop-closure realignment, and odometry only (the paper's Table 3)",
       StudyKind::kLoopClosure, "sylva-study"},
      {"fitters", "Circle fitters RHT, RANSAC*, RANSAC, Hough (the paper's Table 4)",
       StudyKind::kFitters, "sylva-study"},
      {"coverage", "DBH error against coverage angle in 20-degree buckets (the paper's Fig. 9)",
       StudyKind::kCoverage, "sylva-study"},
  };
  static StudyArgs args[4];
  for (std::size_t i = 0; i < 4; ++i) {
    const Entry& e = entries[i];
    auto* cmd = study->add_subcommand(e.name, e.help);
    add_study_options(cmd, args[i], e.out);
    cmd->callback([&state, i] { state.exit_status = run_study(entries[i].kind, args[i]); });
  }
}

}  // namespace

SYLVA_REGISTER_COMMAND(75, add_study_command);

}  // namespace sylva::cli
