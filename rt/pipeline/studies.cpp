// The paper's studies: the run grid (simulate or reuse, process per variant, evaluate), pooling
// of error statistics over runs, and the tables and SVG plots of the four studies.
#include "rt/pipeline/studies.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "rt/pipeline/config_loader.hpp"

namespace sylva::study {
namespace {

namespace fs = std::filesystem;
using eval::ErrorStats;
using eval::EvaluationReport;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Returns the error of a failed Status or Result from the enclosing function.
#define STUDY_TRY(expr)                      \
  do {                                       \
    if (auto sylva_s_ = (expr); !sylva_s_) { \
      return sylva_s_.error();               \
    }                                        \
  } while (false)

std::optional<std::string> read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

Status write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return fail(ErrorCode::kIo, path + ": cannot open for writing");
  out << text;
  out.close();
  if (!out) return fail(ErrorCode::kIo, path + ": write failed");
  return {};
}

Status make_dirs(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return fail(ErrorCode::kIo, dir + ": cannot create the folder: " + ec.message());
  return {};
}

bool exists(const std::string& path) {
  std::error_code ec;
  return fs::exists(path, ec);
}

// A number with `precision` decimals, "–" for NaN (tables).
std::string num(double v, int precision) {
  if (!std::isfinite(v)) return "–";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", precision, v);
  return buf;
}

// A JSON number, null for NaN.
std::string jnum(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string jstr(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') {
      out += "&lt;";
    } else if (c == '>') {
      out += "&gt;";
    } else if (c == '&') {
      out += "&amp;";
    } else {
      out += c;
    }
  }
  return out;
}

// Sums "key": value over timings.json (the per-payload entries).
double sum_json_key(const std::string& text, const std::string& key) {
  const std::string needle = "\"" + key + "\": ";
  double sum = 0.0;
  for (std::size_t at = text.find(needle); at != std::string::npos;
       at = text.find(needle, at + needle.size())) {
    sum += std::strtod(text.c_str() + at + needle.size(), nullptr);
  }
  return sum;
}

std::vector<DbhPair> dbh_pairs(const eval::TreeSet& truth, const eval::TreeSet& result,
                               const eval::EvaluationOptions& options) {
  std::vector<eval::PointXY> det, tru;
  for (const eval::ResultTree& d : result.result_trees) det.push_back({d.x_m, d.y_m});
  for (const eval::TruthTree& t : truth.truth_trees) tru.push_back({t.x_m, t.y_m});
  const eval::Matching m = eval::match_nearest_pairs(det, tru, options.match_radius_m);
  std::vector<DbhPair> pairs;
  for (std::size_t d = 0; d < det.size(); ++d) {
    const long ti = m.truth_of_detection[d];
    if (ti < 0) continue;
    const eval::TruthTree& t = truth.truth_trees[static_cast<std::size_t>(ti)];
    const eval::ResultTree& r = result.result_trees[d];
    if (t.dbh_m < options.min_dbh_m || !std::isfinite(r.dbh_m)) continue;
    pairs.push_back({t.dbh_m, r.dbh_m, r.coverage_deg});
  }
  return pairs;
}

// ---- Pooled summaries -------------------------------------------------------------------------

struct Summary {
  std::size_t runs = 0;
  std::size_t true_trees_eval = 0;
  std::size_t detections = 0;
  std::size_t tp = 0;
  std::size_t matched_small = 0;
  double recall = kNaN;
  double precision = kNaN;
  ErrorStats dbh;
  ErrorStats curve_diameter;
  ErrorStats curve_centre;
  ErrorStats curve_centre_shape;  ///< each tree's mean offset taken out
  std::size_t height_n = 0;
  double mean_stem_height_m = kNaN;
  double mean_truth_height_m = kNaN;
  double mean_truth_curve_top_m = kNaN;
  ErrorStats terrain;
  double reconstruction_ms = 0.0;
  std::uint64_t reconstructions = 0;
};

template <typename Pred>
Summary summarize(const std::vector<PlotRun>& runs, Pred keep) {
  Summary s;
  std::vector<ErrorStats> dbh, cd, cc, cs, terrain;
  double stem = 0.0, truth_h = 0.0, top = 0.0;
  std::size_t top_n = 0;
  for (const PlotRun& r : runs) {
    if (!keep(r)) continue;
    const EvaluationReport& e = r.report;
    ++s.runs;
    s.true_trees_eval += e.true_trees_eval;
    s.detections += e.detections;
    s.tp += e.tp;
    s.matched_small += e.matched_small;
    dbh.push_back(e.dbh.abs_m);
    cd.push_back(e.curve.diameter_m);
    cc.push_back(e.curve.centre_m);
    cs.push_back(e.curve.centre_shape_m);
    terrain.push_back(e.terrain_m);
    if (e.height_n > 0) {
      const double n = static_cast<double>(e.height_n);
      s.height_n += e.height_n;
      stem += n * e.mean_stem_height_m;
      truth_h += n * e.mean_truth_height_m;
      if (std::isfinite(e.mean_truth_curve_top_m)) {
        top += n * e.mean_truth_curve_top_m;
        top_n += e.height_n;
      }
    }
    s.reconstruction_ms += r.reconstruction_ms;
    s.reconstructions += r.reconstructions;
  }
  if (s.true_trees_eval > 0)
    s.recall = static_cast<double>(s.tp) / static_cast<double>(s.true_trees_eval);
  if (s.detections > 0)
    s.precision = static_cast<double>(s.tp + s.matched_small) / static_cast<double>(s.detections);
  s.dbh = pool(dbh);
  s.curve_diameter = pool(cd);
  s.curve_centre = pool(cc);
  s.curve_centre_shape = pool(cs);
  s.terrain = pool(terrain);
  if (s.height_n > 0) {
    s.mean_stem_height_m = stem / static_cast<double>(s.height_n);
    s.mean_truth_height_m = truth_h / static_cast<double>(s.height_n);
  }
  if (top_n > 0) s.mean_truth_curve_top_m = top / static_cast<double>(top_n);
  return s;
}

std::string summary_json(const Summary& s) {
  std::ostringstream o;
  o << "{\"runs\": " << s.runs << ", \"true_trees_eval\": " << s.true_trees_eval
    << ", \"detections\": " << s.detections << ", \"tp\": " << s.tp
    << ", \"recall\": " << jnum(s.recall) << ", \"precision\": " << jnum(s.precision)
    << ", \"dbh_n\": " << s.dbh.n << ", \"dbh_rmse_m\": " << jnum(s.dbh.rmse)
    << ", \"dbh_bias_m\": " << jnum(s.dbh.bias) << ", \"dbh_std_m\": " << jnum(s.dbh.std)
    << ", \"curve_diameter_rmse_m\": " << jnum(s.curve_diameter.rmse)
    << ", \"curve_centre_rmse_m\": " << jnum(s.curve_centre.rmse)
    << ", \"curve_centre_shape_rmse_m\": " << jnum(s.curve_centre_shape.rmse)
    << ", \"mean_stem_height_m\": " << jnum(s.mean_stem_height_m)
    << ", \"mean_truth_height_m\": " << jnum(s.mean_truth_height_m)
    << ", \"mean_truth_curve_top_m\": " << jnum(s.mean_truth_curve_top_m)
    << ", \"terrain_rmse_m\": " << jnum(s.terrain.rmse)
    << ", \"reconstruction_ms\": " << jnum(s.reconstruction_ms)
    << ", \"reconstructions\": " << s.reconstructions << "}";
  return o.str();
}

std::vector<std::string> unique_scenarios(const std::vector<PlotRun>& runs) {
  std::vector<std::string> out;
  for (const PlotRun& r : runs) {
    if (std::find(out.begin(), out.end(), r.scenario) == out.end()) out.push_back(r.scenario);
  }
  return out;
}

// Mean of the finite values (the paper's "All" column is the plain mean over its plots).
double mean_finite(const std::vector<double>& v) {
  double sum = 0.0;
  std::size_t n = 0;
  for (double x : v) {
    if (std::isfinite(x)) {
      sum += x;
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : kNaN;
}

// ---- The paper's figures ----------------------------------------------------------------------

// Table 2 of the paper, per plot (conifer, mixed, deciduous) and "All" (their mean).
struct PaperPlot {
  const char* scenario;
  double recall_pct, dbh_rmse_cm, dbh_bias_cm, dbh_std_cm, stem_diameter_cm, stem_centre_cm,
      mean_height_m, tls_height_m;
};
constexpr std::array<PaperPlot, 4> kPaperTable2{{
    {"conifer", 98.3, 1.18, 0.02, 1.17, 2.91, 5.78, 8.36, 17.16},
    {"mixed", 98.6, 2.22, 0.34, 2.18, 3.14, 9.56, 6.30, 15.22},
    {"deciduous", 97.4, 2.38, 2.05, 1.04, 3.12, 14.88, 3.30, 5.94},
    {"All", 98.1, 1.93, 0.65, 1.81, 3.02, 8.05, 6.12, 10.22},
}};

const PaperPlot* paper_plot(const std::string& scenario) {
  for (const PaperPlot& p : kPaperTable2) {
    if (scenario == p.scenario) return &p;
  }
  return nullptr;
}

// Table 4 of the paper: DBH RMSE (cm) per fitter on conifer / deciduous / mixed / all, time (ms).
struct PaperFitter {
  const char* name;
  double conifer_cm, deciduous_cm, mixed_cm, all_cm, time_ms;
};
constexpr std::array<PaperFitter, 4> kPaperTable4{{
    {"hough", 8.43, 12.45, 5.22, 7.68, 115},
    {"ransac", 5.81, 3.48, 2.69, 4.27, 247},
    {"ransac_density", 2.78, 3.88, 2.67, 3.26, 275},
    {"rht", 1.18, 2.38, 2.22, 1.93, 191},
}};

const PaperFitter* paper_fitter(const std::string& name) {
  for (const PaperFitter& p : kPaperTable4) {
    if (name == p.name) return &p;
  }
  return nullptr;
}

double paper_fitter_plot(const PaperFitter& f, const std::string& scenario) {
  if (scenario == "conifer") return f.conifer_cm;
  if (scenario == "deciduous") return f.deciduous_cm;
  if (scenario == "mixed") return f.mixed_cm;
  return kNaN;
}

std::string scenario_list(const StudyOptions& o) {
  std::string s;
  for (const std::string& sc : o.scenarios) {
    if (!s.empty()) s += ',';
    s += sc;
  }
  return s;
}

std::string seed_list(const StudyOptions& o) {
  std::string s;
  for (std::int64_t seed : o.seeds) {
    if (!s.empty()) s += ',';
    s += std::to_string(seed);
  }
  return s;
}

std::string runs_json(const std::vector<PlotRun>& runs) {
  std::ostringstream o;
  o << "[";
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const PlotRun& r = runs[i];
    const Summary s = summarize(runs, [&r](const PlotRun& x) { return &x == &r; });
    o << (i ? ",\n    " : "\n    ") << "{\"scenario\": " << jstr(r.scenario)
      << ", \"seed\": " << r.seed << ", \"variant\": " << jstr(r.variant)
      << ", \"result_dir\": " << jstr(r.result_dir) << ", \"metrics\": " << summary_json(s) << "}";
  }
  o << "\n  ]";
  return o.str();
}

std::string cm(double m, int precision = 2) { return num(100.0 * m, precision); }
std::string pct(double f) { return num(100.0 * f, 1); }
const char* met(bool ok) { return ok ? "met" : "**not met**"; }

Result<std::string> finish_study(const StudyOptions& options, const std::string& name,
                                 const std::string& json, const std::string& markdown) {
  STUDY_TRY(write_text(options.out_dir + "/" + name + ".json", json));
  STUDY_TRY(write_text(options.out_dir + "/" + name + ".md", markdown));
  return markdown;
}

// "Nice" tick step for an axis from 0 to `max`.
double tick_step(double max) {
  if (!(max > 0.0)) return 1.0;
  const double raw = max / 5.0;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double f : {1.0, 2.0, 5.0}) {
    if (f * p >= raw) return f * p;
  }
  return 10.0 * p;
}

constexpr std::array<const char*, 8> kColours{"#1b9e77", "#d95f02", "#7570b3", "#e7298a",
                                              "#66a61e", "#e6ab02", "#a6761d", "#666666"};

}  // namespace

// ---- Pooling ----------------------------------------------------------------------------------

ErrorStats pool(const std::vector<ErrorStats>& parts) {
  double n = 0.0, sum = 0.0, sum_sq = 0.0;
  std::size_t count = 0;
  for (const ErrorStats& p : parts) {
    if (p.n == 0) continue;
    const double k = static_cast<double>(p.n);
    count += p.n;
    n += k;
    sum += k * p.bias;
    sum_sq += k * p.rmse * p.rmse;
  }
  ErrorStats s;
  s.n = count;
  if (count == 0) {
    s.rmse = s.bias = s.std = kNaN;
    return s;
  }
  s.rmse = std::sqrt(sum_sq / n);
  s.bias = sum / n;
  s.std = std::sqrt(std::max(0.0, sum_sq / n - s.bias * s.bias));
  return s;
}

// ---- The run grid -----------------------------------------------------------------------------

Result<std::vector<PlotRun>> run_grid(const std::string& study_name, const StudyOptions& options,
                                      const std::vector<Variant>& variants, const RunFn& run,
                                      const StudyProgressFn& progress) {
  if (options.scenarios.empty() || options.seeds.empty() || variants.empty()) {
    return fail(ErrorCode::kInvalidArgument,
                "study " + study_name + ": needs at least one scenario, seed and variant");
  }
  STUDY_TRY(make_dirs(options.out_dir));
  const std::size_t total = options.scenarios.size() * options.seeds.size();
  std::size_t index = 0;
  std::vector<PlotRun> runs;
  for (const std::string& scenario : options.scenarios) {
    for (std::int64_t seed : options.seeds) {
      ++index;
      const std::string tag = scenario + " seed " + std::to_string(seed);
      const std::string step = "study " + study_name + ": [" + std::to_string(index) + "/" +
                               std::to_string(total) + "] " + tag + ": ";
      const std::string sim_dir =
          options.out_dir + "/sim/" + scenario + "-seed" + std::to_string(seed);
      STUDY_TRY(make_dirs(sim_dir));
      // The marker is written after a successful simulation: its content names what was simulated.
      const std::string marker_path = sim_dir + "/study_simulation.txt";
      const std::string marker = "scenario = " + scenario + "\nseed = " + std::to_string(seed) +
                                 "\nduration_s = " + num(options.duration_s, 3) + "\n";
      const bool reuse = !options.resimulate && read_text(marker_path) == marker &&
                         exists(sim_dir + "/recording.mcap") &&
                         exists(sim_dir + "/truth/trees.csv");
      if (reuse) {
        progress(step + "reusing the simulation in " + sim_dir);
      } else {
        std::error_code ec;
        fs::remove(marker_path, ec);
        progress(step + "simulate");
        std::vector<std::string> args = {"simulate",           "--scenario", scenario, "--seed",
                                         std::to_string(seed), "--out",      sim_dir};
        if (options.duration_s >= 0.0) {
          args.push_back("--duration-s");
          args.push_back(num(options.duration_s, 3));
        }
        const std::string log = sim_dir + "/simulate.log";
        if (const int status = run(args, log); status != 0) {
          return fail(ErrorCode::kIo, "study " + study_name + ": " + tag +
                                          ": sylva simulate failed with status " +
                                          std::to_string(status) + "; see " + log);
        }
        STUDY_TRY(write_text(marker_path, marker));
      }
      auto truth = eval::read_truth(sim_dir + "/truth");
      if (!truth) return fail(truth.error().code, "truth: " + truth.error().describe());
      for (const Variant& v : variants) {
        const std::string result_dir = options.out_dir + "/runs/" + scenario + "-seed" +
                                       std::to_string(seed) + "-" +
                                       (v.folder.empty() ? v.name : v.folder);
        STUDY_TRY(make_dirs(result_dir));
        std::vector<std::string> args = {"process", "--recording", sim_dir + "/recording.mcap",
                                         "--out", result_dir};
        const bool own_config = std::find(v.process_args.begin(), v.process_args.end(),
                                          "--config") != v.process_args.end();
        if (!options.config.empty() && !own_config) {
          args.push_back("--config");
          args.push_back(options.config);
        }
        args.insert(args.end(), v.process_args.begin(), v.process_args.end());
        const std::string log = result_dir + "/process.log";
        const std::string run_marker_path = result_dir + "/study_run.txt";
        std::string run_marker;
        for (const std::string& a : args) run_marker += a + "\n";
        if (options.reuse_runs && read_text(run_marker_path) == run_marker &&
            exists(result_dir + "/trees.csv")) {
          progress(step + "reusing the result in " + result_dir);
        } else {
          std::error_code ec;
          fs::remove(run_marker_path, ec);
          progress(step + "process (" + v.label + ")");
          if (const int status = run(args, log); status != 0) {
            return fail(ErrorCode::kIo, "study " + study_name + ": " + tag + " (" + v.label +
                                            "): sylva process failed with status " +
                                            std::to_string(status) + "; see " + log);
          }
          STUDY_TRY(write_text(run_marker_path, run_marker));
        }
        auto result = eval::read_result(result_dir);
        if (!result) return fail(result.error().code, "result: " + result.error().describe());
        auto report = eval::evaluate(*truth, *result, options.evaluation);
        if (!report) return report.error();
        STUDY_TRY(eval::write_report(*report, result_dir + "/metrics"));
        PlotRun r;
        r.scenario = scenario;
        r.seed = seed;
        r.variant = v.name;
        r.sim_dir = sim_dir;
        r.result_dir = result_dir;
        r.report = std::move(*report);
        r.pairs = dbh_pairs(*truth, *result, options.evaluation);
        if (auto timings = read_text(result_dir + "/timings.json")) {
          r.reconstruction_ms = sum_json_key(*timings, "reconstruction_ms");
          r.reconstructions = static_cast<std::uint64_t>(sum_json_key(*timings, "reconstructions"));
        }
        progress(step + v.label + ": recall " + pct(r.report.recall) + " %, DBH RMSE " +
                 cm(r.report.dbh.abs_m.rmse) + " cm over " + std::to_string(r.report.dbh.abs_m.n) +
                 " trees");
        runs.push_back(std::move(r));
      }
    }
  }
  return runs;
}

// ---- Variants ---------------------------------------------------------------------------------

std::vector<Variant> loop_closure_variants() {
  return {{"realign", "w/ loop closures (realigned)", {}, "default"},
          {"no-realign", "w/o loop closures (no realignment)", {"--no-realign"}, ""},
          {"odometry-only", "odometry only (no pose graph)", {"--odometry-only"}, ""}};
}

Result<std::vector<Variant>> fitter_variants(const std::string& base, const std::string& out_dir) {
  SylvaConfig config;
  if (!base.empty()) {
    auto loaded = load_config(base);
    if (!loaded) return loaded.error();
    config = *loaded;
  }
  STUDY_TRY(make_dirs(out_dir));
  struct Named {
    CircleFitterKind kind;
    const char* name;
    const char* label;
  };
  const std::array<Named, 4> fitters{
      {{CircleFitterKind::kRht, "rht", "RHT"},
       {CircleFitterKind::kRansacDensity, "ransac_density", "RANSAC*"},
       {CircleFitterKind::kRansac, "ransac", "RANSAC"},
       {CircleFitterKind::kHough, "hough", "Hough"}}};
  std::vector<Variant> variants;
  for (const Named& f : fitters) {
    config.method.reconstruction.fitter = f.kind;
    const std::string path = out_dir + "/config-" + f.name + ".toml";
    STUDY_TRY(write_text(path, format_config(config)));
    // RHT on the embedded configuration is the default run, shared with the other studies.
    if (base.empty() && f.kind == CircleFitterKind::kRht &&
        SylvaConfig{}.method.reconstruction.fitter == CircleFitterKind::kRht) {
      variants.push_back({f.name, f.label, {}, "default"});
    } else {
      variants.push_back({f.name, f.label, {"--config", path}, ""});
    }
  }
  return variants;
}

// ---- Accuracy (Table 2) -----------------------------------------------------------------------

Result<std::string> write_accuracy(const std::vector<PlotRun>& runs, const StudyOptions& options) {
  const std::vector<std::string> plots = unique_scenarios(runs);
  std::vector<Summary> per_plot;
  for (const std::string& p : plots)
    per_plot.push_back(summarize(runs, [&p](const PlotRun& r) { return r.scenario == p; }));
  auto all_of = [&per_plot](auto field) {
    std::vector<double> v;
    for (const Summary& s : per_plot) v.push_back(field(s));
    return mean_finite(v);
  };
  const double all_recall = all_of([](const Summary& s) { return s.recall; });
  const double all_precision = all_of([](const Summary& s) { return s.precision; });
  const double all_dbh = all_of([](const Summary& s) { return s.dbh.rmse; });
  const double all_bias = all_of([](const Summary& s) { return s.dbh.bias; });
  const double all_std = all_of([](const Summary& s) { return s.dbh.std; });
  const double all_cd = all_of([](const Summary& s) { return s.curve_diameter.rmse; });
  const double all_cc = all_of([](const Summary& s) { return s.curve_centre.rmse; });
  const double all_cs = all_of([](const Summary& s) { return s.curve_centre_shape.rmse; });
  const double all_h = all_of([](const Summary& s) { return s.mean_stem_height_m; });
  const double all_th = all_of([](const Summary& s) { return s.mean_truth_height_m; });
  const double all_terrain = all_of([](const Summary& s) { return s.terrain.rmse; });
  double worst_recall = kNaN, worst_precision = kNaN;
  for (const Summary& s : per_plot) {
    if (std::isfinite(s.recall) && !(worst_recall <= s.recall)) worst_recall = s.recall;
    if (std::isfinite(s.precision) && !(worst_precision <= s.precision))
      worst_precision = s.precision;
  }
  struct Target {
    std::string name, threshold, value;
    bool ok;
  };
  const std::vector<Target> targets{
      {"recall (worst plot)", ">= 99 %", pct(worst_recall) + " %", worst_recall >= 0.99},
      {"precision (worst plot)", ">= 98 %", pct(worst_precision) + " %", worst_precision >= 0.98},
      {"DBH RMSE (mean of plots)", "<= 1.0 cm", cm(all_dbh) + " cm", all_dbh <= 0.010},
      {"|DBH bias| (mean of plots)", "<= 0.3 cm", cm(std::abs(all_bias)) + " cm",
       std::abs(all_bias) <= 0.003},
      {"stem-curve diameter RMSE (mean of plots)", "<= 2 cm", cm(all_cd) + " cm", all_cd <= 0.02},
      {"stem-curve centre RMSE (mean of plots)", "<= 3 cm", cm(all_cc) + " cm", all_cc <= 0.03},
  };

  std::ostringstream md;
  md << "# Accuracy study (the paper's Table 2)\n\n"
     << "Scenarios " << scenario_list(options) << ", seeds " << seed_list(options)
     << "; per plot the runs of all seeds are pooled (every matched tree counts once); \"All\" is "
        "the mean of the plots, as in the paper. Trees with true DBH >= "
     << num(options.evaluation.min_dbh_m * 100.0, 0) << " cm count, match radius "
     << num(options.evaluation.match_radius_m, 2) << " m.\n\n";
  md << "## Ours beside the paper\n\n| | ";
  for (const std::string& p : plots) md << p << " (ours) | " << p << " (paper) | ";
  md << "All (ours) | All (paper) |\n|---|";
  for (std::size_t i = 0; i < plots.size(); ++i) md << "---:|---:|";
  md << "---:|---:|\n";
  const PaperPlot& paper_all = kPaperTable2[3];
  auto row = [&](const std::string& name, auto ours, auto paper, double all_ours, int precision) {
    md << "| " << name << " | ";
    for (std::size_t i = 0; i < plots.size(); ++i) {
      const PaperPlot* pp = paper_plot(plots[i]);
      md << num(ours(per_plot[i]), precision) << " | " << (pp ? num(paper(*pp), precision) : "–")
         << " | ";
    }
    md << num(all_ours, precision) << " | " << num(paper(paper_all), precision) << " |\n";
  };
  row(
      "Detection recall [%]", [](const Summary& s) { return 100.0 * s.recall; },
      [](const PaperPlot& p) { return p.recall_pct; }, 100.0 * all_recall, 1);
  row(
      "Precision [%]", [](const Summary& s) { return 100.0 * s.precision; },
      [](const PaperPlot&) { return kNaN; }, 100.0 * all_precision, 1);
  row(
      "DBH RMSE [cm]", [](const Summary& s) { return 100.0 * s.dbh.rmse; },
      [](const PaperPlot& p) { return p.dbh_rmse_cm; }, 100.0 * all_dbh, 2);
  row(
      "DBH bias [cm]", [](const Summary& s) { return 100.0 * s.dbh.bias; },
      [](const PaperPlot& p) { return p.dbh_bias_cm; }, 100.0 * all_bias, 2);
  row(
      "DBH SD [cm]", [](const Summary& s) { return 100.0 * s.dbh.std; },
      [](const PaperPlot& p) { return p.dbh_std_cm; }, 100.0 * all_std, 2);
  row(
      "Stem diameter RMSE [cm]", [](const Summary& s) { return 100.0 * s.curve_diameter.rmse; },
      [](const PaperPlot& p) { return p.stem_diameter_cm; }, 100.0 * all_cd, 2);
  row(
      "Stem centre RMSE [cm]", [](const Summary& s) { return 100.0 * s.curve_centre.rmse; },
      [](const PaperPlot& p) { return p.stem_centre_cm; }, 100.0 * all_cc, 2);
  row(
      "Stem centre RMSE, each tree's offset out [cm]",
      [](const Summary& s) { return 100.0 * s.curve_centre_shape.rmse; },
      [](const PaperPlot&) { return kNaN; }, 100.0 * all_cs, 2);
  row(
      "Mean stem height, ours [m]", [](const Summary& s) { return s.mean_stem_height_m; },
      [](const PaperPlot& p) { return p.mean_height_m; }, all_h, 2);
  row(
      "Mean height, reference [m]", [](const Summary& s) { return s.mean_truth_height_m; },
      [](const PaperPlot& p) { return p.tls_height_m; }, all_th, 2);
  row(
      "Terrain RMSE [cm]", [](const Summary& s) { return 100.0 * s.terrain.rmse; },
      [](const PaperPlot&) { return kNaN; }, 100.0 * all_terrain, 2);
  md << "\nReference height: ours is the simulator's true tree height, the paper's the stem "
        "height of its TLS model. The paper reports no precision or terrain error. \"Each tree's "
        "offset out\": the centre errors after each tree's mean XY offset over its rows is "
        "subtracted, i.e. how well the stem's course is traced apart from where the map put the "
        "tree (not the paper's definition, nor the target's).\n\n";
  md << "## Targets (issue 5)\n\n| Target | Threshold | Ours | |\n|---|---|---:|---|\n";
  for (const Target& t : targets)
    md << "| " << t.name << " | " << t.threshold << " | " << t.value << " | " << met(t.ok)
       << " |\n";
  md << "\n## Per plot and seed\n\n"
     << "| Plot | Seed | True trees | Detections | Recall [%] | Precision [%] | DBH n | DBH RMSE "
        "[cm] | Bias [cm] | SD [cm] | Stem diameter RMSE [cm] | Stem centre RMSE [cm] | Stem "
        "centre, offset out [cm] | Mean stem height [m] | True height [m] | Terrain RMSE [cm] |\n"
     << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const PlotRun& r : runs) {
    const EvaluationReport& e = r.report;
    md << "| " << r.scenario << " | " << r.seed << " | " << e.true_trees_eval << " | "
       << e.detections << " | " << pct(e.recall) << " | " << pct(e.precision) << " | "
       << e.dbh.abs_m.n << " | " << cm(e.dbh.abs_m.rmse) << " | " << cm(e.dbh.abs_m.bias) << " | "
       << cm(e.dbh.abs_m.std) << " | " << cm(e.curve.diameter_m.rmse) << " | "
       << cm(e.curve.centre_m.rmse) << " | " << cm(e.curve.centre_shape_m.rmse) << " | "
       << num(e.mean_stem_height_m, 2) << " | " << num(e.mean_truth_height_m, 2) << " | "
       << cm(e.terrain_m.rmse) << " |\n";
  }
  md << "\nPlot: [accuracy_dbh.svg](accuracy_dbh.svg) (estimated against true DBH).\n";

  std::ostringstream js;
  js << "{\n  \"study\": \"accuracy\",\n  \"runs\": " << runs_json(runs) << ",\n  \"plots\": {";
  for (std::size_t i = 0; i < plots.size(); ++i)
    js << (i ? ",\n    " : "\n    ") << jstr(plots[i]) << ": " << summary_json(per_plot[i]);
  js << "\n  },\n  \"all\": {\"recall\": " << jnum(all_recall)
     << ", \"precision\": " << jnum(all_precision) << ", \"dbh_rmse_m\": " << jnum(all_dbh)
     << ", \"dbh_bias_m\": " << jnum(all_bias) << ", \"dbh_std_m\": " << jnum(all_std)
     << ", \"curve_diameter_rmse_m\": " << jnum(all_cd)
     << ", \"curve_centre_rmse_m\": " << jnum(all_cc)
     << ", \"curve_centre_shape_rmse_m\": " << jnum(all_cs)
     << ", \"mean_stem_height_m\": " << jnum(all_h) << ", \"terrain_rmse_m\": " << jnum(all_terrain)
     << "},\n  \"paper\": {";
  for (std::size_t i = 0; i < kPaperTable2.size(); ++i) {
    const PaperPlot& p = kPaperTable2[i];
    js << (i ? ", " : "") << jstr(p.scenario) << ": {\"recall_pct\": " << jnum(p.recall_pct)
       << ", \"dbh_rmse_cm\": " << jnum(p.dbh_rmse_cm)
       << ", \"dbh_bias_cm\": " << jnum(p.dbh_bias_cm) << ", \"dbh_std_cm\": " << jnum(p.dbh_std_cm)
       << ", \"stem_diameter_cm\": " << jnum(p.stem_diameter_cm)
       << ", \"stem_centre_cm\": " << jnum(p.stem_centre_cm) << "}";
  }
  js << "},\n  \"targets\": [";
  for (std::size_t i = 0; i < targets.size(); ++i)
    js << (i ? ", " : "") << "{\"name\": " << jstr(targets[i].name)
       << ", \"threshold\": " << jstr(targets[i].threshold)
       << ", \"value\": " << jstr(targets[i].value)
       << ", \"met\": " << (targets[i].ok ? "true" : "false") << "}";
  js << "]\n}\n";

  std::vector<std::pair<std::string, std::vector<DbhPair>>> series;
  for (const std::string& p : plots) {
    std::vector<DbhPair> pts;
    for (const PlotRun& r : runs) {
      if (r.scenario == p) pts.insert(pts.end(), r.pairs.begin(), r.pairs.end());
    }
    series.emplace_back(p, std::move(pts));
  }
  STUDY_TRY(write_text(options.out_dir + "/accuracy_dbh.svg",
                       dbh_scatter_svg(series, "DBH: estimated against true")));
  return finish_study(options, "accuracy", js.str(), md.str());
}

// ---- Loop closures (Table 3) ------------------------------------------------------------------

Result<std::string> write_loop_closure(const std::vector<PlotRun>& runs,
                                       const std::vector<Variant>& variants,
                                       const StudyOptions& options) {
  const std::vector<std::string> plots = unique_scenarios(runs);
  std::ostringstream md, js;
  md << "# Loop-closure study (the paper's Table 3)\n\n"
     << "Scenarios " << scenario_list(options) << ", seeds " << seed_list(options)
     << "; every variant processes the same recordings. Pooled over all plots and seeds. "
        "\"Stem curve\" is the RMSE of the stem centre along the stem, \"stem diameter\" of its "
        "diameter.\n\n"
     << "| Variant | Detections | Recall [%] | Precision [%] | DBH RMSE [cm] | DBH bias [cm] | "
        "Stem curve RMSE [cm] | Stem diameter RMSE [cm] | Paper DBH | Paper stem curve | Paper "
        "stem diameter |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  js << "{\n  \"study\": \"loop_closure\",\n  \"runs\": " << runs_json(runs)
     << ",\n  \"variants\": {";
  std::vector<std::vector<double>> bars;
  for (std::size_t i = 0; i < variants.size(); ++i) {
    const Variant& v = variants[i];
    const Summary s = summarize(runs, [&v](const PlotRun& r) { return r.variant == v.name; });
    std::string paper = "– | – | –";
    if (v.name == "realign") paper = "1.18 | 4.65 | 2.82";
    if (v.name == "no-realign") paper = "5.85 | 35.61 | 3.76";
    md << "| " << v.label << " | " << s.detections << " | " << pct(s.recall) << " | "
       << pct(s.precision) << " | " << cm(s.dbh.rmse) << " | " << cm(s.dbh.bias) << " | "
       << cm(s.curve_centre.rmse) << " | " << cm(s.curve_diameter.rmse) << " | " << paper << " |\n";
    js << (i ? ",\n    " : "\n    ") << jstr(v.name) << ": " << summary_json(s);
    bars.push_back(
        {100.0 * s.dbh.rmse, 100.0 * s.curve_centre.rmse, 100.0 * s.curve_diameter.rmse});
  }
  md << "\nPaper: \"w/o loop closures\" is its pipeline run without loop-closure corrections, "
        "averaged over three runs. Ours without realignment still places each payload with the "
        "pose graph known when it completes, but never re-poses stored clusters afterwards; "
        "\"odometry only\" ignores the pose graph altogether.\n\n";
  if (plots.size() > 1) {
    md << "## Per plot\n\n| Plot | Variant | Detections | Recall [%] | DBH RMSE [cm] | Stem "
          "curve RMSE [cm] | Stem diameter RMSE [cm] |\n|---|---|---:|---:|---:|---:|---:|\n";
    for (const std::string& p : plots) {
      for (const Variant& v : variants) {
        const Summary s = summarize(
            runs, [&](const PlotRun& r) { return r.variant == v.name && r.scenario == p; });
        md << "| " << p << " | " << v.label << " | " << s.detections << " | " << pct(s.recall)
           << " | " << cm(s.dbh.rmse) << " | " << cm(s.curve_centre.rmse) << " | "
           << cm(s.curve_diameter.rmse) << " |\n";
      }
    }
    md << "\n";
  }
  md << "Plot: [loop_closure.svg](loop_closure.svg).\n";
  js << "\n  },\n  \"paper\": {\"realign\": {\"dbh_cm\": 1.18, \"stem_curve_cm\": 4.65, "
        "\"stem_diameter_cm\": 2.82}, \"no-realign\": {\"dbh_cm\": 5.85, \"stem_curve_cm\": "
        "35.61, \"stem_diameter_cm\": 3.76}}\n}\n";
  std::vector<std::string> labels;
  for (const Variant& v : variants) labels.push_back(v.label);
  // Groups are the metrics, series the variants.
  std::vector<std::vector<double>> by_metric(3, std::vector<double>(variants.size(), kNaN));
  for (std::size_t v = 0; v < variants.size(); ++v) {
    for (std::size_t k = 0; k < 3; ++k) by_metric[k][v] = bars[v][k];
  }
  STUDY_TRY(
      write_text(options.out_dir + "/loop_closure.svg",
                 bar_chart_svg({"DBH", "stem curve (centre)", "stem diameter"}, labels, by_metric,
                               "With and without loop-closure realignment", "RMSE [cm]")));
  return finish_study(options, "loop_closure", js.str(), md.str());
}

// ---- Circle fitters (Table 4) -----------------------------------------------------------------

Result<std::string> write_fitters(const std::vector<PlotRun>& runs,
                                  const std::vector<Variant>& variants,
                                  const StudyOptions& options) {
  const std::vector<std::string> plots = unique_scenarios(runs);
  std::ostringstream md, js;
  md << "# Circle-fitter study (the paper's Table 4)\n\n"
     << "Scenarios " << scenario_list(options) << ", seeds " << seed_list(options)
     << "; DBH RMSE per plot (seeds pooled), \"All\" the mean of the plots as in the paper; the "
        "paper's figure follows each of ours after a slash. Time: reconstruction wall time per "
        "tree reconstruction (timings.json; the paper's column is its per-fit time on its "
        "machine).\n\n| Fitter | ";
  for (const std::string& p : plots) md << p << " [cm] | ";
  md << "All [cm] | Recall [%] | Time per reconstruction [ms] |\n|---|";
  for (std::size_t i = 0; i < plots.size(); ++i) md << "---:|";
  md << "---:|---:|---:|\n";
  js << "{\n  \"study\": \"fitters\",\n  \"runs\": " << runs_json(runs) << ",\n  \"fitters\": {";
  std::vector<std::vector<double>> bars;
  for (std::size_t i = 0; i < variants.size(); ++i) {
    const Variant& v = variants[i];
    const PaperFitter* pf = paper_fitter(v.name);
    std::vector<double> per_plot;
    md << "| " << v.label << " | ";
    js << (i ? ",\n    " : "\n    ") << jstr(v.name) << ": {\"plots\": {";
    for (std::size_t k = 0; k < plots.size(); ++k) {
      const std::string& p = plots[k];
      const Summary s =
          summarize(runs, [&](const PlotRun& r) { return r.variant == v.name && r.scenario == p; });
      per_plot.push_back(s.dbh.rmse);
      md << cm(s.dbh.rmse) << " / " << (pf ? num(paper_fitter_plot(*pf, p), 2) : "–") << " | ";
      js << (k ? ", " : "") << jstr(p) << ": " << summary_json(s);
    }
    const Summary all = summarize(runs, [&v](const PlotRun& r) { return r.variant == v.name; });
    const double all_rmse = mean_finite(per_plot);
    const double ms_per = all.reconstructions > 0
                              ? all.reconstruction_ms / static_cast<double>(all.reconstructions)
                              : kNaN;
    md << cm(all_rmse) << " / " << (pf ? num(pf->all_cm, 2) : "–") << " | " << pct(all.recall)
       << " | " << num(ms_per, 1) << " / " << (pf ? num(pf->time_ms, 0) : "–") << " |\n";
    js << "}, \"all_dbh_rmse_m\": " << jnum(all_rmse)
       << ", \"ms_per_reconstruction\": " << jnum(ms_per)
       << ", \"paper_all_cm\": " << jnum(pf ? pf->all_cm : kNaN)
       << ", \"paper_time_ms\": " << jnum(pf ? pf->time_ms : kNaN) << "}";
    bars.push_back({100.0 * all_rmse, pf ? pf->all_cm : kNaN});
  }
  js << "\n  }\n}\n";
  md << "\nPlot: [fitters.svg](fitters.svg).\n";
  std::vector<std::string> labels;
  for (const Variant& v : variants) labels.push_back(v.label);
  STUDY_TRY(write_text(options.out_dir + "/fitters.svg",
                       bar_chart_svg(labels, {"ours (mean of plots)", "paper (All)"}, bars,
                                     "DBH RMSE per circle fitter", "DBH RMSE [cm]")));
  return finish_study(options, "fitters", js.str(), md.str());
}

// ---- Coverage angle (Fig. 9) ------------------------------------------------------------------

Result<std::string> write_coverage(const std::vector<PlotRun>& runs, const StudyOptions& options) {
  std::map<long, std::vector<ErrorStats>> dbh, curve;
  for (const PlotRun& r : runs) {
    for (const auto& [k, e] : r.report.dbh_by_coverage) dbh[k].push_back(e);
    for (const auto& [k, e] : r.report.curve_diameter_by_coverage) curve[k].push_back(e);
  }
  std::size_t without = 0;
  for (const PlotRun& r : runs) without += r.report.dbh_without_coverage;
  std::ostringstream md, js;
  md << "# Coverage-angle study (the paper's Fig. 9)\n\n"
     << "Scenarios " << scenario_list(options) << ", seeds " << seed_list(options)
     << ", processed with `--reconstruct-all` so that trees below the coverage criterion are "
        "reconstructed too. Each matched tree falls into the 20-degree bucket of its coverage "
        "angle (trees.csv `coverage_deg`; 360 goes to 340-360). The paper instead re-ran every "
        "tree with clusters removed; here the coverage is what the walk gave each tree.\n\n"
     << "| Coverage [deg] | Trees with DBH | DBH RMSE [cm] | DBH bias [cm] | Stem-curve samples | "
        "Stem "
        "diameter RMSE [cm] |\n|---|---:|---:|---:|---:|---:|\n";
  js << "{\n  \"study\": \"coverage\",\n  \"runs\": " << runs_json(runs) << ",\n  \"buckets\": [";
  std::vector<std::string> groups;
  std::vector<std::vector<double>> bars;
  bool first = true;
  for (long k = 0; k < 18; ++k) {
    const auto d = dbh.find(k);
    const auto c = curve.find(k);
    if (d == dbh.end() && c == curve.end()) continue;
    const ErrorStats ds = d == dbh.end() ? pool({}) : pool(d->second);
    const ErrorStats cs = c == curve.end() ? pool({}) : pool(c->second);
    const std::string name = std::to_string(20 * k) + "-" + std::to_string(20 * k + 20);
    md << "| " << name << " | " << ds.n << " | " << cm(ds.rmse) << " | " << cm(ds.bias) << " | "
       << cs.n << " | " << cm(cs.rmse) << " |\n";
    js << (first ? "\n    " : ",\n    ") << "{\"from_deg\": " << 20 * k
       << ", \"to_deg\": " << 20 * k + 20 << ", \"trees\": " << ds.n
       << ", \"dbh_rmse_m\": " << jnum(ds.rmse) << ", \"dbh_bias_m\": " << jnum(ds.bias)
       << ", \"curve_samples\": " << cs.n << ", \"curve_diameter_rmse_m\": " << jnum(cs.rmse)
       << "}";
    first = false;
    groups.push_back(name);
    bars.push_back({100.0 * ds.rmse, 100.0 * cs.rmse});
  }
  md << "\nMatched trees with a DBH but no coverage angle: " << without << ".\n\n"
     << "Plot: [coverage.svg](coverage.svg).\n";
  js << "\n  ],\n  \"dbh_without_coverage\": " << without << "\n}\n";
  STUDY_TRY(
      write_text(options.out_dir + "/coverage.svg",
                 bar_chart_svg(groups, {"DBH", "stem-curve diameter"}, bars,
                               "Error against coverage angle (20-degree buckets)", "RMSE [cm]")));
  return finish_study(options, "coverage", js.str(), md.str());
}

// ---- SVG --------------------------------------------------------------------------------------

std::string dbh_scatter_svg(const std::vector<std::pair<std::string, std::vector<DbhPair>>>& series,
                            const std::string& title) {
  constexpr double kW = 520, kH = 520, kL = 60, kR = 20, kT = 40, kB = 50;
  double max_cm = 10.0;
  for (const auto& s : series) {
    for (const DbhPair& p : s.second) {
      if (std::isfinite(p.true_dbh_m)) max_cm = std::max(max_cm, 100.0 * p.true_dbh_m);
      if (std::isfinite(p.est_dbh_m)) max_cm = std::max(max_cm, 100.0 * p.est_dbh_m);
    }
  }
  const double step = tick_step(max_cm);
  max_cm = std::ceil(max_cm * 1.05 / step) * step;
  auto px = [&](double v_cm) { return kL + (kW - kL - kR) * v_cm / max_cm; };
  auto py = [&](double v_cm) { return kH - kB - (kH - kT - kB) * v_cm / max_cm; };
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kW << "\" height=\"" << kH
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << kW / 2 << "\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">"
    << xml_escape(title) << "</text>\n";
  for (double t = 0.0; t <= max_cm + 1e-9; t += step) {
    o << "<line x1=\"" << px(t) << "\" y1=\"" << py(0) << "\" x2=\"" << px(t) << "\" y2=\""
      << py(max_cm) << "\" stroke=\"#eee\"/>"
      << "<line x1=\"" << px(0) << "\" y1=\"" << py(t) << "\" x2=\"" << px(max_cm) << "\" y2=\""
      << py(t) << "\" stroke=\"#eee\"/>\n"
      << "<text x=\"" << px(t) << "\" y=\"" << py(0) + 16 << "\" text-anchor=\"middle\">"
      << num(t, 0) << "</text><text x=\"" << px(0) - 6 << "\" y=\"" << py(t) + 4
      << "\" text-anchor=\"end\">" << num(t, 0) << "</text>\n";
  }
  o << "<rect x=\"" << kL << "\" y=\"" << kT << "\" width=\"" << kW - kL - kR << "\" height=\""
    << kH - kT - kB << "\" fill=\"none\" stroke=\"black\"/>\n"
    << "<line x1=\"" << px(0) << "\" y1=\"" << py(0) << "\" x2=\"" << px(max_cm) << "\" y2=\""
    << py(max_cm) << "\" stroke=\"#999\" stroke-dasharray=\"4 3\"/>\n"
    << "<text x=\"" << (kL + kW - kR) / 2 << "\" y=\"" << kH - 12
    << "\" text-anchor=\"middle\">true DBH [cm]</text>\n"
    << "<text transform=\"translate(16 " << (kT + kH - kB) / 2
    << ") rotate(-90)\" text-anchor=\"middle\">estimated DBH [cm]</text>\n";
  for (std::size_t i = 0; i < series.size(); ++i) {
    const char* colour = kColours[i % kColours.size()];
    for (const DbhPair& p : series[i].second) {
      if (!std::isfinite(p.true_dbh_m) || !std::isfinite(p.est_dbh_m)) continue;
      o << "<circle cx=\"" << num(px(100.0 * p.true_dbh_m), 1) << "\" cy=\""
        << num(py(std::clamp(100.0 * p.est_dbh_m, 0.0, max_cm)), 1) << "\" r=\"3\" fill=\""
        << colour << "\" fill-opacity=\"0.7\"/>\n";
    }
    const double ly = kT + 16 + 18 * static_cast<double>(i);
    o << "<circle cx=\"" << kL + 16 << "\" cy=\"" << ly - 4 << "\" r=\"4\" fill=\"" << colour
      << "\"/><text x=\"" << kL + 26 << "\" y=\"" << ly << "\">" << xml_escape(series[i].first)
      << " (" << series[i].second.size() << " trees)</text>\n";
  }
  o << "</svg>\n";
  return o.str();
}

std::string bar_chart_svg(const std::vector<std::string>& groups,
                          const std::vector<std::string>& series,
                          const std::vector<std::vector<double>>& values, const std::string& title,
                          const std::string& y_label) {
  constexpr double kH = 380, kL = 60, kR = 20, kT = 40, kB = 70;
  const double group_w = std::max(60.0, 24.0 * static_cast<double>(series.size()) + 24.0);
  const double kW = std::max(640.0, kL + kR + group_w * static_cast<double>(groups.size()));
  double max_v = 0.0;
  for (const auto& g : values) {
    for (double v : g) {
      if (std::isfinite(v)) max_v = std::max(max_v, v);
    }
  }
  if (!(max_v > 0.0)) max_v = 1.0;
  const double step = tick_step(max_v);
  max_v = std::ceil(max_v * 1.15 / step) * step;
  auto py = [&](double v) { return kH - kB - (kH - kT - kB) * v / max_v; };
  const double plot_w = kW - kL - kR;
  const double gw = groups.empty() ? plot_w : plot_w / static_cast<double>(groups.size());
  const double bw = (gw - 16.0) / static_cast<double>(std::max<std::size_t>(1, series.size()));
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kW << "\" height=\"" << kH
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << kW / 2 << "\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">"
    << xml_escape(title) << "</text>\n";
  for (double t = 0.0; t <= max_v + 1e-9; t += step) {
    o << "<line x1=\"" << kL << "\" y1=\"" << num(py(t), 1) << "\" x2=\"" << kW - kR << "\" y2=\""
      << num(py(t), 1) << "\" stroke=\"#eee\"/><text x=\"" << kL - 6 << "\" y=\""
      << num(py(t) + 4, 1) << "\" text-anchor=\"end\">" << num(t, step < 1.0 ? 1 : 0)
      << "</text>\n";
  }
  o << "<line x1=\"" << kL << "\" y1=\"" << py(0) << "\" x2=\"" << kW - kR << "\" y2=\"" << py(0)
    << "\" stroke=\"black\"/>\n"
    << "<text transform=\"translate(16 " << (kT + kH - kB) / 2
    << ") rotate(-90)\" text-anchor=\"middle\">" << xml_escape(y_label) << "</text>\n";
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const double gx = kL + gw * static_cast<double>(g) + 8.0;
    for (std::size_t s = 0; s < series.size(); ++s) {
      const double v = g < values.size() && s < values[g].size() ? values[g][s] : kNaN;
      if (!std::isfinite(v)) continue;
      const double x = gx + bw * static_cast<double>(s);
      o << "<rect x=\"" << num(x, 1) << "\" y=\"" << num(py(v), 1) << "\" width=\""
        << num(bw - 2.0, 1) << "\" height=\"" << num(py(0) - py(v), 1) << "\" fill=\""
        << kColours[s % kColours.size()] << "\"/><text x=\"" << num(x + bw / 2 - 1, 1) << "\" y=\""
        << num(py(v) - 3, 1) << "\" text-anchor=\"middle\" font-size=\"9\">" << num(v, 2)
        << "</text>\n";
    }
    o << "<text x=\"" << num(gx + (gw - 16.0) / 2, 1) << "\" y=\"" << py(0) + 16
      << "\" text-anchor=\"middle\">" << xml_escape(groups[g]) << "</text>\n";
  }
  for (std::size_t s = 0; s < series.size(); ++s) {
    const double lx = kL + 10 + 190.0 * static_cast<double>(s % 3);
    const double ly = kH - 28 + 14.0 * static_cast<double>(s / 3);
    o << "<rect x=\"" << lx << "\" y=\"" << ly - 9 << "\" width=\"10\" height=\"10\" fill=\""
      << kColours[s % kColours.size()] << "\"/><text x=\"" << lx + 14 << "\" y=\"" << ly << "\">"
      << xml_escape(series[s]) << "</text>\n";
  }
  o << "</svg>\n";
  return o.str();
}

}  // namespace sylva::study
