// Evaluation of a `sylva process` result against the simulator's ground truth: reads the truth
// folder (trees.csv, stem_curve.csv, dtm.csv) and the result folder (trees.csv, stem_curve.csv,
// terrain.csv) strictly, matches trees, computes detection, DBH, stem-curve, height, terrain and
// coverage metrics (core/eval/eval_metrics.hpp), and formats them as JSON, Markdown and a table.
// File formats and metric definitions: docs/EVALUATION.md.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/base/result.hpp"
#include "core/eval/eval_metrics.hpp"

namespace sylva::eval {

/// One row of truth/trees.csv (the columns the evaluation uses).
struct TruthTree {
  std::uint64_t tree_id = 0;
  std::string species;
  double x_m = 0.0;
  double y_m = 0.0;
  double dbh_m = 0.0;
  double height_m = 0.0;
};

/// One row of a result trees.csv; NaN = unknown (an empty field).
struct ResultTree {
  std::uint64_t tree_id = 0;
  double x_m = 0.0;
  double y_m = 0.0;
  double dbh_m = 0.0;
  double stem_height_m = 0.0;
  double coverage_deg = 0.0;
  bool reconstructed = false;
};

/// A truth or result folder, read. A missing optional file leaves `has_*` false.
struct TreeSet {
  std::vector<TruthTree> truth_trees;                        // truth folders only
  std::vector<ResultTree> result_trees;                      // result folders only
  std::map<std::uint64_t, std::vector<CurveSample>> curves;  ///< per tree_id, sorted by h_m
  std::vector<PointXY> saplings;  ///< truth saplings.csv: understorey stems, not inventory trees
  std::vector<GridNode> terrain;  ///< dtm.csv or terrain.csv
  std::vector<std::size_t> terrain_lines;  ///< the line of each terrain node
  bool has_curves = false;
  bool has_terrain = false;
  bool has_saplings = false;
  std::size_t orphan_curve_rows = 0;  ///< stem-curve rows whose tree_id is not in trees.csv
  std::string terrain_path;
};

/// Reads DIR/trees.csv (required), DIR/stem_curve.csv, DIR/saplings.csv and DIR/dtm.csv
/// (optional) of the truth.
/// kIo when a file exists but cannot be read or trees.csv is absent; kParse for bad content.
Result<TreeSet> read_truth(const std::string& dir);
/// Reads OUT/trees.csv (required), OUT/stem_curve.csv and OUT/terrain.csv (optional).
Result<TreeSet> read_result(const std::string& dir);

struct EvaluationOptions {
  double match_radius_m = 1.0;  ///< XY radius for a detection to match a true tree
  double min_dbh_m = 0.10;      ///< true trees at least this thick count for recall
  /// Align the result's map frame to the truth's by the rigid XY motion (yaw + shift) that best
  /// maps matched trees onto their truths, then match again. A SLAM map is consistent in itself
  /// but not registered to the world (the paper registers its MLS and TLS clouds, Sec. IV-A);
  /// without this, the absolute drift the pose graph leaves adds to every centre error.
  bool align_to_truth = true;
  /// Count only detections inside the plot: the bounding box of the truth's terrain (dtm.csv),
  /// which is the plot the truth lists every tree of. The world beyond it has understorey but no
  /// listed trees, so a detection there is neither right nor wrong (counted apart).
  bool restrict_to_plot = true;
  /// The plot's box grown by this for the restriction: a tree standing on the edge, placed a few
  /// centimetres beyond it, still counts (twice the mean match distance after alignment).
  double plot_edge_tolerance_m = 0.2;
  /// A false detection this close (XY) to a sapling of the truth is counted as standing on it.
  double sapling_radius_m = 0.3;
};

/// Error statistics in metres and relative to the truth (percent).
struct DbhStats {
  ErrorStats abs_m;
  ErrorStats rel_pct;
};

/// Stem-curve errors in one 1-m height bin (or overall).
struct CurveBin {
  ErrorStats diameter_m;
  ErrorStats centre_m;  ///< XY distances; bias = mean distance
  /// The same distances after each tree's mean XY offset (over its rows) is taken out: how well
  /// the stem's course is traced, apart from where the map put the tree. Trees with fewer than
  /// 3 rows are left out. Over the rows of the trees kept, the centre RMSE^2 =
  /// centre_shape_m.rmse^2
  /// + their row-weighted mean squared offset (centre_m also counts the rows of the trees left
  /// out); per height bin no such identity holds (the offset is the whole tree's).
  ErrorStats centre_shape_m;
};

/// Every figure `sylva eval` reports.
struct EvaluationReport {
  EvaluationOptions options;
  // Counts.
  std::size_t true_trees = 0;
  std::size_t true_trees_eval = 0;  ///< dbh >= min_dbh_m
  std::size_t detections = 0;
  std::size_t reconstructed = 0;
  std::size_t tp = 0;             ///< detections matched to a true tree with dbh >= min_dbh_m
  std::size_t fn = 0;             ///< true trees >= min_dbh_m without a match
  std::size_t fp = 0;             ///< detections matched to no true tree
  std::size_t matched_small = 0;  ///< detections matched to a true tree below min_dbh_m
  bool has_saplings = false;      ///< the truth lists the understorey's saplings
  std::size_t fp_on_sapling = 0;  ///< of fp: within sapling_radius_m of a sapling
  double recall = 0.0;
  double precision = 0.0;
  ErrorStats match_distance_m;   ///< XY distance of every matched pair (after the alignment)
  std::size_t outside_plot = 0;  ///< detections beyond the plot, not counted (restrict_to_plot)
  bool aligned = false;          ///< the alignment was estimated and applied
  RigidXY alignment{};           ///< result map frame -> truth frame
  std::size_t alignment_pairs = 0;
  ErrorStats match_distance_unaligned_m;  ///< the same before the alignment
  // DBH over matched pairs with a result DBH.
  DbhStats dbh;
  std::size_t matched_without_dbh = 0;
  std::map<std::string, DbhStats> dbh_by_species;
  // Stem curve.
  bool has_curves = false;
  CurveBin curve;
  std::map<long, CurveBin> curve_by_bin;  ///< key: floor(h_m) (bin [k, k+1) m)
  std::size_t curve_trees = 0;            ///< matched pairs that contributed at least one row
  // Heights over matched pairs with a result stem height.
  std::size_t height_n = 0;
  double mean_stem_height_m = 0.0;
  double mean_truth_height_m = 0.0;
  double mean_truth_curve_top_m = 0.0;  ///< NaN without a truth stem curve
  // Terrain.
  bool has_terrain = false;
  ErrorStats terrain_m;
  std::size_t terrain_truth_nodes = 0;
  double terrain_coverage = 0.0;
  // DBH error per 20-degree coverage bucket; key: bucket index (k*20 .. k*20+20 deg).
  std::map<long, ErrorStats> dbh_by_coverage;
  std::size_t dbh_without_coverage = 0;
  /// Stem-curve diameter error per 20-degree coverage bucket: the quantity of the paper's Fig. 9.
  std::map<long, ErrorStats> curve_diameter_by_coverage;
  std::size_t orphan_curve_rows_truth = 0;
  std::size_t orphan_curve_rows_result = 0;
};

/// Matches and measures `result` against `truth`. kParse when the result terrain is no grid.
Result<EvaluationReport> evaluate(const TreeSet& truth, const TreeSet& result,
                                  const EvaluationOptions& options);

/// The report as JSON (NaN as null).
std::string to_json(const EvaluationReport& report);
/// The report as Markdown, with the per-species, per-height-bin and per-coverage tables.
std::string to_markdown(const EvaluationReport& report);
/// A short plain-text table for the terminal.
std::string to_table(const EvaluationReport& report);

/// Writes PREFIX.json and PREFIX.md (a trailing ".json" or ".md" on `prefix` is dropped).
Status write_report(const EvaluationReport& report, const std::string& prefix);

}  // namespace sylva::eval
