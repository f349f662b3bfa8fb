// The paper's experiments as studies (`sylva study ...`): accuracy on the standard plots
// (Table 2), loop-closure realignment (Table 3), circle fitters (Table 4) and DBH error against
// coverage angle (Fig. 9).
//
// A study is a grid of runs: for every scenario and seed one simulation (reused when the study
// folder already holds one of the same scenario and seed), then one `sylva process` per variant
// (realignment off, another circle fitter, ...), each evaluated against the simulation's truth
// with the same functions `sylva eval` calls. Simulating and processing go through a StudyRunner
// (the CLI runs the sylva binary itself, so a study exercises exactly what a user runs); the
// evaluation, pooling, tables (JSON + Markdown) and plots (SVG) live here. Runs are sequential:
// each process run already uses the machine. Docs: docs/STUDIES.md.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/base/result.hpp"
#include "rt/pipeline/evaluation.hpp"

namespace sylva::study {

/// One matched tree with a DBH estimate: the points of the DBH scatter plot.
struct DbhPair {
  double true_dbh_m = 0.0;
  double est_dbh_m = 0.0;
  double coverage_deg = 0.0;  ///< NaN when the result has none
};

/// One `sylva process` configuration of a study.
struct Variant {
  std::string name;                       ///< short, file-name safe: "rht", "no-realign"
  std::string label;                      ///< for tables: "RHT", "w/o loop closures"
  std::vector<std::string> process_args;  ///< extra arguments to `sylva process`
  /// The run's folder name under OUT/runs ("" = `name`). Variants of different studies that run
  /// the very same processing share a folder, so `--reuse-runs` computes them once.
  std::string folder;
};

/// One evaluated run: a scenario, a seed and a variant.
struct PlotRun {
  std::string scenario;
  std::int64_t seed = 0;
  std::string variant;
  std::string sim_dir;
  std::string result_dir;
  eval::EvaluationReport report;
  std::vector<DbhPair> pairs;
  double reconstruction_ms = 0.0;     ///< sum over payloads (timings.json)
  std::uint64_t reconstructions = 0;  ///< sum over payloads (timings.json)
};

/// Runs `sylva ARGS...` with its output going to `log_path`; returns the exit status.
using RunFn = std::function<int(const std::vector<std::string>& args, const std::string& log_path)>;

struct StudyOptions {
  std::vector<std::string> scenarios;
  std::vector<std::int64_t> seeds;
  std::string out_dir;
  std::string config;        ///< base configuration file for `sylva process` ("" = embedded)
  double duration_s = -1.0;  ///< `sylva simulate --duration-s` (< 0: the whole walk)
  bool resimulate = false;   ///< simulate even when a matching simulation exists
  /// Keep a run's result when its folder holds one made with the same arguments (resuming an
  /// interrupted study; the results are stale if the binary changed since).
  bool reuse_runs = false;
  eval::EvaluationOptions evaluation;
};

/// Progress lines ("study accuracy: [2/9] conifer seed 2: process").
using StudyProgressFn = std::function<void(const std::string&)>;

/// Simulates (or reuses) every scenario x seed and processes and evaluates each with every
/// variant, in that order. Fails on the first step that fails, naming it and its log file.
Result<std::vector<PlotRun>> run_grid(const std::string& study_name, const StudyOptions& options,
                                      const std::vector<Variant>& variants, const RunFn& run,
                                      const StudyProgressFn& progress);

/// Error statistics of the union of the error sets behind `parts` (exact: pooled sums).
eval::ErrorStats pool(const std::vector<eval::ErrorStats>& parts);

/// The four studies' outputs: each writes OUT/<name>.json, OUT/<name>.md and OUT/<name>*.svg from
/// the runs of run_grid() and returns the Markdown.
Result<std::string> write_accuracy(const std::vector<PlotRun>& runs, const StudyOptions& options);
Result<std::string> write_loop_closure(const std::vector<PlotRun>& runs,
                                       const std::vector<Variant>& variants,
                                       const StudyOptions& options);
Result<std::string> write_fitters(const std::vector<PlotRun>& runs,
                                  const std::vector<Variant>& variants,
                                  const StudyOptions& options);
Result<std::string> write_coverage(const std::vector<PlotRun>& runs, const StudyOptions& options);

/// The variants of the loop-closure study: with realignment, without it, and odometry only.
std::vector<Variant> loop_closure_variants();
/// The variants of the fitter study; each writes its configuration (the base with the fitter
/// replaced) into `out_dir`. `base` is the base configuration file ("" = embedded default).
Result<std::vector<Variant>> fitter_variants(const std::string& base, const std::string& out_dir);

/// SVG of a scatter plot of estimated against true DBH (cm), one colour per series, with the
/// 1:1 line. Exposed for tests.
std::string dbh_scatter_svg(const std::vector<std::pair<std::string, std::vector<DbhPair>>>& series,
                            const std::string& title);
/// SVG of a grouped bar chart: `values[g][s]` is the bar of series s in group g (NaN: no bar).
std::string bar_chart_svg(const std::vector<std::string>& groups,
                          const std::vector<std::string>& series,
                          const std::vector<std::vector<double>>& values, const std::string& title,
                          const std::string& y_label);

}  // namespace sylva::study
