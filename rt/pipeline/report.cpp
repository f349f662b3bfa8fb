// The HTML report (see report.hpp).
#include "rt/pipeline/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <vector>

#include "core/base/types.hpp"
#include "drivers/export/atomic_file.hpp"
#include "rt/pipeline/evaluation.hpp"

namespace sylva {
namespace {

constexpr double kMapPx = 760.0;
constexpr double kDbhCircleScale =
    5.0;                             // circle radius = 5 x the DBH radius: visible at plot scale
constexpr int kMaxShadeCells = 120;  // terrain shading: at most this many cells per side

std::string num(double v, int digits = 2) {
  if (!std::isfinite(v)) return "";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

/// x_m,y_m,z_m rows of trajectory.csv (absent file: empty).
Result<std::vector<Point3d>> read_xyz_csv(const std::string& path) {
  std::vector<Point3d> out;
  std::ifstream in(path);
  if (!in) return out;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line_no == 1) {
      if (line.rfind("x_m,y_m,z_m", 0) != 0)
        return fail(ErrorCode::kParse,
                    path + ":1: expected the header x_m,y_m,z_m, found '" + line + "'");
      continue;
    }
    if (line.empty()) continue;
    Point3d p;
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf", &p.x_m, &p.y_m, &p.z_m) != 3)
      return fail(ErrorCode::kParse, path + ":" + std::to_string(line_no) +
                                         ": expected three numbers x_m,y_m,z_m, found '" + line +
                                         "'");
    out.push_back(p);
  }
  return out;
}

struct Bounds {
  double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
  double max_x = -min_x, max_y = -min_x;
  void add(double x, double y) {
    min_x = std::min(min_x, x);
    min_y = std::min(min_y, y);
    max_x = std::max(max_x, x);
    max_y = std::max(max_y, y);
  }
  [[nodiscard]] bool empty() const { return !(max_x >= min_x); }
};

/// Bars of `values` in bins of `bin` from 0; an SVG.
std::string histogram_svg(const std::vector<double>& values, double bin, const std::string& unit,
                          double unit_scale, const std::string& id) {
  std::ostringstream o;
  const double w = 360, h = 200, left = 40, bottom = 30;
  if (values.empty()) {
    o << "<p id=\"" << id << "\">No values.</p>\n";
    return o.str();
  }
  const double max_v = *std::max_element(values.begin(), values.end());
  const auto bins = static_cast<std::size_t>(std::floor(max_v / bin)) + 1;
  std::vector<int> counts(bins, 0);
  for (double v : values)
    ++counts[std::min(bins - 1, static_cast<std::size_t>(std::max(0.0, v) / bin))];
  const int top = *std::max_element(counts.begin(), counts.end());
  const double bw = (w - left - 10) / static_cast<double>(bins);
  o << "<svg id=\"" << id << "\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w
    << "\" height=\"" << h << "\" viewBox=\"0 0 " << w << " " << h << "\">\n";
  o << "<line x1=\"" << left << "\" y1=\"" << h - bottom << "\" x2=\"" << w - 10 << "\" y2=\""
    << h - bottom << "\" stroke=\"#333\"/>\n";
  for (std::size_t i = 0; i < bins; ++i) {
    const double bh = top > 0 ? (h - bottom - 20) * counts[i] / top : 0.0;
    o << "<rect class=\"bar\" x=\"" << num(left + static_cast<double>(i) * bw + 1, 1) << "\" y=\""
      << num(h - bottom - bh, 1) << "\" width=\"" << num(std::max(bw - 2, 1.0), 1) << "\" height=\""
      << num(bh, 1) << "\" fill=\"#4a7f3a\"><title>"
      << num(static_cast<double>(i) * bin * unit_scale, 0) << "-"
      << num(static_cast<double>(i + 1) * bin * unit_scale, 0) << " " << unit << ": " << counts[i]
      << "</title></rect>\n";
  }
  for (std::size_t i = 0; i <= bins; i += std::max<std::size_t>(1, bins / 6)) {
    o << "<text x=\"" << num(left + static_cast<double>(i) * bw, 1) << "\" y=\"" << h - bottom + 15
      << "\" font-size=\"11\" text-anchor=\"middle\">"
      << num(static_cast<double>(i) * bin * unit_scale, 0) << "</text>\n";
  }
  o << "<text x=\"" << w / 2 << "\" y=\"" << h - 2 << "\" font-size=\"12\" text-anchor=\"middle\">"
    << escape(unit) << "</text>\n";
  o << "<text x=\"4\" y=\"14\" font-size=\"11\">max " << top << "</text>\n</svg>\n";
  return o.str();
}

}  // namespace

Result<std::string> render_html_report(const std::string& out_dir, const ReportOptions& options) {
  auto result = eval::read_result(out_dir);
  if (!result) return std::move(result).error();
  auto trajectory = read_xyz_csv(out_dir + "/trajectory.csv");
  if (!trajectory) return std::move(trajectory).error();
  const auto& trees = result->result_trees;

  // Truth and matching (nearest true tree within the radius, each used once, closest first).
  std::vector<std::pair<double, double>> scatter;  // (true dbh, our dbh), metres
  std::string evaluation_table;
  if (!options.truth_dir.empty()) {
    auto truth = eval::read_truth(options.truth_dir);
    if (!truth) return std::move(truth).error();
    struct Pair {
      double d;
      std::size_t r, t;
    };
    std::vector<Pair> pairs;
    for (std::size_t r = 0; r < trees.size(); ++r) {
      for (std::size_t t = 0; t < truth->truth_trees.size(); ++t) {
        const double d = std::hypot(trees[r].x_m - truth->truth_trees[t].x_m,
                                    trees[r].y_m - truth->truth_trees[t].y_m);
        if (d <= options.match_radius_m) pairs.push_back({d, r, t});
      }
    }
    std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
    std::vector<bool> used_r(trees.size()), used_t(truth->truth_trees.size());
    for (const Pair& p : pairs) {
      if (used_r[p.r] || used_t[p.t]) continue;
      used_r[p.r] = used_t[p.t] = true;
      if (std::isfinite(trees[p.r].dbh_m))
        scatter.push_back({truth->truth_trees[p.t].dbh_m, trees[p.r].dbh_m});
    }
    eval::EvaluationOptions eo;
    eo.match_radius_m = options.match_radius_m;
    if (auto rep = eval::evaluate(*truth, *result, eo)) evaluation_table = eval::to_table(*rep);
  }
  std::string metrics_md;
  {
    const std::string prefix =
        options.metrics_prefix.empty() ? out_dir + "/metrics" : options.metrics_prefix;
    std::ifstream in(prefix + ".md");
    if (in) {
      std::ostringstream s;
      s << in.rdbuf();
      metrics_md = s.str();
    }
  }

  // Map frame: bounds of everything, y up.
  Bounds b;
  for (const auto& t : trees) b.add(t.x_m, t.y_m);
  for (const auto& p : *trajectory) b.add(p.x_m, p.y_m);
  for (const auto& n : result->terrain) b.add(n.x_m, n.y_m);
  if (b.empty()) b.add(0, 0);
  const double span = std::max({b.max_x - b.min_x, b.max_y - b.min_y, 1.0});
  const double px_per_m = kMapPx / span;
  const double map_w = (b.max_x - b.min_x) * px_per_m + 40,
               map_h = (b.max_y - b.min_y) * px_per_m + 40;
  auto sx = [&](double x) { return num((x - b.min_x) * px_per_m + 20, 1); };
  auto sy = [&](double y) { return num((b.max_y - y) * px_per_m + 20, 1); };

  std::size_t reconstructed = 0, with_dbh = 0;
  std::vector<double> dbh_values, height_values;
  for (const auto& t : trees) {
    if (t.reconstructed) ++reconstructed;
    if (std::isfinite(t.dbh_m)) {
      ++with_dbh;
      dbh_values.push_back(t.dbh_m);
    }
  }
  // Heights are not in ResultTree: read the height_m column ourselves, keyed by tree_id.
  std::vector<double> height_by_row(trees.size(), std::numeric_limits<double>::quiet_NaN());
  {
    std::ifstream in(out_dir + "/trees.csv");
    std::string line;
    std::getline(in, line);
    std::vector<std::string> header;
    {
      std::stringstream hs(line);
      std::string f;
      while (std::getline(hs, f, ',')) header.push_back(f);
    }
    const auto height_col = std::find(header.begin(), header.end(), "height_m") - header.begin();
    const auto id_col = std::find(header.begin(), header.end(), "tree_id") - header.begin();
    std::map<std::uint64_t, double> height_of;
    while (std::getline(in, line)) {
      std::stringstream ls(line);
      std::string f;
      std::uint64_t id = 0;
      double h = std::numeric_limits<double>::quiet_NaN();
      for (long i = 0; std::getline(ls, f, ','); ++i) {
        if (i == id_col) id = std::strtoull(f.c_str(), nullptr, 10);
        if (i == height_col && !f.empty()) h = std::strtod(f.c_str(), nullptr);
      }
      height_of[id] = h;
    }
    for (std::size_t i = 0; i < trees.size(); ++i) {
      if (const auto it = height_of.find(trees[i].tree_id); it != height_of.end())
        height_by_row[i] = it->second;
    }
  }
  for (double h : height_by_row)
    if (std::isfinite(h)) height_values.push_back(h);

  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n"
    << "<title>sylva report: " << escape(out_dir) << "</title>\n<style>\n"
    << "body{font-family:sans-serif;margin:2em;color:#222}table{border-collapse:collapse}"
       "td,th{border:1px solid #bbb;padding:2px 6px;text-align:right;font-size:13px}"
       "th{background:#eee}.waiting{color:#b06000}h2{margin-top:1.5em}"
       "pre{background:#f6f6f6;padding:1em;overflow:auto}\n"
    << "</style>\n</head>\n<body>\n";
  o << "<h1>Forest inventory report</h1>\n<p>" << trees.size() << " trees, " << reconstructed
    << " reconstructed, " << with_dbh << " with a DBH; from <code>" << escape(out_dir)
    << "</code>.</p>\n";

  // The map.
  o << "<h2>Plot map</h2>\n<p>Circles: radius " << num(kDbhCircleScale, 0)
    << " &times; the DBH radius; <span style=\"color:#1d7a1d\">green</span> reconstructed, "
       "<span class=\"waiting\">orange</span> waiting for coverage. Blue: the trajectory. Shading: "
       "terrain height (dark low, light high).</p>\n";
  o << "<svg id=\"map\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(map_w, 0)
    << "\" height=\"" << num(map_h, 0) << "\" viewBox=\"0 0 " << num(map_w, 0) << " "
    << num(map_h, 0) << "\">\n<rect x=\"0\" y=\"0\" width=\"" << num(map_w, 0) << "\" height=\""
    << num(map_h, 0) << "\" fill=\"#fafaf5\"/>\n";
  if (!result->terrain.empty()) {
    // Bin the nodes into at most kMaxShadeCells^2 cells, shade each by its mean height.
    const double cell_m = std::max(span / kMaxShadeCells, 0.25);
    const int cx = static_cast<int>(std::ceil((b.max_x - b.min_x) / cell_m)) + 1;
    const int cy = static_cast<int>(std::ceil((b.max_y - b.min_y) / cell_m)) + 1;
    std::vector<double> sum(static_cast<std::size_t>(cx) * static_cast<std::size_t>(cy), 0.0);
    std::vector<int> n(sum.size(), 0);
    double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
    for (const auto& node : result->terrain) {
      const int ix = static_cast<int>((node.x_m - b.min_x) / cell_m);
      const int iy = static_cast<int>((node.y_m - b.min_y) / cell_m);
      if (ix < 0 || iy < 0 || ix >= cx || iy >= cy) continue;
      const auto k = static_cast<std::size_t>(iy) * static_cast<std::size_t>(cx) +
                     static_cast<std::size_t>(ix);
      sum[k] += node.z_m;
      ++n[k];
      zmin = std::min(zmin, node.z_m);
      zmax = std::max(zmax, node.z_m);
    }
    o << "<g id=\"terrain\">\n";
    for (int iy = 0; iy < cy; ++iy) {
      for (int ix = 0; ix < cx; ++ix) {
        const auto k = static_cast<std::size_t>(iy) * static_cast<std::size_t>(cx) +
                       static_cast<std::size_t>(ix);
        if (n[k] == 0) continue;
        const double z = sum[k] / n[k];
        const double f = zmax > zmin ? (z - zmin) / (zmax - zmin) : 0.5;
        const int g = static_cast<int>(150 + 95 * f);
        o << "<rect x=\"" << sx(b.min_x + ix * cell_m) << "\" y=\""
          << sy(b.min_y + (iy + 1) * cell_m) << "\" width=\"" << num(cell_m * px_per_m + 0.5, 1)
          << "\" height=\"" << num(cell_m * px_per_m + 0.5, 1) << "\" fill=\"rgb(" << g - 20 << ","
          << g << "," << g - 40 << ")\"/>\n";
      }
    }
    o << "</g>\n";
  }
  if (trajectory->size() >= 2) {
    o << "<polyline id=\"trajectory\" fill=\"none\" stroke=\"#2060c0\" stroke-width=\"1.5\" "
         "points=\"";
    for (const auto& p : *trajectory) o << sx(p.x_m) << "," << sy(p.y_m) << " ";
    o << "\"/>\n";
  }
  for (const auto& t : trees) {
    const double dbh = std::isfinite(t.dbh_m) ? t.dbh_m : 0.2;
    const double r_px = std::max(2.5, kDbhCircleScale * dbh / 2.0 * px_per_m);
    o << "<circle id=\"tree-" << t.tree_id << "\" class=\"tree "
      << (t.reconstructed ? "reconstructed" : "waiting") << "\" cx=\"" << sx(t.x_m) << "\" cy=\""
      << sy(t.y_m) << "\" r=\"" << num(r_px, 1) << "\" fill=\""
      << (t.reconstructed ? "#1d7a1d" : "#e08a00") << "\" fill-opacity=\"0.75\" stroke=\"#222\" "
      << "stroke-width=\"0.5\"><title>tree " << t.tree_id << ": "
      << (std::isfinite(t.dbh_m) ? "DBH " + num(t.dbh_m * 100, 1) + " cm" : "no DBH yet")
      << "</title></circle>\n";
  }
  // A 10 m scale bar.
  o << "<line x1=\"20\" y1=\"" << num(map_h - 8, 0) << "\" x2=\"" << num(20 + 10 * px_per_m, 1)
    << "\" y2=\"" << num(map_h - 8, 0) << "\" stroke=\"#000\" stroke-width=\"3\"/>\n<text x=\""
    << num(24 + 10 * px_per_m, 1) << "\" y=\"" << num(map_h - 4, 0)
    << "\" font-size=\"12\">10 m</text>\n</svg>\n";

  o << "<h2>DBH</h2>\n" << histogram_svg(dbh_values, 0.02, "DBH (cm)", 100.0, "dbh-histogram");
  o << "<h2>Tree height</h2>\n"
    << histogram_svg(height_values, 2.0, "height (m)", 1.0, "height-histogram");

  if (!options.truth_dir.empty()) {
    o << "<h2>DBH against truth</h2>\n";
    const double w = 360, pad = 40;
    double hi = 0.1;
    for (const auto& [t, r] : scatter) hi = std::max({hi, t, r});
    hi *= 1.05;
    auto px = [&](double v) { return num(pad + v / hi * (w - pad - 10), 1); };
    auto py = [&](double v) { return num(w - pad - v / hi * (w - pad - 10), 1); };
    o << "<svg id=\"dbh-scatter\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w
      << "\" height=\"" << w << "\" viewBox=\"0 0 " << w << " " << w << "\">\n"
      << "<line x1=\"" << px(0) << "\" y1=\"" << py(0) << "\" x2=\"" << px(hi) << "\" y2=\""
      << py(hi) << "\" stroke=\"#999\" stroke-dasharray=\"4 3\"/>\n"
      << "<line x1=\"" << px(0) << "\" y1=\"" << py(0) << "\" x2=\"" << px(hi) << "\" y2=\""
      << py(0) << "\" stroke=\"#333\"/>\n<line x1=\"" << px(0) << "\" y1=\"" << py(0) << "\" x2=\""
      << px(0) << "\" y2=\"" << py(hi) << "\" stroke=\"#333\"/>\n";
    for (const auto& [t, r] : scatter) {
      o << "<circle class=\"pair\" cx=\"" << px(t) << "\" cy=\"" << py(r)
        << "\" r=\"3\" fill=\"#1d7a1d\"><title>truth " << num(t * 100, 1) << " cm, sylva "
        << num(r * 100, 1) << " cm</title></circle>\n";
    }
    o << "<text x=\"" << w / 2 << "\" y=\"" << w - 8
      << "\" font-size=\"12\" text-anchor=\"middle\">true DBH (m), max " << num(hi, 2)
      << "</text>\n<text x=\"12\" y=\"" << w / 2 << "\" font-size=\"12\" transform=\"rotate(-90 12 "
      << w / 2 << ")\" text-anchor=\"middle\">sylva DBH (m)</text>\n</svg>\n<p>" << scatter.size()
      << " matched trees with a DBH (nearest within " << num(options.match_radius_m, 1)
      << " m).</p>\n";
    if (!evaluation_table.empty()) o << "<pre>" << escape(evaluation_table) << "</pre>\n";
  }
  if (!metrics_md.empty()) o << "<h2>Evaluation</h2>\n<pre>" << escape(metrics_md) << "</pre>\n";

  o << "<h2>Trees</h2>\n<table id=\"trees\">\n<tr><th>tree</th><th>state</th><th>x (m)</th>"
       "<th>y (m)</th><th>DBH (cm)</th><th>height (m)</th><th>stem height (m)</th>"
       "<th>coverage (&deg;)</th></tr>\n";
  for (std::size_t i = 0; i < trees.size(); ++i) {
    const auto& t = trees[i];
    o << "<tr id=\"row-" << t.tree_id << "\"><td>" << t.tree_id << "</td><td"
      << (t.reconstructed ? ">reconstructed" : " class=\"waiting\">waiting") << "</td><td>"
      << num(t.x_m) << "</td><td>" << num(t.y_m) << "</td><td>" << num(t.dbh_m * 100, 1)
      << "</td><td>" << num(height_by_row[i], 1) << "</td><td>" << num(t.stem_height_m, 1)
      << "</td><td>" << num(t.coverage_deg, 0) << "</td></tr>\n";
  }
  o << "</table>\n<p>Written by <code>sylva report</code>.</p>\n</body>\n</html>\n";
  return o.str();
}

Status write_html_report(const std::string& out_dir, const ReportOptions& options) {
  auto html = render_html_report(out_dir, options);
  if (!html) return std::move(html).error();
  return exports::write_file_atomically(out_dir + "/report.html", *html);
}

}  // namespace sylva
