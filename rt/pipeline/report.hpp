// `sylva report OUT`: one self-contained HTML file (OUT/report.html) for the forester: the plot
// map as inline SVG (terrain shading from the grid, the trajectory, every tree as a circle whose
// radius is 5 x its DBH radius, green when reconstructed, orange while it waits for coverage), DBH
// and height histograms, the tree table, and with truth the DBH scatter against it and the
// evaluation summary. No scripts, no external resources: it opens anywhere, offline.
#pragma once

#include <string>

#include "core/base/result.hpp"

namespace sylva {

struct ReportOptions {
  std::string truth_dir;       ///< a `sylva simulate` truth folder: the DBH scatter (optional)
  std::string metrics_prefix;  ///< PREFIX.md from `sylva eval --out` (default: OUT/metrics)
  double match_radius_m = 1.0;
};

/// Reads OUT/trees.csv (required), OUT/terrain.csv and OUT/trajectory.csv (optional) and writes
/// OUT/report.html atomically. kIo/kParse name the file that is missing or malformed.
Status write_html_report(const std::string& out_dir, const ReportOptions& options);

/// The report as text (what write_html_report writes).
Result<std::string> render_html_report(const std::string& out_dir, const ReportOptions& options);

}  // namespace sylva
