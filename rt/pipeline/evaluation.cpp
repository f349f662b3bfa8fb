// Strict CSV reading of truth and result folders, the evaluation itself, and its report formats.
#include "rt/pipeline/evaluation.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>

namespace sylva::eval {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A CSV file read into fields; columns are found by header name.
struct CsvTable {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<std::size_t> lines;  // 1-based line number of each row
};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::vector<std::string> split(std::string_view line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.emplace_back(
        trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

// Reads `path`; kIo when it cannot be opened, kParse when it is empty or a row has the wrong
// number of fields. Blank lines carry no data and are skipped.
Result<CsvTable> read_csv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorCode::kIo, path + ": cannot open for reading");
  CsvTable t;
  t.path = path;
  std::string line;
  std::size_t line_no = 0;
  bool have_header = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    if (!have_header && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // a UTF-8 BOM
    std::vector<std::string> fields = split(line);
    if (!have_header) {
      for (std::size_t i = 0; i < fields.size(); ++i) {
        if (std::find(fields.begin(), fields.begin() + static_cast<std::ptrdiff_t>(i), fields[i]) !=
            fields.begin() + static_cast<std::ptrdiff_t>(i)) {
          return fail(ErrorCode::kParse, path + ":" + std::to_string(line_no) + ": column '" +
                                             fields[i] + "' appears twice in the header");
        }
      }
      t.header = std::move(fields);
      have_header = true;
      continue;
    }
    if (fields.size() != t.header.size()) {
      return fail(ErrorCode::kParse, path + ":" + std::to_string(line_no) + ": expected " +
                                         std::to_string(t.header.size()) +
                                         " fields (as the header), found " +
                                         std::to_string(fields.size()));
    }
    t.rows.push_back(std::move(fields));
    t.lines.push_back(line_no);
  }
  if (in.bad()) return fail(ErrorCode::kIo, path + ": read failed");
  if (!have_header) return fail(ErrorCode::kParse, path + ": empty file, expected a CSV header");
  return t;
}

// The index of every name in `required`, or kParse naming all missing columns.
Result<std::vector<std::size_t>> find_columns(const CsvTable& t,
                                              const std::vector<std::string>& required) {
  std::vector<std::size_t> idx;
  std::string missing;
  for (const std::string& name : required) {
    const auto it = std::find(t.header.begin(), t.header.end(), name);
    if (it == t.header.end()) {
      missing += (missing.empty() ? "" : ", ") + name;
      continue;
    }
    idx.push_back(static_cast<std::size_t>(it - t.header.begin()));
  }
  if (!missing.empty()) {
    return fail(ErrorCode::kParse, t.path + ":1: missing required column(s): " + missing);
  }
  return idx;
}

std::string where(const CsvTable& t, std::size_t row, std::size_t col) {
  return t.path + ":" + std::to_string(t.lines[row]) + ": column '" + t.header[col] + "' (field " +
         std::to_string(col + 1) + ")";
}

// A finite number; an empty field (or nan) is NaN when `optional`, else an error.
Result<double> number(const CsvTable& t, std::size_t row, std::size_t col, bool optional) {
  const std::string& s = t.rows[row][col];
  if (s.empty() || s == "nan" || s == "NaN" || s == "NAN") {
    if (optional) return kNaN;
    return fail(ErrorCode::kParse, where(t, row, col) + ": expected a number, found " +
                                       (s.empty() ? std::string("an empty field") : "'" + s + "'"));
  }
  double v = 0.0;
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, v);
  if (ec != std::errc() || ptr != end || !std::isfinite(v)) {
    return fail(ErrorCode::kParse, where(t, row, col) + ": expected a number, found '" + s + "'");
  }
  return v;
}

Result<std::uint64_t> tree_id(const CsvTable& t, std::size_t row, std::size_t col) {
  const std::string& s = t.rows[row][col];
  std::uint64_t v = 0;
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, v);
  if (s.empty() || ec != std::errc() || ptr != end) {
    return fail(ErrorCode::kParse,
                where(t, row, col) + ": expected a non-negative integer, found '" + s + "'");
  }
  return v;
}

#define SYLVA_TRY_ASSIGN(lhs, expr)         \
  do {                                      \
    auto sylva_r_ = (expr);                 \
    if (!sylva_r_) return sylva_r_.error(); \
    lhs = *sylva_r_;                        \
  } while (false)

// Reads a stem curve; rows of unknown trees are counted, rows are sorted by height per tree.
Status read_curves(const std::string& path, const std::set<std::uint64_t>& ids, TreeSet& set) {
  auto table = read_csv(path);
  if (!table) return table.error();
  const CsvTable& t = *table;
  auto cols = find_columns(t, {"tree_id", "h_m", "x_m", "y_m", "diameter_m"});
  if (!cols) return cols.error();
  const std::vector<std::size_t>& c = *cols;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    std::uint64_t id = 0;
    CurveSample s;
    SYLVA_TRY_ASSIGN(id, tree_id(t, r, c[0]));
    SYLVA_TRY_ASSIGN(s.h_m, number(t, r, c[1], false));
    SYLVA_TRY_ASSIGN(s.x_m, number(t, r, c[2], false));
    SYLVA_TRY_ASSIGN(s.y_m, number(t, r, c[3], false));
    SYLVA_TRY_ASSIGN(s.diameter_m, number(t, r, c[4], false));
    if (ids.count(id) == 0) {
      ++set.orphan_curve_rows;
      continue;
    }
    set.curves[id].push_back(s);
  }
  for (auto& [id, curve] : set.curves) {
    std::stable_sort(curve.begin(), curve.end(),
                     [](const CurveSample& a, const CurveSample& b) { return a.h_m < b.h_m; });
  }
  set.has_curves = true;
  return ok_status();
}

Status read_saplings(const std::string& path, TreeSet& set) {
  auto table = read_csv(path);
  if (!table) return table.error();
  const CsvTable& t = *table;
  auto cols = find_columns(t, {"x_m", "y_m"});
  if (!cols) return cols.error();
  const std::vector<std::size_t>& c = *cols;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    PointXY p;
    SYLVA_TRY_ASSIGN(p.x_m, number(t, r, c[0], false));
    SYLVA_TRY_ASSIGN(p.y_m, number(t, r, c[1], false));
    set.saplings.push_back(p);
  }
  set.has_saplings = true;
  return ok_status();
}

Status read_terrain(const std::string& path, TreeSet& set) {
  auto table = read_csv(path);
  if (!table) return table.error();
  const CsvTable& t = *table;
  auto cols = find_columns(t, {"x_m", "y_m", "z_m"});
  if (!cols) return cols.error();
  const std::vector<std::size_t>& c = *cols;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    GridNode n;
    SYLVA_TRY_ASSIGN(n.x_m, number(t, r, c[0], false));
    SYLVA_TRY_ASSIGN(n.y_m, number(t, r, c[1], false));
    SYLVA_TRY_ASSIGN(n.z_m, number(t, r, c[2], true));
    if (std::isnan(n.z_m)) continue;  // an unknown node, as if absent (the format allows both)
    set.terrain.push_back(n);
    set.terrain_lines.push_back(t.lines[r]);
  }
  set.has_terrain = true;
  set.terrain_path = path;
  return ok_status();
}

bool exists(const std::string& path) {
  std::error_code ec;
  return std::filesystem::exists(path, ec);
}

Status check_duplicate(std::set<std::uint64_t>& ids, std::uint64_t id, const CsvTable& t,
                       std::size_t r, std::size_t col) {
  if (!ids.insert(id).second) {
    return fail(ErrorCode::kParse,
                where(t, r, col) + ": tree_id " + std::to_string(id) + " appears twice");
  }
  return ok_status();
}

}  // namespace

Result<TreeSet> read_truth(const std::string& dir) {
  TreeSet set;
  auto table = read_csv(dir + "/trees.csv");
  if (!table) return table.error();
  const CsvTable& t = *table;
  auto cols = find_columns(t, {"tree_id", "species", "x_m", "y_m", "dbh_m", "height_m"});
  if (!cols) return cols.error();
  const std::vector<std::size_t>& c = *cols;
  std::set<std::uint64_t> ids;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    TruthTree tree;
    SYLVA_TRY_ASSIGN(tree.tree_id, tree_id(t, r, c[0]));
    tree.species = t.rows[r][c[1]];
    SYLVA_TRY_ASSIGN(tree.x_m, number(t, r, c[2], false));
    SYLVA_TRY_ASSIGN(tree.y_m, number(t, r, c[3], false));
    SYLVA_TRY_ASSIGN(tree.dbh_m, number(t, r, c[4], false));
    SYLVA_TRY_ASSIGN(tree.height_m, number(t, r, c[5], false));
    if (Status s = check_duplicate(ids, tree.tree_id, t, r, c[0]); !s) return s.error();
    set.truth_trees.push_back(std::move(tree));
  }
  if (exists(dir + "/stem_curve.csv")) {
    if (Status s = read_curves(dir + "/stem_curve.csv", ids, set); !s) return s.error();
  }
  if (exists(dir + "/saplings.csv")) {
    if (Status s = read_saplings(dir + "/saplings.csv", set); !s) return s.error();
  }
  if (exists(dir + "/dtm.csv")) {
    if (Status s = read_terrain(dir + "/dtm.csv", set); !s) return s.error();
  }
  return set;
}

Result<TreeSet> read_result(const std::string& dir) {
  TreeSet set;
  auto table = read_csv(dir + "/trees.csv");
  if (!table) return table.error();
  const CsvTable& t = *table;
  auto cols = find_columns(
      t, {"tree_id", "x_m", "y_m", "dbh_m", "stem_height_m", "coverage_deg", "reconstructed"});
  if (!cols) return cols.error();
  const std::vector<std::size_t>& c = *cols;
  std::set<std::uint64_t> ids;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    ResultTree tree;
    SYLVA_TRY_ASSIGN(tree.tree_id, tree_id(t, r, c[0]));
    SYLVA_TRY_ASSIGN(tree.x_m, number(t, r, c[1], false));
    SYLVA_TRY_ASSIGN(tree.y_m, number(t, r, c[2], false));
    SYLVA_TRY_ASSIGN(tree.dbh_m, number(t, r, c[3], true));
    SYLVA_TRY_ASSIGN(tree.stem_height_m, number(t, r, c[4], true));
    SYLVA_TRY_ASSIGN(tree.coverage_deg, number(t, r, c[5], true));
    const std::string& rec = t.rows[r][c[6]];
    if (rec != "0" && rec != "1") {
      return fail(ErrorCode::kParse, where(t, r, c[6]) + ": expected 0 or 1, found '" + rec + "'");
    }
    tree.reconstructed = rec == "1";
    if (Status s = check_duplicate(ids, tree.tree_id, t, r, c[0]); !s) return s.error();
    set.result_trees.push_back(tree);
  }
  if (exists(dir + "/stem_curve.csv")) {
    if (Status s = read_curves(dir + "/stem_curve.csv", ids, set); !s) return s.error();
  }
  if (exists(dir + "/terrain.csv")) {
    if (Status s = read_terrain(dir + "/terrain.csv", set); !s) return s.error();
  }
  return set;
}

namespace {

/// `set` with every XY position and stem-curve centre moved by `motion` (the terrain is sampled
/// through the inverse motion instead, since a rotated grid is no grid).
TreeSet moved(const TreeSet& set, const RigidXY& motion) {
  TreeSet out = set;
  for (ResultTree& t : out.result_trees) {
    const PointXY p = motion.apply({t.x_m, t.y_m});
    t.x_m = p.x_m;
    t.y_m = p.y_m;
  }
  for (auto& [id, curve] : out.curves) {
    for (CurveSample& s : curve) {
      const PointXY p = motion.apply({s.x_m, s.y_m});
      s.x_m = p.x_m;
      s.y_m = p.y_m;
    }
  }
  return out;
}

/// The rigid motion from the pairs of `m` (detection -> truth), with pairs farther than three
/// median residuals after a first fit dropped (a wrong match must not tilt the plot).
std::optional<RigidXY> alignment_from(const Matching& m, std::span<const PointXY> det,
                                      std::span<const PointXY> truth, std::size_t& pairs) {
  std::vector<PointXY> from, to;
  for (std::size_t d = 0; d < det.size(); ++d) {
    const long t = m.truth_of_detection[d];
    if (t < 0) continue;
    from.push_back(det[d]);
    to.push_back(truth[static_cast<std::size_t>(t)]);
  }
  auto first = fit_rigid_xy(from, to);
  if (!first) return std::nullopt;
  std::vector<double> residual;
  for (std::size_t i = 0; i < from.size(); ++i) {
    const PointXY p = first->apply(from[i]);
    residual.push_back(std::hypot(p.x_m - to[i].x_m, p.y_m - to[i].y_m));
  }
  std::vector<double> sorted = residual;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                   sorted.end());
  const double limit = std::max(0.05, 3.0 * sorted[sorted.size() / 2]);
  std::vector<PointXY> from2, to2;
  for (std::size_t i = 0; i < from.size(); ++i) {
    if (residual[i] > limit) continue;
    from2.push_back(from[i]);
    to2.push_back(to[i]);
  }
  auto second = fit_rigid_xy(from2, to2);
  pairs = second ? from2.size() : from.size();
  return second ? *second : *first;
}

}  // namespace

Result<EvaluationReport> evaluate(const TreeSet& truth, const TreeSet& unaligned,
                                  const EvaluationOptions& options) {
  // Alignment first: match in the result's own frame, fit the rigid motion, move the result.
  std::optional<RigidXY> motion;
  std::size_t alignment_pairs = 0;
  ErrorStats unaligned_distance{};
  if (options.align_to_truth) {
    std::vector<PointXY> det, tru;
    for (const ResultTree& d : unaligned.result_trees) det.push_back({d.x_m, d.y_m});
    for (const TruthTree& t : truth.truth_trees) tru.push_back({t.x_m, t.y_m});
    const Matching first = match_nearest_pairs(det, tru, options.match_radius_m);
    std::vector<double> dist;
    for (const double d : first.distance_m) {
      if (std::isfinite(d)) dist.push_back(d);
    }
    unaligned_distance = error_stats(dist);
    motion = alignment_from(first, det, tru, alignment_pairs);
  }
  TreeSet result = motion ? moved(unaligned, *motion) : unaligned;
  std::size_t outside_plot = 0;
  if (options.restrict_to_plot && truth.has_terrain && !truth.terrain.empty()) {
    double x0 = truth.terrain[0].x_m, x1 = x0, y0 = truth.terrain[0].y_m, y1 = y0;
    for (const GridNode& n : truth.terrain) {
      x0 = std::min(x0, n.x_m);
      x1 = std::max(x1, n.x_m);
      y0 = std::min(y0, n.y_m);
      y1 = std::max(y1, n.y_m);
    }
    // A tree on the edge may be placed a few centimetres beyond it.
    const double e = options.plot_edge_tolerance_m;
    x0 -= e;
    x1 += e;
    y0 -= e;
    y1 += e;
    std::vector<ResultTree> inside;
    for (const ResultTree& t : result.result_trees) {
      if (t.x_m >= x0 && t.x_m <= x1 && t.y_m >= y0 && t.y_m <= y1) {
        inside.push_back(t);
      } else {
        ++outside_plot;
      }
    }
    result.result_trees = std::move(inside);
  }

  EvaluationReport rep;
  rep.aligned = motion.has_value();
  rep.alignment = motion.value_or(RigidXY{});
  rep.alignment_pairs = alignment_pairs;
  rep.outside_plot = outside_plot;
  rep.match_distance_unaligned_m = unaligned_distance;
  rep.options = options;
  rep.true_trees = truth.truth_trees.size();
  rep.has_saplings = truth.has_saplings;
  rep.detections = result.result_trees.size();
  rep.orphan_curve_rows_truth = truth.orphan_curve_rows;
  rep.orphan_curve_rows_result = result.orphan_curve_rows;
  std::vector<PointXY> det_xy;
  std::vector<PointXY> truth_xy;
  for (const ResultTree& d : result.result_trees) {
    det_xy.push_back({d.x_m, d.y_m});
    rep.reconstructed += d.reconstructed ? 1U : 0U;
  }
  for (const TruthTree& t : truth.truth_trees) {
    truth_xy.push_back({t.x_m, t.y_m});
    rep.true_trees_eval += t.dbh_m >= options.min_dbh_m ? 1U : 0U;
  }
  const Matching m = match_nearest_pairs(det_xy, truth_xy, options.match_radius_m);

  std::vector<double> dist, dbh_abs, dbh_rel, curve_d, curve_c, curve_s, terrain;
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> by_species;
  struct BinErrors {
    std::vector<double> diameter, centre, shape;
  };
  std::map<long, BinErrors> by_bin;
  struct RowOffset {
    long bin;
    double dx, dy;
  };
  std::vector<RowOffset> tree_rows;  // one tree's centre offsets, for the shape error
  std::map<long, std::vector<double>> by_cov;
  std::map<long, std::vector<double>> by_cov_curve;
  double sum_stem = 0.0, sum_height = 0.0, sum_top = 0.0;
  std::size_t n_top = 0;
  for (std::size_t d = 0; d < rep.detections; ++d) {
    const long ti = m.truth_of_detection[d];
    if (ti < 0) {
      ++rep.fp;
      const PointXY& p = det_xy[d];
      const bool on_sapling =
          std::any_of(truth.saplings.begin(), truth.saplings.end(), [&](const PointXY& s) {
            return std::hypot(s.x_m - p.x_m, s.y_m - p.y_m) <= options.sapling_radius_m;
          });
      rep.fp_on_sapling += on_sapling ? 1U : 0U;
      continue;
    }
    const TruthTree& tt = truth.truth_trees[static_cast<std::size_t>(ti)];
    const ResultTree& rt = result.result_trees[d];
    if (tt.dbh_m >= options.min_dbh_m) {
      ++rep.tp;
    } else {
      ++rep.matched_small;
    }
    dist.push_back(m.distance_m[d]);
    // 360 deg (full coverage) belongs to the last bucket, 340-360.
    const long cov_bucket =
        std::isfinite(rt.coverage_deg)
            ? std::clamp(static_cast<long>(std::floor(rt.coverage_deg / 20.0)), 0L, 17L)
            : -1L;
    if (std::isfinite(rt.dbh_m)) {
      const double e = rt.dbh_m - tt.dbh_m;
      const double rel = tt.dbh_m > 0.0 ? 100.0 * e / tt.dbh_m : kNaN;
      dbh_abs.push_back(e);
      if (std::isfinite(rel)) dbh_rel.push_back(rel);
      by_species[tt.species].first.push_back(e);
      if (std::isfinite(rel)) by_species[tt.species].second.push_back(rel);
      if (cov_bucket >= 0) {
        by_cov[cov_bucket].push_back(e);
      } else {
        ++rep.dbh_without_coverage;
      }
    } else {
      ++rep.matched_without_dbh;
    }
    const auto tc = truth.curves.find(tt.tree_id);
    if (std::isfinite(rt.stem_height_m)) {
      ++rep.height_n;
      sum_stem += rt.stem_height_m;
      sum_height += tt.height_m;
      if (tc != truth.curves.end() && !tc->second.empty()) {
        sum_top += tc->second.back().h_m;
        ++n_top;
      }
    }
    const auto rc = result.curves.find(rt.tree_id);
    if (tc == truth.curves.end() || rc == result.curves.end()) continue;
    tree_rows.clear();
    double sum_dx = 0.0, sum_dy = 0.0;
    for (const CurveSample& ts : tc->second) {
      auto rs = interpolate_curve(rc->second, ts.h_m);
      if (!rs) continue;
      const double ed = rs->diameter_m - ts.diameter_m;
      const double dx = rs->x_m - ts.x_m, dy = rs->y_m - ts.y_m;
      const double ec = std::hypot(dx, dy);
      curve_d.push_back(ed);
      curve_c.push_back(ec);
      const long bin_key = static_cast<long>(std::floor(ts.h_m));
      auto& bin = by_bin[bin_key];
      bin.diameter.push_back(ed);
      bin.centre.push_back(ec);
      if (cov_bucket >= 0) by_cov_curve[cov_bucket].push_back(ed);
      tree_rows.push_back({bin_key, dx, dy});
      sum_dx += dx;
      sum_dy += dy;
    }
    // A tree's own mean takes out one row's worth of its error ((n - 1) / n of the squares): with
    // fewer than 3 rows that is most of it, so such trees stay out of the shape figure.
    if (tree_rows.size() >= 3) {
      const double rows = static_cast<double>(tree_rows.size());
      const double mean_dx = sum_dx / rows, mean_dy = sum_dy / rows;
      for (const RowOffset& row : tree_rows) {
        const double es = std::hypot(row.dx - mean_dx, row.dy - mean_dy);
        curve_s.push_back(es);
        by_bin[row.bin].shape.push_back(es);
      }
    }
    rep.curve_trees += tree_rows.empty() ? 0U : 1U;
  }
  rep.fn = rep.true_trees_eval - rep.tp;
  rep.recall = rep.true_trees_eval > 0
                   ? static_cast<double>(rep.tp) / static_cast<double>(rep.true_trees_eval)
                   : kNaN;
  rep.precision = rep.detections > 0 ? static_cast<double>(rep.tp + rep.matched_small) /
                                           static_cast<double>(rep.detections)
                                     : kNaN;
  rep.match_distance_m = error_stats(dist);
  rep.dbh = {error_stats(dbh_abs), error_stats(dbh_rel)};
  for (const auto& [sp, e] : by_species) {
    rep.dbh_by_species[sp] = {error_stats(e.first), error_stats(e.second)};
  }
  rep.has_curves = truth.has_curves && result.has_curves;
  rep.curve = {error_stats(curve_d), error_stats(curve_c), error_stats(curve_s)};
  for (const auto& [k, e] : by_bin)
    rep.curve_by_bin[k] = {error_stats(e.diameter), error_stats(e.centre), error_stats(e.shape)};
  for (const auto& [k, e] : by_cov) rep.dbh_by_coverage[k] = error_stats(e);
  for (const auto& [k, e] : by_cov_curve) rep.curve_diameter_by_coverage[k] = error_stats(e);
  const double hn = static_cast<double>(rep.height_n);
  rep.mean_stem_height_m = rep.height_n > 0 ? sum_stem / hn : kNaN;
  rep.mean_truth_height_m = rep.height_n > 0 ? sum_height / hn : kNaN;
  rep.mean_truth_curve_top_m = n_top > 0 ? sum_top / static_cast<double>(n_top) : kNaN;

  rep.has_terrain = truth.has_terrain && result.has_terrain;
  rep.terrain_truth_nodes = truth.terrain.size();
  if (rep.has_terrain) {
    std::size_t bad = 0;
    auto grid = GridSampler::build(result.terrain, &bad);
    if (!grid) {
      return fail(ErrorCode::kParse, result.terrain_path + ":" +
                                         std::to_string(result.terrain_lines[bad]) + ": " +
                                         grid.error().message);
    }
    // Truth node -> result frame: the inverse of the alignment.
    const RigidXY& a = rep.alignment;
    const double ca = std::cos(a.yaw_rad), sa = std::sin(a.yaw_rad);
    for (const GridNode& n : truth.terrain) {
      const double ux = n.x_m - a.dx_m, uy = n.y_m - a.dy_m;
      auto z = grid->sample(ca * ux + sa * uy, -sa * ux + ca * uy);
      if (z) terrain.push_back(*z - n.z_m);
    }
  }
  rep.terrain_m = error_stats(terrain);
  rep.terrain_coverage =
      rep.terrain_truth_nodes > 0
          ? static_cast<double>(terrain.size()) / static_cast<double>(rep.terrain_truth_nodes)
          : kNaN;
  return rep;
}

namespace {

// A JSON number, or null for NaN.
std::string jnum(double v, int precision = 6) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream o;
  o << std::setprecision(precision) << v;
  return o.str();
}

std::string jstats(const ErrorStats& s) {
  return "{\"n\": " + std::to_string(s.n) + ", \"rmse\": " + jnum(s.rmse) +
         ", \"bias\": " + jnum(s.bias) + ", \"std\": " + jnum(s.std) + "}";
}

std::string jdbh(const DbhStats& s) {
  return "{\"m\": " + jstats(s.abs_m) + ", \"pct\": " + jstats(s.rel_pct) + "}";
}

std::string jstring(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    if (static_cast<unsigned char>(ch) < 0x20) continue;  // control characters carry no name
    out += ch;
  }
  return out + "\"";
}

// A fixed-point figure for Markdown and the table; "-" for NaN.
std::string fnum(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream o;
  o << std::fixed << std::setprecision(decimals) << v;
  return o.str();
}

std::string cm(double v_m) { return fnum(v_m * 100.0, 2); }

}  // namespace

std::string to_json(const EvaluationReport& r) {
  std::ostringstream o;
  o << "{\n"
    << "  \"options\": {\"match_radius_m\": " << jnum(r.options.match_radius_m)
    << ", \"min_dbh_m\": " << jnum(r.options.min_dbh_m)
    << ", \"matching\": \"greedy nearest pair first\"},\n"
    << "  \"counts\": {\"true_trees\": " << r.true_trees
    << ", \"true_trees_min_dbh\": " << r.true_trees_eval << ", \"detections\": " << r.detections
    << ", \"reconstructed\": " << r.reconstructed << ", \"tp\": " << r.tp << ", \"fn\": " << r.fn
    << ", \"fp\": " << r.fp << ", \"matched_small\": " << r.matched_small
    << ", \"fp_on_sapling\": " << (r.has_saplings ? std::to_string(r.fp_on_sapling) : "null")
    << "},\n"
    << "  \"recall\": " << jnum(r.recall) << ",\n"
    << "  \"precision\": " << jnum(r.precision) << ",\n"
    << "  \"match_distance_m\": " << jstats(r.match_distance_m) << ",\n"
    << "  \"outside_plot\": " << r.outside_plot << ",\n"
    << "  \"alignment\": {\"applied\": " << (r.aligned ? "true" : "false")
    << ", \"yaw_deg\": " << jnum(r.alignment.yaw_rad * 180.0 / std::numbers::pi)
    << ", \"dx_m\": " << jnum(r.alignment.dx_m) << ", \"dy_m\": " << jnum(r.alignment.dy_m)
    << ", \"pairs\": " << r.alignment_pairs
    << ", \"match_distance_unaligned_m\": " << jstats(r.match_distance_unaligned_m) << "},\n"
    << "  \"dbh\": " << jdbh(r.dbh) << ",\n"
    << "  \"dbh_matched_without_result_dbh\": " << r.matched_without_dbh << ",\n"
    << "  \"dbh_by_species\": {";
  bool first = true;
  for (const auto& [sp, s] : r.dbh_by_species) {
    o << (first ? "\n" : ",\n") << "    " << jstring(sp) << ": " << jdbh(s);
    first = false;
  }
  o << (first ? "" : "\n  ") << "},\n"
    << "  \"stem_curve\": ";
  if (!r.has_curves) {
    o << "null,\n";
  } else {
    o << "{\"trees\": " << r.curve_trees << ", \"diameter_m\": " << jstats(r.curve.diameter_m)
      << ", \"centre_m\": " << jstats(r.curve.centre_m)
      << ", \"centre_shape_m\": " << jstats(r.curve.centre_shape_m) << ", \"by_height_bin\": [";
    first = true;
    for (const auto& [k, b] : r.curve_by_bin) {
      o << (first ? "\n" : ",\n") << "    {\"h_low_m\": " << k << ", \"h_high_m\": " << k + 1
        << ", \"diameter_m\": " << jstats(b.diameter_m) << ", \"centre_m\": " << jstats(b.centre_m)
        << ", \"centre_shape_m\": " << jstats(b.centre_shape_m) << "}";
      first = false;
    }
    o << (first ? "" : "\n  ") << "]},\n";
  }
  o << "  \"heights\": {\"n\": " << r.height_n
    << ", \"mean_stem_height_m\": " << jnum(r.mean_stem_height_m)
    << ", \"mean_truth_height_m\": " << jnum(r.mean_truth_height_m)
    << ", \"mean_truth_curve_top_m\": " << jnum(r.mean_truth_curve_top_m) << "},\n"
    << "  \"terrain\": ";
  if (!r.has_terrain) {
    o << "null,\n";
  } else {
    o << "{\"truth_nodes\": " << r.terrain_truth_nodes
      << ", \"coverage\": " << jnum(r.terrain_coverage) << ", \"error_m\": " << jstats(r.terrain_m)
      << "},\n";
  }
  o << "  \"dbh_by_coverage\": [";
  first = true;
  for (const auto& [k, s] : r.dbh_by_coverage) {
    o << (first ? "\n" : ",\n") << "    {\"coverage_low_deg\": " << k * 20
      << ", \"coverage_high_deg\": " << k * 20 + 20 << ", \"dbh_m\": " << jstats(s) << "}";
    first = false;
  }
  o << (first ? "" : "\n  ") << "],\n"
    << "  \"dbh_without_coverage\": " << r.dbh_without_coverage << ",\n"
    << "  \"stem_diameter_by_coverage\": [";
  first = true;
  for (const auto& [k, s] : r.curve_diameter_by_coverage) {
    o << (first ? "\n" : ",\n") << "    {\"coverage_low_deg\": " << k * 20
      << ", \"coverage_high_deg\": " << k * 20 + 20 << ", \"diameter_m\": " << jstats(s) << "}";
    first = false;
  }
  o << (first ? "" : "\n  ") << "],\n"
    << "  \"orphan_curve_rows\": {\"truth\": " << r.orphan_curve_rows_truth
    << ", \"result\": " << r.orphan_curve_rows_result << "}\n"
    << "}\n";
  return o.str();
}

std::string to_markdown(const EvaluationReport& r) {
  std::ostringstream o;
  o << "# Evaluation against truth\n\n"
    << "Matching: one-to-one, greedy nearest pair first, within "
    << fnum(r.options.match_radius_m, 2)
    << " m in XY; recall counts true trees with DBH >= " << fnum(r.options.min_dbh_m, 3)
    << " m.\n\n"
    << "## Detection\n\n"
    << "| true trees | true >= min DBH | detections | reconstructed | TP | FN | FP | matched to "
       "small | recall | precision |\n"
    << "|---|---|---|---|---|---|---|---|---|---|\n"
    << "| " << r.true_trees << " | " << r.true_trees_eval << " | " << r.detections << " | "
    << r.reconstructed << " | " << r.tp << " | " << r.fn << " | " << r.fp << " | "
    << r.matched_small << " | " << fnum(r.recall, 3) << " | " << fnum(r.precision, 3) << " |\n\n"
    << (r.has_saplings
            ? "False detections within " + fnum(r.options.sapling_radius_m, 2) +
                  " m of a sapling of the understorey (truth saplings.csv): " +
                  std::to_string(r.fp_on_sapling) + " of " + std::to_string(r.fp) + ".\n\n"
            : std::string())
    << (r.outside_plot > 0
            ? "Detections outside the plot (the truth terrain's extent), not counted: " +
                  std::to_string(r.outside_plot) + ".\n\n"
            : std::string())
    << "Mean XY distance of matched pairs: " << cm(r.match_distance_m.bias)
    << " cm (n = " << r.match_distance_m.n << ")"
    << (r.aligned ? " after aligning the result to the truth (" : ".\n\n")
    << (r.aligned
            ? "yaw " + fnum(r.alignment.yaw_rad * 180.0 / std::numbers::pi, 3) + " deg, shift (" +
                  fnum(r.alignment.dx_m, 3) + ", " + fnum(r.alignment.dy_m, 3) + ") m from " +
                  std::to_string(r.alignment_pairs) + " pairs; " +
                  cm(r.match_distance_unaligned_m.bias) + " cm before).\n\n"
            : "")
    << "## DBH (result - truth)\n\n"
    << "| species | n | RMSE cm | bias cm | std cm | RMSE % | bias % | std % |\n"
    << "|---|---|---|---|---|---|---|---|\n";
  auto row = [&o](const std::string& name, const DbhStats& s) {
    o << "| " << name << " | " << s.abs_m.n << " | " << cm(s.abs_m.rmse) << " | "
      << cm(s.abs_m.bias) << " | " << cm(s.abs_m.std) << " | " << fnum(s.rel_pct.rmse, 1) << " | "
      << fnum(s.rel_pct.bias, 1) << " | " << fnum(s.rel_pct.std, 1) << " |\n";
  };
  row("all", r.dbh);
  for (const auto& [sp, s] : r.dbh_by_species) row(sp, s);
  o << "\nMatched trees without a result DBH: " << r.matched_without_dbh << ".\n\n"
    << "## Stem curve\n\n";
  if (!r.has_curves) {
    o << "Not available (stem_curve.csv missing in the truth or the result).\n\n";
  } else {
    o << "Trees: " << r.curve_trees << ". Diameter RMSE " << cm(r.curve.diameter_m.rmse)
      << " cm (bias " << cm(r.curve.diameter_m.bias) << " cm), centre RMSE "
      << cm(r.curve.centre_m.rmse) << " cm, n = " << r.curve.diameter_m.n
      << ". Centre RMSE with each tree's mean offset taken out (the stem's course, apart from "
         "where the map put the tree): "
      << cm(r.curve.centre_shape_m.rmse) << " cm.\n\n"
      << "| h m | n | diameter RMSE cm | diameter bias cm | centre RMSE cm | centre, offset out, "
         "RMSE cm |\n"
      << "|---|---|---|---|---|---|\n";
    for (const auto& [k, b] : r.curve_by_bin) {
      o << "| " << k << "-" << k + 1 << " | " << b.diameter_m.n << " | " << cm(b.diameter_m.rmse)
        << " | " << cm(b.diameter_m.bias) << " | " << cm(b.centre_m.rmse) << " | "
        << cm(b.centre_shape_m.rmse) << " |\n";
    }
    o << "\n";
  }
  o << "## Heights\n\n"
    << "Over " << r.height_n << " matched trees with a stem height: mean reconstructed stem height "
    << fnum(r.mean_stem_height_m, 2) << " m, mean true tree height "
    << fnum(r.mean_truth_height_m, 2) << " m, mean top of the true stem curve "
    << fnum(r.mean_truth_curve_top_m, 2) << " m.\n\n"
    << "## Terrain\n\n";
  if (!r.has_terrain) {
    o << "Not available (dtm.csv or terrain.csv missing).\n\n";
  } else {
    o << "RMSE " << cm(r.terrain_m.rmse) << " cm, bias " << cm(r.terrain_m.bias) << " cm, std "
      << cm(r.terrain_m.std) << " cm over " << r.terrain_m.n << " of " << r.terrain_truth_nodes
      << " truth nodes (coverage " << fnum(100.0 * r.terrain_coverage, 1) << " %).\n\n";
  }
  o << "## DBH error vs coverage angle\n\n"
    << "| coverage deg | n | RMSE cm | bias cm |\n|---|---|---|---|\n";
  for (const auto& [k, s] : r.dbh_by_coverage) {
    o << "| " << k * 20 << "-" << k * 20 + 20 << " | " << s.n << " | " << cm(s.rmse) << " | "
      << cm(s.bias) << " |\n";
  }
  o << "\nDBH values without a coverage angle: " << r.dbh_without_coverage << ".\n\n"
    << "Stem-curve diameter error per coverage bucket (the quantity of the paper's Fig. 9):\n\n"
    << "| coverage deg | n | RMSE cm | bias cm |\n|---|---|---|---|\n";
  for (const auto& [k, s] : r.curve_diameter_by_coverage) {
    o << "| " << k * 20 << "-" << k * 20 + 20 << " | " << s.n << " | " << cm(s.rmse) << " | "
      << cm(s.bias) << " |\n";
  }
  if (r.orphan_curve_rows_truth + r.orphan_curve_rows_result > 0) {
    o << "\nStem-curve rows of unknown trees (ignored): truth " << r.orphan_curve_rows_truth
      << ", result " << r.orphan_curve_rows_result << ".\n";
  }
  return o.str();
}

std::string to_table(const EvaluationReport& r) {
  std::ostringstream o;
  o << "metric                 value\n"
    << "true trees (>= min)    " << r.true_trees << " (" << r.true_trees_eval << ")\n"
    << "detections (recon.)    " << r.detections << " (" << r.reconstructed << ")"
    << (r.outside_plot > 0 ? ", " + std::to_string(r.outside_plot) + " outside the plot" : "")
    << "\n"
    << "TP / FN / FP           " << r.tp << " / " << r.fn << " / " << r.fp
    << " (matched to small: " << r.matched_small
    << (r.has_saplings ? "; FP on a sapling: " + std::to_string(r.fp_on_sapling) : std::string())
    << ")\n"
    << "recall / precision     " << fnum(r.recall, 3) << " / " << fnum(r.precision, 3) << "\n"
    << "DBH RMSE / bias / std  " << cm(r.dbh.abs_m.rmse) << " / " << cm(r.dbh.abs_m.bias) << " / "
    << cm(r.dbh.abs_m.std) << " cm (n = " << r.dbh.abs_m.n << ")\n"
    << "DBH RMSE rel.          " << fnum(r.dbh.rel_pct.rmse, 1) << " %\n";
  if (r.has_curves) {
    o << "stem diam. / centre    " << cm(r.curve.diameter_m.rmse) << " / "
      << cm(r.curve.centre_m.rmse) << " cm RMSE (n = " << r.curve.diameter_m.n << "); centre "
      << cm(r.curve.centre_shape_m.rmse) << " cm with each tree's offset out\n";
  }
  o << "stem height / truth    " << fnum(r.mean_stem_height_m, 2) << " / "
    << fnum(r.mean_truth_height_m, 2) << " m (curve top " << fnum(r.mean_truth_curve_top_m, 2)
    << " m)\n";
  if (r.has_terrain) {
    o << "terrain RMSE / bias    " << cm(r.terrain_m.rmse) << " / " << cm(r.terrain_m.bias)
      << " cm (coverage " << fnum(100.0 * r.terrain_coverage, 1) << " %)\n";
  }
  return o.str();
}

Status write_report(const EvaluationReport& report, const std::string& prefix) {
  std::string base = prefix;
  for (const std::string ext : {".json", ".md"}) {
    if (base.size() > ext.size() && base.compare(base.size() - ext.size(), ext.size(), ext) == 0) {
      base.resize(base.size() - ext.size());
    }
  }
  const std::pair<std::string, std::string> files[] = {{base + ".json", to_json(report)},
                                                       {base + ".md", to_markdown(report)}};
  for (const auto& [path, text] : files) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) return fail(ErrorCode::kIo, path + ": cannot write");
  }
  return ok_status();
}

}  // namespace sylva::eval
