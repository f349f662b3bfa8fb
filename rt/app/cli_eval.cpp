// `sylva eval --truth DIR --result OUT [--out METRICS] [--match-radius-m 1.0] [--min-dbh-m 0.10]`:
// compares a `sylva process` result with the simulator's ground truth (docs/EVALUATION.md).
#include <iostream>

#include "rt/app/cli.hpp"
#include "rt/pipeline/evaluation.hpp"

namespace sylva::cli {
namespace {

// Bad content is the caller's input (2); a file that cannot be opened or written is I/O (1).
int status_of(const Error& error) {
  return error.code == ErrorCode::kParse || error.code == ErrorCode::kInvalidArgument
             ? kExitUsage
             : kExitFailure;
}

int run_eval(const std::string& truth_dir, const std::string& result_dir, std::string out_prefix,
             const eval::EvaluationOptions& options) {
  if (!(options.match_radius_m > 0.0) || !(options.min_dbh_m >= 0.0)) {
    std::cerr << "sylva eval: --match-radius-m must be > 0 and --min-dbh-m >= 0\n";
    return kExitUsage;
  }
  auto truth = eval::read_truth(truth_dir);
  if (!truth) {
    std::cerr << "sylva eval: truth: " << truth.error().describe() << "\n";
    return status_of(truth.error());
  }
  auto result = eval::read_result(result_dir);
  if (!result) {
    std::cerr << "sylva eval: result: " << result.error().describe() << "\n";
    return status_of(result.error());
  }
  auto report = eval::evaluate(*truth, *result, options);
  if (!report) {
    std::cerr << "sylva eval: " << report.error().describe() << "\n";
    return status_of(report.error());
  }
  if (out_prefix.empty()) out_prefix = result_dir + "/metrics";
  if (Status s = eval::write_report(*report, out_prefix); !s) {
    std::cerr << "sylva eval: " << s.error().describe() << "\n";
    return kExitFailure;
  }
  std::cout << eval::to_table(*report);
  std::cerr << "sylva eval: wrote " << out_prefix << ".json and " << out_prefix << ".md\n";
  return kExitOk;
}

void add_eval_command(CLI::App& app, CliState& state) {
  auto* cmd = app.add_subcommand(
      "eval",
      "Evaluate a result folder (sylva process) against a truth folder (sylva simulate): tree "
      "matching, recall/precision, DBH, stem-curve, height and terrain errors; writes METRICS.json "
      "and METRICS.md and prints a table");
  static std::string truth_dir;
  static std::string result_dir;
  static std::string out_prefix;
  static eval::EvaluationOptions options;
  cmd->add_option("--truth", truth_dir, "Truth folder: trees.csv, stem_curve.csv, dtm.csv")
      ->required();
  cmd->add_option("--result", result_dir, "Result folder: trees.csv, stem_curve.csv, terrain.csv")
      ->required();
  cmd->add_option("--out", out_prefix,
                  "Metrics path without extension (default RESULT/metrics): writes .json and .md");
  cmd->add_option("--match-radius-m", options.match_radius_m,
                  "XY radius within which a detection matches a true tree (m)")
      ->capture_default_str();
  cmd->add_option("--min-dbh-m", options.min_dbh_m,
                  "True trees with at least this DBH count for recall (m)")
      ->capture_default_str();
  static bool no_align = false;
  static bool whole_map = false;
  cmd->add_flag("--whole-map", whole_map,
                "Count detections beyond the plot too (by default only those inside the truth "
                "terrain's extent count)");
  cmd->add_flag("--no-align", no_align,
                "Compare in the result's own map frame (by default it is first aligned to the "
                "truth by the rigid XY motion of its matched trees)");
  cmd->callback([&state] {
    options.align_to_truth = !no_align;
    options.restrict_to_plot = !whole_map;
    state.exit_status = run_eval(truth_dir, result_dir, out_prefix, options);
  });
}

}  // namespace

SYLVA_REGISTER_COMMAND(70, add_eval_command);

}  // namespace sylva::cli
