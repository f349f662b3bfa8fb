// The live view's JSON documents (see live_view.hpp).
#include "rt/pipeline/live_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "rt/json_string.hpp"

namespace sylva {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

/// A small JSON writer: the caller places the commas.
class Json {
 public:
  Json& raw(const char* text) {
    out_ += text;
    return *this;
  }
  Json& key(const char* name) {
    out_ += '"';
    out_ += name;
    out_ += "\": ";
    return *this;
  }
  /// A number with `digits` decimals; NaN and infinities are null.
  Json& num(double v, int digits = 3) {
    if (!std::isfinite(v)) {
      out_ += "null";
      return *this;
    }
    char buffer[48];
    std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
    out_ += buffer;
    return *this;
  }
  Json& integer(std::uint64_t v) {
    out_ += std::to_string(v);
    return *this;
  }
  Json& integer(std::int64_t v) {
    out_ += std::to_string(v);
    return *this;
  }
  Json& boolean(bool v) {
    out_ += v ? "true" : "false";
    return *this;
  }
  Json& str(const std::string& s) {
    rt::append_json_string(out_, s);
    return *this;
  }
  std::string take() { return std::move(out_); }

 private:
  std::string out_;
};

struct TreeCounts {
  std::uint64_t detected = 0, waiting = 0, reconstructed = 0;
};

TreeCounts count(const std::vector<LiveTree>& trees) {
  TreeCounts c;
  for (const LiveTree& t : trees) {
    const std::string_view s = t.state;
    if (s == "reconstructed") {
      ++c.reconstructed;
    } else if (s == "waiting") {
      ++c.waiting;
    } else {
      ++c.detected;
    }
  }
  return c;
}

std::string status_json(const LiveStatus& s, const TreeCounts& c) {
  Json j;
  j.raw("{").key("version").integer(s.version);
  j.raw(", ").key("published_unix_ms").integer(s.published_unix_ms);
  j.raw(", ").key("mission").str(s.finished ? "finished" : "running");
  j.raw(", ").key("payloads").integer(s.payloads);
  j.raw(", ").key("payload");
  if (s.have_payload) {
    const PayloadTiming& p = s.payload;
    j.raw("{").key("stamp_s").num(static_cast<double>(p.stamp_ns) / 1e9, 3);
    j.raw(", ").key("points").integer(std::uint64_t{p.points});
    j.raw(", ").key("clusters").integer(std::uint64_t{p.clusters});
    j.raw(", ").key("latency_s").num(s.payload_latency_s, 3);
    j.raw(", ").key("deadline_s").num(s.payload_deadline_s, 3);
    j.raw(", ")
        .key("deadline_fraction")
        .num(s.payload_deadline_s > 0.0 ? s.payload_latency_s / s.payload_deadline_s : 0.0, 3);
    j.raw(", ").key("over_deadline").boolean(s.payload_latency_s > s.payload_deadline_s);
    j.raw(", ").key("segmentation_ms").num(p.segmentation_ms, 2);
    j.raw(", ").key("tree_manager_ms").num(p.tree_manager_ms, 2);
    j.raw(", ").key("terrain_ms").num(p.terrain_ms, 2);
    j.raw(", ").key("reconstruction_ms").num(p.reconstruction_ms, 2);
    j.raw(", ").key("reconstructions").integer(std::uint64_t{p.reconstructions});
    j.raw("}");
  } else {
    j.raw("null");
  }
  j.raw(", ").key("trees").raw("{").key("total").integer(c.detected + c.waiting + c.reconstructed);
  j.raw(", ").key("detected").integer(c.detected);
  j.raw(", ").key("waiting").integer(c.waiting);
  j.raw(", ").key("reconstructed").integer(c.reconstructed).raw("}");
  j.raw(", ").key("degradation").raw("{").key("level").str(s.degradation_level);
  j.raw(", ").key("highest").str(s.highest_level);
  j.raw(", ").key("deadline_misses").integer(s.deadline_misses).raw("}");
  j.raw(", ").key("dropped").raw("{").key("scans_ingest").integer(s.scans_dropped_ingest);
  j.raw(", ").key("scans_by_scheduler").integer(s.scans_dropped_by_ladder);
  j.raw(", ").key("payloads_by_scheduler").integer(s.payloads_dropped);
  j.raw(", ").key("payloads_without_pose").integer(s.payloads_without_pose);
  j.raw(", ").key("payload_errors").integer(s.payload_errors).raw("}");
  const bool disk_known = s.disk_free_mb >= 0.0;
  j.raw(", ").key("disk").raw("{").key("path").str(s.disk_path);
  j.raw(", ").key("free_mb").num(disk_known ? s.disk_free_mb : std::nan(""), 1);
  j.raw(", ").key("warning_free_mb").num(s.disk_warning_free_mb, 1);
  j.raw(", ").key("low").boolean(disk_known && s.disk_free_mb < s.disk_warning_free_mb).raw("}");
  // The operator's warnings, derived from the above, most important first.
  std::vector<std::string> warnings;
  const auto add = [&](bool when, std::string text) {
    if (when) warnings.push_back(std::move(text));
  };
  add(s.have_payload && s.payload_latency_s > s.payload_deadline_s,
      "the latest payload took " + Json().num(s.payload_latency_s, 2).take() + " s, over its " +
          Json().num(s.payload_deadline_s, 1).take() + " s deadline");
  add(s.degradation_level != "normal", "degraded: the scheduler is at " + s.degradation_level);
  add(s.deadline_misses > 0, std::to_string(s.deadline_misses) + " payload deadline misses");
  add(s.scans_dropped_ingest > 0,
      std::to_string(s.scans_dropped_ingest) + " scans dropped at ingest (no free scan slot)");
  add(s.scans_dropped_by_ladder > 0,
      std::to_string(s.scans_dropped_by_ladder) + " scans dropped by the scheduler");
  add(s.payloads_dropped > 0,
      std::to_string(s.payloads_dropped) + " payloads dropped by the scheduler");
  add(s.payloads_without_pose > 0,
      std::to_string(s.payloads_without_pose) + " payloads skipped for want of a pose");
  add(s.payload_errors > 0, std::to_string(s.payload_errors) + " payload errors");
  add(disk_known && s.disk_free_mb < s.disk_warning_free_mb,
      "disk: " + Json().num(s.disk_free_mb, 0).take() + " MB free in " + s.disk_path);
  for (const std::string& w : s.mission_warnings) warnings.push_back(w);
  j.raw(", ").key("warnings").raw("[");
  for (std::size_t i = 0; i < warnings.size(); ++i) j.raw(i ? ", " : "").str(warnings[i]);
  j.raw("]}\n");
  return j.take();
}

std::string trees_json(const LiveStatus& s, const std::vector<LiveTree>& trees,
                       const SylvaConfig& config) {
  const ReconstructionConfig& r = config.method.reconstruction;
  Json j;
  j.raw("{").key("version").integer(s.version);
  j.raw(", ").key("coverage_angle_deg").num(r.coverage_angle_rad * kDegPerRad, 1);
  j.raw(", ").key("coverage_distance_m").num(r.coverage_distance_m, 2);
  j.raw(", ").key("count").integer(std::uint64_t{trees.size()});
  j.raw(", ").key("trees").raw("[");
  for (std::size_t i = 0; i < trees.size(); ++i) {
    const LiveTree& t = trees[i];
    j.raw(i ? ",\n  " : "\n  ").raw("{").key("id").integer(std::uint64_t{t.id});
    j.raw(", ").key("state").str(t.state);
    j.raw(", ").key("x_m").num(t.tree.x_m, 3);
    j.raw(", ").key("y_m").num(t.tree.y_m, 3);
    j.raw(", ").key("z_m").num(t.tree.z_m, 3);
    j.raw(", ").key("dbh_m").num(t.tree.dbh_m, 3);
    j.raw(", ").key("height_m").num(t.tree.height_m, 2);
    j.raw(", ").key("coverage_deg").num(t.tree.coverage_deg, 1);
    j.raw(", ").key("missing_angle_deg").num(t.missing_angle_deg, 1);
    j.raw(", ").key("max_sensor_distance_m").num(t.max_sensor_distance_m, 2);
    j.raw(", ").key("missing_distance_m").num(t.missing_distance_m, 2);
    j.raw(", ").key("n_clusters").integer(std::uint64_t{t.tree.n_clusters});
    j.raw(", ").key("attempted").boolean(t.attempted).raw("}");
  }
  j.raw(trees.empty() ? "]}\n" : "\n]}\n");
  return j.take();
}

std::string trajectory_json(const LiveStatus& s, const PoseGraphView& poses, double spacing_m) {
  Json j;
  j.raw("{").key("version").integer(s.version);
  const auto keyframes = poses.keyframes();
  std::vector<Point3d> kept;
  for (std::size_t i = 0; i < keyframes.size(); ++i) {
    const Point3d& p = keyframes[i].pose.translation_m;
    const bool last = i + 1 == keyframes.size();
    if (!kept.empty() && !last &&
        std::hypot(p.x_m - kept.back().x_m, p.y_m - kept.back().y_m) < spacing_m) {
      continue;
    }
    kept.push_back(p);
  }
  j.raw(", ").key("keyframes").integer(std::uint64_t{keyframes.size()});
  j.raw(", ").key("spacing_m").num(spacing_m, 2);
  j.raw(", ").key("points").raw("[");
  for (std::size_t i = 0; i < kept.size(); ++i) {
    j.raw(i ? ", [" : "[").num(kept[i].x_m, 2).raw(", ").num(kept[i].y_m, 2).raw(", ");
    j.num(kept[i].z_m, 2).raw("]");
  }
  j.raw("]");
  j.raw(", ").key("current");
  if (kept.empty()) {
    j.raw("null");
  } else {
    j.raw("[").num(kept.back().x_m, 2).raw(", ").num(kept.back().y_m, 2).raw("]");
  }
  j.raw("}\n");
  return j.take();
}

std::string terrain_json(const LiveStatus& s, const TerrainGrid& grid, std::uint32_t max_cells) {
  const TerrainGrid g = coarse_terrain(grid, max_cells);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const float h : g.height_m) {
    if (!std::isfinite(h)) continue;
    lo = std::min(lo, double{h});
    hi = std::max(hi, double{h});
  }
  Json j;
  j.raw("{").key("version").integer(s.version);
  j.raw(", ").key("origin_x_m").num(g.origin_x_m, 2);
  j.raw(", ").key("origin_y_m").num(g.origin_y_m, 2);
  j.raw(", ").key("cell_m").num(g.resolution_m, 2);
  j.raw(", ").key("nx").integer(std::uint64_t{g.nx});
  j.raw(", ").key("ny").integer(std::uint64_t{g.ny});
  j.raw(", ").key("min_m").num(lo, 2);
  j.raw(", ").key("max_m").num(hi, 2);
  j.raw(", ").key("height_m").raw("[");
  for (std::size_t i = 0; i < g.height_m.size(); ++i) j.raw(i ? "," : "").num(g.height_m[i], 2);
  j.raw("]}\n");
  return j.take();
}

}  // namespace

TerrainGrid coarse_terrain(const TerrainGrid& grid, std::uint32_t max_cells) {
  if (grid.empty()) return {grid.origin_x_m, grid.origin_y_m, grid.resolution_m, 0, 0, {}, {}};
  max_cells = std::max<std::uint32_t>(max_cells, 1);
  const std::uint32_t step = (std::max(grid.nx, grid.ny) + max_cells - 1) / max_cells;
  if (step <= 1) return grid;
  TerrainGrid out;
  out.nx = (grid.nx + step - 1) / step;
  out.ny = (grid.ny + step - 1) / step;
  out.resolution_m = grid.resolution_m * step;
  // Each coarse node is the mean of the known fine nodes of its block, placed at the block centre.
  const double centre = 0.5 * (step - 1) * grid.resolution_m;
  out.origin_x_m = grid.origin_x_m + centre;
  out.origin_y_m = grid.origin_y_m + centre;
  out.height_m.assign(static_cast<std::size_t>(out.nx) * out.ny,
                      std::numeric_limits<float>::quiet_NaN());
  for (std::uint32_t cy = 0; cy < out.ny; ++cy) {
    for (std::uint32_t cx = 0; cx < out.nx; ++cx) {
      double sum = 0.0;
      std::uint32_t n = 0;
      for (std::uint32_t iy = cy * step; iy < std::min(grid.ny, (cy + 1) * step); ++iy) {
        for (std::uint32_t ix = cx * step; ix < std::min(grid.nx, (cx + 1) * step); ++ix) {
          const float h = grid.node(ix, iy);
          if (!std::isfinite(h)) continue;
          sum += h;
          ++n;
        }
      }
      if (n > 0) {
        out.height_m[static_cast<std::size_t>(cy) * out.nx + cx] =
            static_cast<float>(sum / static_cast<double>(n));
      }
    }
  }
  return out;
}

std::vector<LiveTree> live_trees(const MissionState& state, const SylvaConfig& config) {
  const ReconstructionConfig& r = config.method.reconstruction;
  std::vector<LiveTree> out;
  for (const TreeRecord& t : state.trees->trees()) {
    if (!t.alive) continue;
    const Coverage coverage = state.trees->coverage(t.id, *state.poses);
    std::optional<exports::ExportTree> e = export_tree(state, t, config, &coverage);
    if (!e) continue;
    LiveTree live;
    live.id = t.id;
    live.attempted = t.reconstructed;
    live.max_sensor_distance_m = coverage.max_sensor_distance_m;
    live.missing_angle_deg = std::max(0.0, r.coverage_angle_rad - coverage.angle_rad) * kDegPerRad;
    live.missing_distance_m = std::max(0.0, r.coverage_distance_m - coverage.max_sensor_distance_m);
    if (e->reconstructed) {
      live.state = "reconstructed";
      live.missing_angle_deg = live.missing_distance_m = 0.0;
    } else if (live.missing_angle_deg > 0.0 || live.missing_distance_m > 0.0) {
      live.state = "waiting";
    } else {
      live.state = "detected";
    }
    live.tree = std::move(*e);
    live.tree.curve.clear();  // not drawn
    out.push_back(std::move(live));
  }
  return out;
}

LiveViewDocumentsText build_live_view(const MissionState& state, const LiveStatus& status,
                                      const SylvaConfig& config) {
  const std::vector<LiveTree> trees = live_trees(state, config);
  const LiveViewConfig& v = config.drivers.live_view;
  LiveViewDocumentsText d;
  d.status_json = status_json(status, count(trees));
  d.trees_json = trees_json(status, trees, config);
  d.trajectory_json = trajectory_json(status, *state.poses, v.trajectory_spacing_m);
  d.terrain_json = terrain_json(status, *state.terrain,
                                static_cast<std::uint32_t>(std::max(v.terrain_max_cells, 1)));
  return d;
}

}  // namespace sylva
