// The configuration schema and its strict TOML loader (see config_loader.hpp).
//
// Each key is one Field: where it lives, its type and range, a help text, and how to read it
// into and write it from SylvaConfig. Adding a parameter means adding one line to schema().
#include "rt/pipeline/config_loader.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include "drivers/can/can_mapping.hpp"

namespace sylva {
namespace {

struct ReadContext {
  const std::string& file;
  const std::string& key;  // full dotted key
  std::uint32_t line;
};

Error config_error(const ReadContext& ctx, const std::string& expected, const std::string& found) {
  std::ostringstream out;
  out << ctx.file << ":" << ctx.line << ": key '" << ctx.key << "': expected " << expected
      << ", found " << found;
  return fail(ErrorCode::kConfig, out.str());
}

std::string describe_node(const toml::node& node) {
  std::ostringstream out;
  switch (node.type()) {
    case toml::node_type::string:
      out << "the string \"" << node.as_string()->get() << "\"";
      break;
    case toml::node_type::integer:
      out << "the integer " << node.as_integer()->get();
      break;
    case toml::node_type::floating_point:
      out << "the number " << node.as_floating_point()->get();
      break;
    case toml::node_type::boolean:
      out << "the boolean " << (node.as_boolean()->get() ? "true" : "false");
      break;
    case toml::node_type::array:
      out << "an array";
      break;
    case toml::node_type::table:
      out << "a table";
      break;
    default:
      out << "a date or time";
      break;
  }
  return out.str();
}

std::string format_real(double value) {
  std::ostringstream out;
  out.precision(15);
  out << value;
  std::string s = out.str();
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string range_text(double min, double max) {
  return "[" + format_real(min) + ", " + format_real(max) + "]";
}

using Reader = std::function<Status(const toml::node&, SylvaConfig&, const ReadContext&)>;
using Writer = std::function<std::string(const SylvaConfig&)>;

struct Field {
  std::string section;  // dotted table path, e.g. "threads.ingest"
  std::string key;      // leaf key, unit in its name
  std::string help;
  bool required = false;
  Reader read;
  Writer write;
  [[nodiscard]] std::string full_key() const { return section.empty() ? key : section + "." + key; }
};

Result<double> read_number(const toml::node& node, double min, double max, const ReadContext& ctx) {
  double value = 0.0;
  if (const auto* f = node.as_floating_point()) {
    value = f->get();
  } else if (const auto* i = node.as_integer()) {
    value = static_cast<double>(i->get());
  } else {
    return config_error(ctx, "a number in " + range_text(min, max), describe_node(node));
  }
  if (!std::isfinite(value) || value < min || value > max) {
    return config_error(ctx, "a number in " + range_text(min, max), describe_node(node));
  }
  return value;
}

template <typename Access>
Field real(std::string section, std::string key, Access access, double min, double max,
           std::string help) {
  Field f{std::move(section), std::move(key), std::move(help), false, {}, {}};
  f.read = [access, min, max](const toml::node& node, SylvaConfig& c,
                              const ReadContext& ctx) -> Status {
    auto value = read_number(node, min, max, ctx);
    if (!value) return std::move(value).error();
    access(c) = *value;
    return {};
  };
  f.write = [access](const SylvaConfig& c) {
    return format_real(access(const_cast<SylvaConfig&>(c)));
  };
  return f;
}

template <typename Access>
Field integer(std::string section, std::string key, Access access, std::int64_t min,
              std::int64_t max, std::string help, bool required = false) {
  Field f{std::move(section), std::move(key), std::move(help), required, {}, {}};
  f.read = [access, min, max](const toml::node& node, SylvaConfig& c,
                              const ReadContext& ctx) -> Status {
    const std::string expected =
        "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
    const auto* i = node.as_integer();
    if (i == nullptr || i->get() < min || i->get() > max) {
      return config_error(ctx, expected, describe_node(node));
    }
    using T = std::remove_reference_t<decltype(access(c))>;
    access(c) = static_cast<T>(i->get());
    return {};
  };
  f.write = [access](const SylvaConfig& c) {
    return std::to_string(static_cast<std::int64_t>(access(const_cast<SylvaConfig&>(c))));
  };
  return f;
}

template <typename Access>
Field boolean(std::string section, std::string key, Access access, std::string help) {
  Field f{std::move(section), std::move(key), std::move(help), false, {}, {}};
  f.read = [access](const toml::node& node, SylvaConfig& c, const ReadContext& ctx) -> Status {
    const auto* b = node.as_boolean();
    if (b == nullptr) return config_error(ctx, "true or false", describe_node(node));
    access(c) = b->get();
    return {};
  };
  f.write = [access](const SylvaConfig& c) {
    return std::string(access(const_cast<SylvaConfig&>(c)) ? "true" : "false");
  };
  return f;
}

std::string quote(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

template <typename Access>
Field text(std::string section, std::string key, Access access, std::string help) {
  Field f{std::move(section), std::move(key), std::move(help), false, {}, {}};
  f.read = [access](const toml::node& node, SylvaConfig& c, const ReadContext& ctx) -> Status {
    const auto* s = node.as_string();
    if (s == nullptr) return config_error(ctx, "a string", describe_node(node));
    access(c) = s->get();
    return {};
  };
  f.write = [access](const SylvaConfig& c) { return quote(access(const_cast<SylvaConfig&>(c))); };
  return f;
}

template <typename E, typename Access>
Field choice(std::string section, std::string key, Access access,
             std::vector<std::pair<std::string, E>> names, std::string help) {
  std::string list;
  for (const auto& [name, value] : names) list += (list.empty() ? "" : ", ") + quote(name);
  Field f{std::move(section),
          std::move(key),
          std::move(help) + " (one of " + list + ")",
          false,
          {},
          {}};
  f.read = [access, names, list](const toml::node& node, SylvaConfig& c,
                                 const ReadContext& ctx) -> Status {
    const auto* s = node.as_string();
    if (s != nullptr) {
      for (const auto& [name, value] : names) {
        if (name == s->get()) {
          access(c) = value;
          return {};
        }
      }
    }
    return config_error(ctx, "one of " + list, describe_node(node));
  };
  f.write = [access, names](const SylvaConfig& c) {
    const E current = access(const_cast<SylvaConfig&>(c));
    for (const auto& [name, value] : names) {
      if (value == current) return quote(name);
    }
    return std::string("\"?\"");
  };
  return f;
}

template <std::size_t N, typename Access>
Field real_array(std::string section, std::string key, Access access, double min, double max,
                 std::string help) {
  Field f{std::move(section), std::move(key), std::move(help), false, {}, {}};
  f.read = [access, min, max](const toml::node& node, SylvaConfig& c,
                              const ReadContext& ctx) -> Status {
    const std::string expected =
        "an array of " + std::to_string(N) + " numbers in " + range_text(min, max);
    const auto* array = node.as_array();
    if (array == nullptr) return config_error(ctx, expected, describe_node(node));
    if (array->size() != N) {
      return config_error(ctx, expected,
                          "an array of " + std::to_string(array->size()) + " elements");
    }
    std::array<double, N> values{};
    for (std::size_t i = 0; i < N; ++i) {
      const ReadContext element{ctx.file, ctx.key + "[" + std::to_string(i) + "]",
                                (*array)[i].source().begin.line};
      auto value = read_number((*array)[i], min, max, element);
      if (!value) return std::move(value).error();
      values[i] = *value;
    }
    access(c) = values;
    return {};
  };
  f.write = [access](const SylvaConfig& c) {
    std::string out = "[";
    const auto& values = access(const_cast<SylvaConfig&>(c));
    for (std::size_t i = 0; i < N; ++i) out += (i ? ", " : "") + format_real(values[i]);
    return out + "]";
  };
  return f;
}

#define SYLVA_AT(path) \
  [](SylvaConfig & c) -> auto& { return c.path; }

void add_thread(std::vector<Field>& s, const std::string& name,
                std::function<ThreadConfig&(SylvaConfig&)> at) {
  s.push_back(integer(
      "threads." + name, "priority", [at](SylvaConfig & c) -> auto& { return at(c).priority; }, 0,
      99, "SCHED_FIFO priority of the " + name + " thread; 0 = normal scheduling"));
  s.push_back(integer(
      "threads." + name, "cpu", [at](SylvaConfig & c) -> auto& { return at(c).cpu; }, -1, 1023,
      "CPU the " + name + " thread is pinned to; -1 = any"));
}

const std::vector<Field>& schema() {
  static const std::vector<Field> fields = [] {
    constexpr double kBig = 1e9;
    std::vector<Field> s;
    s.push_back(integer(
        "", "config_version", [](SylvaConfig&) -> auto& {
          static int version = kConfigVersion;
          return version;
        },
        kConfigVersion, kConfigVersion, "format of this file", true));
    // [payload] Sec. III-A
    s.push_back(
        choice<PayloadCut>("payload", "cut", SYLVA_AT(method.payload.cut),
                           {{"path", PayloadCut::kPath}, {"time", PayloadCut::kTime}},
                           "a payload ends after path_length_m of trajectory or duration_s"));
    s.push_back(real("payload", "path_length_m", SYLVA_AT(method.payload.path_length_m), 1.0,
                     1000.0, "trajectory length per payload (paper: 20 m)"));
    s.push_back(real("payload", "duration_s", SYLVA_AT(method.payload.duration_s), 1.0, 600.0,
                     "payload duration when cut = \"time\" (paper: 19.8 s mean)"));
    s.push_back(real("payload", "voxel_size_m", SYLVA_AT(method.payload.voxel_size_m), 0.001, 1.0,
                     "voxel filter resolution (paper: 1 cm)"));
    s.push_back(real("payload", "range_crop_m", SYLVA_AT(method.payload.range_crop_m), 1.0, 300.0,
                     "points farther from the sensor are removed (paper: 20 m)"));
    s.push_back(real("payload", "min_range_m", SYLVA_AT(method.payload.min_range_m), 0.0, 10.0,
                     "returns closer than this (the carrier) are removed"));
    s.push_back(integer("payload", "max_points", SYLVA_AT(method.payload.max_points), 1000,
                        100'000'000, "capacity of one voxelised payload"));
    s.push_back(
        real("payload", "voxel_buffer_ratio", SYLVA_AT(method.payload.voxel_buffer_ratio), 1.0, 4.0,
             "voxel filter entries per max_points (slack for voxels in two unmerged runs)"));
    // [registration] not in the paper: the scans of a payload matched against each other
#define SYLVA_REG(field) SYLVA_AT(method.payload.registration.field)
    s.push_back(integer("registration", "max_iterations", SYLVA_REG(max_iterations), 0, 100,
                        "Gauss-Newton steps matching a scan to the payload's earlier scans (0: "
                        "the odometry alone places the scans, as in the paper)"));
    s.push_back(real("registration", "map_voxel_m", SYLVA_REG(map_voxel_m), 0.02, 2.0,
                     "voxel of the payload's plane map"));
    s.push_back(real("registration", "max_range_m", SYLVA_REG(max_range_m), 1.0, 300.0,
                     "points farther from the sensor are neither matched nor mapped"));
    s.push_back(integer("registration", "max_source_points", SYLVA_REG(max_source_points), 10,
                        1'000'000, "points of a scan matched against the map"));
    s.push_back(integer("registration", "max_map_points_per_scan",
                        SYLVA_REG(max_map_points_per_scan), 10, 10'000'000,
                        "points of a scan put into the map"));
    s.push_back(integer("registration", "map_max_voxels", SYLVA_REG(map_max_voxels), 1024, 1U << 30,
                        "capacity of the plane map (a power of two)"));
    s.push_back(integer("registration", "min_voxel_points", SYLVA_REG(min_voxel_points), 3, 100000,
                        "points a voxel needs before its plane is used"));
    s.push_back(real("registration", "max_flatness", SYLVA_REG(max_flatness), 0.0, 1.0,
                     "a voxel is a plane when its smallest covariance eigenvalue is at most this "
                     "share of the middle one"));
    s.push_back(real("registration", "min_planarity", SYLVA_REG(min_planarity), 0.0, 1.0,
                     "a voxel is a plane only when its middle covariance eigenvalue is at least "
                     "this share of the largest (the points of one laser ring form a line)"));
    s.push_back(real("registration", "min_constraint_ratio", SYLVA_REG(min_constraint_ratio), 0.0,
                     1.0,
                     "a direction a scan constrains less than this share of its best-constrained "
                     "one keeps its correction (a bare floor fixes no x, y or yaw)"));
    s.push_back(real("registration", "max_match_distance_m", SYLVA_REG(max_match_distance_m), 0.001,
                     10.0, "a point farther from every plane's centre is not matched"));
    s.push_back(real("registration", "kernel_m", SYLVA_REG(kernel_m), 0.0001, 10.0,
                     "Geman-McClure scale of the point-to-plane distance"));
    s.push_back(integer("registration", "min_matches", SYLVA_REG(min_matches), 1, 10'000'000,
                        "a scan matching fewer planes keeps the previous scan's correction"));
    s.push_back(real("registration", "max_step_m", SYLVA_REG(max_step_m), 0.0001, 100.0,
                     "a scan whose correction moves its sensor farther than this from the "
                     "previous scan's keeps the previous correction"));
#undef SYLVA_REG
    // [terrain] Sec. III-B, CSF
    s.push_back(real("terrain", "cloth_resolution_m", SYLVA_AT(method.terrain.cloth_resolution_m),
                     0.05, 10.0, "cloth grid spacing"));
    s.push_back(integer("terrain", "rigidness", SYLVA_AT(method.terrain.rigidness), 1, 3,
                        "cloth rigidness: 1 steep slopes, 2 relief, 3 flat (Zhang et al. 2016)"));
    s.push_back(real("terrain", "time_step_s", SYLVA_AT(method.terrain.time_step_s), 0.01, 2.0,
                     "cloth simulation time step"));
    s.push_back(real("terrain", "class_threshold_m", SYLVA_AT(method.terrain.class_threshold_m),
                     0.01, 10.0, "points within this height of the cloth are ground"));
    s.push_back(integer("terrain", "iterations", SYLVA_AT(method.terrain.iterations), 1, 10'000,
                        "maximum cloth simulation iterations"));
    s.push_back(boolean("terrain", "slope_smoothing", SYLVA_AT(method.terrain.slope_smoothing),
                        "post-process steep slopes (Zhang et al. 2016)"));
    s.push_back(integer("terrain", "max_cloth_cells", SYLVA_AT(method.terrain.max_cloth_cells), 100,
                        100'000'000, "guard: a bounding box needing more cloth cells is an error"));
    s.push_back(real("terrain", "grid_resolution_m", SYLVA_AT(method.terrain.grid_resolution_m),
                     0.05, 10.0, "local terrain grid kept per payload"));
    // [segmentation] Sec. III-C
    s.push_back(real_array<3>("segmentation", "band_low_m",
                              SYLVA_AT(method.segmentation.band_low_m), 0.0, 50.0,
                              "lower edges of the three height bands above terrain"));
    s.push_back(real_array<3>("segmentation", "band_high_m",
                              SYLVA_AT(method.segmentation.band_high_m), 0.0, 50.0,
                              "upper edges of the three height bands above terrain"));
    s.push_back(real("segmentation", "dbscan_eps_m", SYLVA_AT(method.segmentation.dbscan_eps_m),
                     0.005, 5.0, "DBSCAN neighbourhood radius"));
    s.push_back(integer("segmentation", "dbscan_min_points",
                        SYLVA_AT(method.segmentation.dbscan_min_points), 1, 10'000,
                        "DBSCAN core-point neighbour count"));
    s.push_back(integer("segmentation", "min_cluster_points",
                        SYLVA_AT(method.segmentation.min_cluster_points), 1, 1'000'000,
                        "smaller band clusters are not fitted"));
    s.push_back(real("segmentation", "cylinder_slice_thickness_m",
                     SYLVA_AT(method.segmentation.cylinder_slice_thickness_m), 0.01, 2.0,
                     "slices at band bottom and top for the two cylinder circles"));
    s.push_back(real("segmentation", "min_radius_m", SYLVA_AT(method.segmentation.min_radius_m),
                     0.005, 5.0, "smallest stem radius considered"));
    s.push_back(real("segmentation", "max_radius_m", SYLVA_AT(method.segmentation.max_radius_m),
                     0.01, 5.0, "largest stem radius considered"));
    s.push_back(real("segmentation", "max_tilt_deg", SYLVA_AT(method.segmentation.max_tilt_deg),
                     0.0, 89.0, "largest axis tilt from vertical"));
    s.push_back(real("segmentation", "min_arc_deg", SYLVA_AT(method.segmentation.min_arc_deg), 0.0,
                     360.0,
                     "each band-cylinder circle must trace an unbroken arc this wide through its "
                     "slice's points (paper: 0, no such test)"));
    s.push_back(
        choice<FitnessScore>("segmentation", "fitness", SYLVA_AT(method.segmentation.fitness),
                             {{"paper_eq1", FitnessScore::kPaperEq1},
                              {"published_surface_share", FitnessScore::kPublishedSurfaceShare}},
                             "cylinder fitness score"));
    s.push_back(real("segmentation", "min_fitness", SYLVA_AT(method.segmentation.min_fitness), 0.0,
                     1e6, "cylinders scoring lower are rejected"));
    s.push_back(real("segmentation", "nms_radius_m", SYLVA_AT(method.segmentation.nms_radius_m),
                     0.01, 20.0, "non-maximum suppression radius in XY"));
    s.push_back(integer("segmentation", "min_supporting_bands",
                        SYLVA_AT(method.segmentation.min_supporting_bands), 1, 3,
                        "bands whose candidates must agree on an axis (paper: 1)"));
    s.push_back(real("segmentation", "band_support_min_distance_m",
                     SYLVA_AT(method.segmentation.band_support_min_distance_m), 0.0, 5.0,
                     "band candidates whose axes are this close (or their mean radius) agree"));
    s.push_back(real("segmentation", "assignment_max_distance_m",
                     SYLVA_AT(method.segmentation.assignment_max_distance_m), 0.01, 50.0,
                     "points farther from every axis stay unassigned"));
    s.push_back(
        integer("segmentation", "max_band_points", SYLVA_AT(method.segmentation.max_band_points),
                1000, 100'000'000,
                "capacity of one height band (DBSCAN); a larger band is thinned evenly, counted"));
    s.push_back(integer("segmentation", "band_point_stride",
                        SYLVA_AT(method.segmentation.band_point_stride), 1, 64,
                        "DBSCAN and the band cylinders take every n-th band point, their point "
                        "counts divided by n (paper: 1, every point)"));
    // [rht] Sec. III-E
    s.push_back(integer("rht", "iterations", SYLVA_AT(method.rht.iterations), 1, 1'000'000,
                        "triplets sampled per circle (paper: 500)"));
    s.push_back(real("rht", "vote_sphere_radius_m", SYLVA_AT(method.rht.vote_sphere_radius_m),
                     0.0005, 1.0, "radius of the densest sphere in Hough space"));
    s.push_back(integer("rht", "density_neighbours", SYLVA_AT(method.rht.density_neighbours), 1, 64,
                        "k nearest neighbours for the density weight"));
    s.push_back(integer("rht", "seed", SYLVA_AT(method.rht.seed), 0,
                        std::numeric_limits<std::int64_t>::max(),
                        "random seed (results are reproducible)"));
    // [reconstruction] Sec. III-D/E
    s.push_back(real("reconstruction", "coverage_distance_m",
                     SYLVA_AT(method.reconstruction.coverage_distance_m), 0.0, 1000.0,
                     "a tree is reconstructed once the sensor was this far from it (paper: 10 m)"));
    s.push_back(real("reconstruction", "coverage_angle_rad",
                     SYLVA_AT(method.reconstruction.coverage_angle_rad), 0.0, 6.283185307179586,
                     "... and has seen it from this angle (paper: pi)"));
    s.push_back(real("reconstruction", "slice_spacing_m",
                     SYLVA_AT(method.reconstruction.slice_spacing_m), 0.05, 10.0,
                     "height between stem slices"));
    s.push_back(real("reconstruction", "slice_thickness_m",
                     SYLVA_AT(method.reconstruction.slice_thickness_m), 0.01, 5.0,
                     "thickness of a stem slice"));
    s.push_back(real("reconstruction", "first_slice_height_m",
                     SYLVA_AT(method.reconstruction.first_slice_height_m), 0.0, 10.0,
                     "height of the lowest slice above terrain"));
    s.push_back(real("reconstruction", "max_centre_step_m",
                     SYLVA_AT(method.reconstruction.max_centre_step_m), 0.001, 5.0,
                     "a slice centre may move this much from the previous one"));
    s.push_back(real("reconstruction", "radius_window_low",
                     SYLVA_AT(method.reconstruction.radius_window_low), 0.1, 1.0,
                     "smallest radius as a fraction of the previous slice's"));
    s.push_back(real("reconstruction", "radius_window_high",
                     SYLVA_AT(method.reconstruction.radius_window_high), 1.0, 10.0,
                     "largest radius as a fraction of the previous slice's"));
    s.push_back(integer("reconstruction", "max_slice_failures",
                        SYLVA_AT(method.reconstruction.max_slice_failures), 1, 1000,
                        "stop climbing the stem after this many failed slices"));
    s.push_back(real("reconstruction", "dbh_height_m", SYLVA_AT(method.reconstruction.dbh_height_m),
                     0.1, 10.0, "breast height above terrain (1.3 m)"));
    s.push_back(real("reconstruction", "min_listed_dbh_m",
                     SYLVA_AT(method.reconstruction.min_listed_dbh_m), 0.0, 2.0,
                     "trees with a smaller DBH estimate are not listed (caliper limit)"));
    s.push_back(real("reconstruction", "sapling_max_stem_height_m",
                     SYLVA_AT(method.reconstruction.sapling_max_stem_height_m), 0.0, 100.0,
                     "a tree thinner than sapling_max_dbh_m whose stem ends lower is not listed"));
    s.push_back(real("reconstruction", "sapling_max_dbh_m",
                     SYLVA_AT(method.reconstruction.sapling_max_dbh_m), 0.0, 2.0,
                     "... (a sapling; 0 for either disables the rule)"));
    s.push_back(boolean("reconstruction", "caliper_reads_cylinders",
                        SYLVA_AT(method.reconstruction.caliper_reads_cylinders),
                        "a tree thinner than sapling_max_dbh_m is listed only when its "
                        "segmentation cylinders reach min_listed_dbh_m too"));
    s.push_back(integer("reconstruction", "min_listed_payloads",
                        SYLVA_AT(method.reconstruction.min_listed_payloads), 1, 1000,
                        "in a mission of at least this many payloads, a tree needs clusters from "
                        "this many to be listed (paper: 1)"));
    s.push_back(choice<CircleFitterKind>("reconstruction", "fitter",
                                         SYLVA_AT(method.reconstruction.fitter),
                                         {{"rht", CircleFitterKind::kRht},
                                          {"ransac_density", CircleFitterKind::kRansacDensity},
                                          {"ransac", CircleFitterKind::kRansac},
                                          {"hough", CircleFitterKind::kHough}},
                                         "robust circle fitter"));
    s.push_back(real("reconstruction", "canopy_min_height_m",
                     SYLVA_AT(method.reconstruction.canopy_min_height_m), 0.0, 100.0,
                     "canopy points are this far above the terrain"));
    s.push_back(real("reconstruction", "canopy_axis_distance_diameters",
                     SYLVA_AT(method.reconstruction.canopy_axis_distance_diameters), 0.0, 100.0,
                     "... and farther than this many stem diameters from the axis"));
    s.push_back(real("reconstruction", "refine_max_drift_m",
                     SYLVA_AT(method.reconstruction.refine_max_drift_m), 0.0, 1.0,
                     "the trimmed circle may move this far from the robust one"));
    s.push_back(real("reconstruction", "refine_max_drift_fraction",
                     SYLVA_AT(method.reconstruction.refine_max_drift_fraction), 0.0, 10.0,
                     "... or this share of its radius when larger"));
    s.push_back(real("reconstruction", "prior_min_reach_m",
                     SYLVA_AT(method.reconstruction.prior_min_reach_m), 0.0, 10.0,
                     "first slices: centre within this of the segmentation prior"));
    s.push_back(real("reconstruction", "prior_radius_low",
                     SYLVA_AT(method.reconstruction.prior_radius_low), 0.01, 1.0,
                     "... radius at least this fraction of the prior's"));
    s.push_back(real("reconstruction", "prior_radius_high",
                     SYLVA_AT(method.reconstruction.prior_radius_high), 1.0, 100.0,
                     "... and at most this multiple of it"));
    s.push_back(real("reconstruction", "axis_tolerance_min_m",
                     SYLVA_AT(method.reconstruction.axis_tolerance_min_m), 0.0, 10.0,
                     "circles farther than this from the stem axis are dropped"));
    s.push_back(real("reconstruction", "axis_tolerance_fraction",
                     SYLVA_AT(method.reconstruction.axis_tolerance_fraction), 0.0, 10.0,
                     "... or this share of their radius when larger"));
    s.push_back(real("reconstruction", "min_silhouette_fraction",
                     SYLVA_AT(method.reconstruction.min_silhouette_fraction), 0.0, 1.0,
                     "a cluster's slice circle needs points across this share of its diameter "
                     "(paper: 0, no such test)"));
    s.push_back(real("reconstruction", "min_arc_deg", SYLVA_AT(method.reconstruction.min_arc_deg),
                     0.0, 360.0,
                     "a cluster's slice circle must trace an unbroken arc this wide through its "
                     "points (paper: 0, no such test)"));
    s.push_back(boolean("reconstruction", "align_clusters_on_axis",
                        SYLVA_AT(method.reconstruction.align_clusters_on_axis),
                        "each cluster moves so its breast-height axis point lies on its tree's "
                        "axis point before the slices are cut (paper: false, per-slice "
                        "alignment only)"));
    s.push_back(real("reconstruction", "max_lean_deg", SYLVA_AT(method.reconstruction.max_lean_deg),
                     0.0, 45.0,
                     "slice tracking follows the stem axis up to this lean (paper: 0, vertical "
                     "windows and slices)"));
    s.push_back(integer("reconstruction", "max_tree_points",
                        SYLVA_AT(method.reconstruction.max_tree_points), 1000, 1'000'000'000,
                        "points of one tree's clusters a reconstruction takes (12 B each)"));
    s.push_back(integer("reconstruction", "reserved_curve_trees",
                        SYLVA_AT(method.reconstruction.reserved_curve_trees), 1, 10'000'000,
                        "trees whose stem curves have room from the start (4 KiB each)"));
    // [tree_manager] Sec. III-D
    s.push_back(real("tree_manager", "association_radius_m",
                     SYLVA_AT(method.tree_manager.association_radius_m), 0.01, 10.0,
                     "a cluster joins a tree this close"));
    s.push_back(real("tree_manager", "association_max_radius_ratio",
                     SYLVA_AT(method.tree_manager.association_max_radius_ratio), 0.0, 100.0,
                     "a cluster joins, and after a realignment a tree merges with, only a tree "
                     "whose mean radius is within this factor of its own (0: any radius, the "
                     "paper)"));
    s.push_back(real("tree_manager", "merge_distance_m",
                     SYLVA_AT(method.tree_manager.merge_distance_m), 0.0, 10.0,
                     "trees closer than this after realignment merge"));
    s.push_back(real("tree_manager", "stem_merge_dbh_tolerance_fraction",
                     SYLVA_AT(method.tree_manager.stem_merge_dbh_tolerance_fraction), 0.0, 1.0,
                     "fitted stems within association_radius_m whose DBH differ by at most this "
                     "fraction, never seen by one payload together, merge (0: off; paper: 0)"));
    s.push_back(real("tree_manager", "cluster_quantum_m",
                     SYLVA_AT(method.tree_manager.cluster_quantum_m), 0.0001, 0.01,
                     "quantisation step of stored cluster points"));
    s.push_back(integer("tree_manager", "max_trees", SYLVA_AT(method.tree_manager.max_trees), 1,
                        10'000'000, "capacity of the tree database"));
    s.push_back(integer("tree_manager", "max_clusters", SYLVA_AT(method.tree_manager.max_clusters),
                        1, 100'000'000, "capacity of stored clusters"));
    s.push_back(integer("tree_manager", "max_cluster_points",
                        SYLVA_AT(method.tree_manager.max_cluster_points), 1000, 2'000'000'000,
                        "capacity of stored cluster points (6 bytes each)"));
    s.push_back(real("tree_manager", "realign_min_shift_m",
                     SYLVA_AT(method.tree_manager.realign_min_shift_m), 0.0, 10.0,
                     "re-pose clusters when their keyframe moved at least this much"));
    s.push_back(real("tree_manager", "rigid_follow_tolerance_m",
                     SYLVA_AT(method.tree_manager.rigid_follow_tolerance_m), 0.0, 1.0,
                     "a tree whose clusters moved alike within this keeps its result, moved"));
    // [global_terrain]
    s.push_back(real("global_terrain", "grid_resolution_m",
                     SYLVA_AT(method.global_terrain.grid_resolution_m), 0.01, 10.0,
                     "spacing of the vertical rays of the global terrain"));
    s.push_back(integer("global_terrain", "max_cells", SYLVA_AT(method.global_terrain.max_cells), 1,
                        1'000'000'000, "capacity of the global terrain grid"));
    s.push_back(integer("global_terrain", "max_local_terrains",
                        SYLVA_AT(method.global_terrain.max_local_terrains), 1, 1'000'000,
                        "local terrains (payloads) reserved for at start-up"));
    s.push_back(real("global_terrain", "unsupported_node_weight",
                     SYLVA_AT(method.global_terrain.unsupported_node_weight), 0.0, 1.0,
                     "weight factor of a local node with no ground points (paper: 1)"));
    // [scheduler] Sec. IV-E
    s.push_back(real(
        "scheduler", "payload_deadline_s", SYLVA_AT(runtime.scheduler.payload_deadline_s), 0.01,
        3600.0, "from payload completion to its clusters in the tree database (paper: 19.8 s)"));
    s.push_back(real("scheduler", "degrade_at_fraction",
                     SYLVA_AT(runtime.scheduler.degrade_at_fraction), 0.05, 1.0,
                     "degradation starts when projected time passes this share of the deadline"));
    s.push_back(integer("scheduler", "degraded_rht_iterations",
                        SYLVA_AT(runtime.scheduler.degraded_rht_iterations), 1, 1'000'000,
                        "RHT triplets once degraded"));
    s.push_back(integer("scheduler", "payload_queue_depth",
                        SYLVA_AT(runtime.scheduler.payload_queue_depth), 1, 1024,
                        "payloads waiting for the payload worker"));
    s.push_back(real("scheduler", "recover_below_fraction",
                     SYLVA_AT(runtime.scheduler.recover_below_fraction), 0.0, 1.0,
                     "step back down the ladder when a payload took less than this share"));
    s.push_back(real("scheduler", "reconstruction_budget_s",
                     SYLVA_AT(runtime.scheduler.reconstruction_budget_s), 0.0, 3600.0,
                     "reconstructions after a payload stop after this long, the rest follow later "
                     "(0 = no limit; not in lockstep)"));
    s.push_back(boolean("scheduler", "follow_rigid_moves",
                        SYLVA_AT(runtime.scheduler.follow_rigid_moves),
                        "a tree whose clusters a pose-graph update moves by one translation keeps "
                        "its result, moved (not in lockstep)"));
    s.push_back(integer("scheduler", "segmentation_threads",
                        SYLVA_AT(runtime.scheduler.segmentation_threads), 1, 64,
                        "threads for a payload's cylinder fits and assignment, and for "
                        "reconstruction passes without a budget (1 = the payload worker alone; "
                        "results identical for any count)"));
    s.push_back(choice<FaultStage>("scheduler", "fault_stage",
                                   SYLVA_AT(runtime.scheduler.fault_stage),
                                   {{"none", FaultStage::kNone},
                                    {"ingest", FaultStage::kIngest},
                                    {"payload", FaultStage::kPayload},
                                    {"reconstruction", FaultStage::kReconstruction}},
                                   "TEST ONLY: the stage the fault injection slows"));
    s.push_back(real("scheduler", "fault_delay_ms", SYLVA_AT(runtime.scheduler.fault_delay_ms), 0.0,
                     3'600'000.0,
                     "TEST ONLY: delay per scan, payload or reconstruction of the faulty stage"));
    s.push_back(integer("scheduler", "fault_first_payload",
                        SYLVA_AT(runtime.scheduler.fault_first_payload), 0, 100'000'000,
                        "TEST ONLY: first payload the fault affects"));
    s.push_back(integer("scheduler", "fault_payload_count",
                        SYLVA_AT(runtime.scheduler.fault_payload_count), 0, 100'000'000,
                        "TEST ONLY: payloads the fault lasts; 0 = to the end"));
    // [memory]
    s.push_back(real("memory", "memory_budget_mb", SYLVA_AT(runtime.memory.memory_budget_mb), 16.0,
                     kBig, "every buffer is sized at start-up and must fit in this"));
    s.push_back(integer("memory", "scan_slots", SYLVA_AT(runtime.memory.scan_slots), 2, 65'536,
                        "revolutions buffered between ingest and accumulator"));
    s.push_back(integer("memory", "max_points_per_scan",
                        SYLVA_AT(runtime.memory.max_points_per_scan), 1024, 10'000'000,
                        "capacity of one revolution"));
    s.push_back(integer("memory", "packet_slots", SYLVA_AT(runtime.memory.packet_slots), 16,
                        1'048'576, "UDP packets buffered before decoding"));
    s.push_back(boolean("memory", "lock_memory", SYLVA_AT(runtime.memory.lock_memory),
                        "mlockall and pre-fault at start-up"));
    s.push_back(integer("memory", "graph_slots", SYLVA_AT(runtime.memory.graph_slots), 1, 1024,
                        "pose-graph updates buffered between ingest and mission"));
    s.push_back(integer("memory", "max_pose_samples", SYLVA_AT(runtime.memory.max_pose_samples), 16,
                        100'000'000, "odometry samples (20 Hz) the pose view reserves"));
    s.push_back(integer("memory", "max_keyframes", SYLVA_AT(runtime.memory.max_keyframes), 16,
                        10'000'000, "keyframes of one pose-graph update"));
    s.push_back(integer("memory", "malloc_mmap_threshold_kb",
                        SYLVA_AT(runtime.memory.malloc_mmap_threshold_kb), 0, 32'768,
                        "allocations from this size on get their own mapping, returned when "
                        "freed; 0 = glibc's growing default"));
    // [sources]
    s.push_back(
        choice<SourceBackend>("sources", "backend", SYLVA_AT(runtime.sources.backend),
                              {{"replay", SourceBackend::kReplay}, {"live", SourceBackend::kLive}},
                              "where the daemon's packets and poses come from"));
    s.push_back(text("sources", "replay_path", SYLVA_AT(runtime.sources.replay_path),
                     "recording of the replay back-end (sylva run --replay overrides)"));
    s.push_back(real("sources", "replay_speed", SYLVA_AT(runtime.sources.replay_speed), 0.0, 1000.0,
                     "replay speed: 1 = real time, 0 = lockstep (--speed overrides)"));
    s.push_back(real("sources", "live_idle_end_s", SYLVA_AT(runtime.sources.live_idle_end_s), 0.0,
                     86'400.0,
                     "live back-end: end the mission after this long without a packet or pose; "
                     "0 = never"));
    // [budgets] what `sylva bench deadline --check` enforces; negative = unchecked
    s.push_back(real("budgets", "payload_latency_p50_s",
                     SYLVA_AT(runtime.budgets.payload_latency_p50_s), -1.0, kBig,
                     "median payload completion -> clusters in the tree database"));
    s.push_back(real("budgets", "payload_latency_p99_s",
                     SYLVA_AT(runtime.budgets.payload_latency_p99_s), -1.0, kBig,
                     "99th percentile of the payload latency"));
    s.push_back(real("budgets", "final_reconstruction_s",
                     SYLVA_AT(runtime.budgets.final_reconstruction_s), -1.0, kBig,
                     "mission end -> last reconstruction"));
    s.push_back(real("budgets", "peak_rss_mb", SYLVA_AT(runtime.budgets.peak_rss_mb), -1.0, kBig,
                     "peak resident memory (VmHWM)"));
    s.push_back(integer("budgets", "max_deadline_misses",
                        SYLVA_AT(runtime.budgets.max_deadline_misses), -1, 1'000'000'000,
                        "payloads later than the deadline"));
    s.push_back(integer("budgets", "max_dropped_scans", SYLVA_AT(runtime.budgets.max_dropped_scans),
                        -1, 1'000'000'000, "scans ingest dropped (ring full)"));
    s.push_back(integer("budgets", "max_ingest_allocations",
                        SYLVA_AT(runtime.budgets.max_ingest_allocations), -1, 1'000'000'000,
                        "steady-state allocations of the ingest thread"));
    s.push_back(integer("budgets", "max_pipeline_allocations",
                        SYLVA_AT(runtime.budgets.max_pipeline_allocations), -1, 1'000'000'000,
                        "steady-state allocations of the mission thread"));
    add_thread(s, "ingest",
               [](SylvaConfig& c) -> ThreadConfig& { return c.runtime.threads.ingest; });
    add_thread(s, "accumulator",
               [](SylvaConfig& c) -> ThreadConfig& { return c.runtime.threads.accumulator; });
    add_thread(s, "payload_worker",
               [](SylvaConfig& c) -> ThreadConfig& { return c.runtime.threads.payload_worker; });
    add_thread(s, "reconstruction_worker", [](SylvaConfig& c) -> ThreadConfig& {
      return c.runtime.threads.reconstruction_worker;
    });
    add_thread(s, "store", [](SylvaConfig& c) -> ThreadConfig& { return c.runtime.threads.store; });
    // [lidar]
    s.push_back(choice<LidarModel>(
        "lidar", "model", SYLVA_AT(drivers.lidar.model),
        {{"xt32", LidarModel::kHesaiXt32}, {"vlp16", LidarModel::kVelodyneVlp16}}, "sensor model"));
    s.push_back(choice<ReturnMode>("lidar", "return_mode", SYLVA_AT(drivers.lidar.return_mode),
                                   {{"strongest", ReturnMode::kStrongest},
                                    {"last", ReturnMode::kLast},
                                    {"dual", ReturnMode::kDual}},
                                   "which returns are kept"));
    s.push_back(text("lidar", "calibration_file", SYLVA_AT(drivers.lidar.calibration_file),
                     "XT32 angle-correction CSV; empty = built-in nominal table"));
    s.push_back(
        text("lidar", "bind_address", SYLVA_AT(drivers.lidar.bind_address), "UDP address to bind"));
    s.push_back(integer("lidar", "data_port", SYLVA_AT(drivers.lidar.data_port), 1, 65535,
                        "UDP data port"));
    s.push_back(integer("lidar", "position_port", SYLVA_AT(drivers.lidar.position_port), 0, 65535,
                        "VLP-16 position packet port (vlp16 only); 0 = off"));
    s.push_back(integer("lidar", "receive_buffer_bytes",
                        SYLVA_AT(drivers.lidar.receive_buffer_bytes), 65536, 1 << 30,
                        "socket receive buffer"));
    s.push_back(real("lidar", "link_timeout_s", SYLVA_AT(drivers.lidar.link_timeout_s), 0.01, 60.0,
                     "no packet for this long = link lost"));
    s.push_back(integer("lidar", "receive_batch_datagrams",
                        SYLVA_AT(drivers.lidar.receive_batch_datagrams), 1, 1024,
                        "datagrams per recvmmsg call"));
    s.push_back(integer("lidar", "sequence_reset_packets",
                        SYLVA_AT(drivers.lidar.sequence_reset_packets), 64, 1'000'000'000,
                        "a sequence jump of more packets than this is a sensor restart, not loss"));
    // [poses]
    s.push_back(text("poses", "socket_path", SYLVA_AT(drivers.poses.socket_path),
                     "Unix datagram socket of the pose protocol"));
    s.push_back(integer("poses", "udp_port", SYLVA_AT(drivers.poses.udp_port), 0, 65535,
                        "> 0: receive the pose protocol on this UDP port instead of socket_path"));
    s.push_back(text("poses", "bind_address", SYLVA_AT(drivers.poses.bind_address),
                     "UDP address to bind when udp_port > 0"));
    s.push_back(integer("poses", "receive_buffer_bytes",
                        SYLVA_AT(drivers.poses.receive_buffer_bytes), 65536, 1 << 30,
                        "socket receive buffer"));
    s.push_back(real("poses", "hold_payload_without_pose_s",
                     SYLVA_AT(drivers.poses.hold_payload_without_pose_s), 0.0, 3600.0,
                     "a payload waits this long for its poses, then is skipped and counted"));
    // [output]
    s.push_back(text("output", "state_directory", SYLVA_AT(drivers.output.state_directory),
                     "tree store and exports"));
    s.push_back(text("output", "crs", SYLVA_AT(drivers.output.crs),
                     "coordinate reference system of exports: \"local\" or \"EPSG:nnnn\""));
    s.push_back(boolean("output", "export_clouds", SYLVA_AT(drivers.output.export_clouds),
                        "write trees.las (the segmented tree points) with the exports"));
    s.push_back(real("output", "plot_buffer_m", SYLVA_AT(drivers.output.plot_buffer_m), 0.0, 1000.0,
                     "plot outline: hull of the trajectory and trees grown by this"));
    // [live_view]
    s.push_back(boolean("live_view", "enabled", SYLVA_AT(drivers.live_view.enabled),
                        "sylva run serves the live view (HTTP + server-sent events)"));
    s.push_back(text("live_view", "bind_address", SYLVA_AT(drivers.live_view.bind_address),
                     "address the live view listens on (127.0.0.1 = this machine only)"));
    s.push_back(integer("live_view", "port", SYLVA_AT(drivers.live_view.port), 0, 65535,
                        "TCP port of the live view; 0 = any free port (printed at start)"));
    s.push_back(integer("live_view", "terrain_max_cells",
                        SYLVA_AT(drivers.live_view.terrain_max_cells), 1, 1000,
                        "the coarse terrain grid has at most this many cells per side"));
    s.push_back(real("live_view", "trajectory_spacing_m",
                     SYLVA_AT(drivers.live_view.trajectory_spacing_m), 0.0, 100.0,
                     "trajectory points closer than this to the previous one are thinned out"));
    s.push_back(integer("live_view", "kept_versions", SYLVA_AT(drivers.live_view.kept_versions), 1,
                        4096, "snapshots kept for requests with ?version="));
    s.push_back(real("live_view", "disk_warning_free_mb",
                     SYLVA_AT(drivers.live_view.disk_warning_free_mb), 0.0, 1e9,
                     "warn when the output folder has less free space than this"));
    s.push_back(real("live_view", "linger_s", SYLVA_AT(drivers.live_view.linger_s), 0.0, 3600.0,
                     "keep serving this long after the mission ends and the outputs are written"));
    // [can]
    s.push_back(text("can", "interface", SYLVA_AT(drivers.can.interface),
                     "robot base CAN: SocketCAN interface (\"can0\"), \"unix:/path.sock\" "
                     "(SOCK_SEQPACKET, tests and HIL replay) or \"candump:/path.log\" (log "
                     "replay); empty = no CAN"));
    s.push_back(integer("can", "status_frame_id", SYLVA_AT(drivers.can.status_frame_id), 0,
                        0x1FFFFFFF, "id of sylva's status frame (above 0x7FF: extended)"));
    s.push_back(real("can", "status_period_s", SYLVA_AT(drivers.can.status_period_s), 0.001, 60.0,
                     "sylva's status frame is sent this often"));
    s.push_back(real("can", "heartbeat_timeout_s", SYLVA_AT(drivers.can.heartbeat_timeout_s), 0.001,
                     60.0, "no heartbeat for this long = robot base lost"));
    s.push_back(text("can", "heartbeat", SYLVA_AT(drivers.can.heartbeat),
                     "signal spec \"ID BYTE_OFFSET BYTE_LENGTH le|be u|s SCALE [OFFSET]\"; empty = "
                     "unmapped"));
    s.push_back(text("can", "state", SYLVA_AT(drivers.can.state), "robot state signal spec"));
    s.push_back(
        text("can", "battery_v", SYLVA_AT(drivers.can.battery_v), "battery voltage signal spec"));
    s.push_back(text("can", "wheel_left_mps", SYLVA_AT(drivers.can.wheel_left_mps),
                     "left wheel speed signal spec"));
    s.push_back(text("can", "wheel_right_mps", SYLVA_AT(drivers.can.wheel_right_mps),
                     "right wheel speed signal spec"));
    // [gpio]
    s.push_back(text("gpio", "chip", SYLVA_AT(drivers.gpio.chip),
                     "GPIO chip (e.g. \"gpiochip0\"); empty = no GPIO"));
    s.push_back(integer("gpio", "led_line", SYLVA_AT(drivers.gpio.led_line), -1, 4095,
                        "status LED line; -1 = none"));
    s.push_back(integer("gpio", "button_line", SYLVA_AT(drivers.gpio.button_line), -1, 4095,
                        "start/stop button line; -1 = none"));
    s.push_back(integer("gpio", "pps_line", SYLVA_AT(drivers.gpio.pps_line), -1, 4095,
                        "PPS input line; -1 = none"));
    s.push_back(boolean("gpio", "led_active_low", SYLVA_AT(drivers.gpio.led_active_low),
                        "the LED lights when the line is low"));
    s.push_back(boolean("gpio", "button_active_low", SYLVA_AT(drivers.gpio.button_active_low),
                        "the button pulls the line low when pressed"));
    s.push_back(real("gpio", "button_debounce_s", SYLVA_AT(drivers.gpio.button_debounce_s), 0.0,
                     5.0, "the button must hold its level this long to count"));
    return s;
  }();
  return fields;
}

#undef SYLVA_AT

/// Checks relations between keys that single-key ranges cannot express.
Status check_cross_field(const SylvaConfig& c, const std::string& file) {
  const auto& seg = c.method.segmentation;
  for (std::size_t i = 0; i < 3; ++i) {
    if (seg.band_low_m[i] >= seg.band_high_m[i]) {
      return fail(ErrorCode::kConfig, file + ": key 'segmentation.band_low_m[" + std::to_string(i) +
                                          "]': expected below band_high_m[" + std::to_string(i) +
                                          "] (" + format_real(seg.band_high_m[i]) + "), found " +
                                          format_real(seg.band_low_m[i]));
    }
  }
  if (seg.min_radius_m >= seg.max_radius_m) {
    return fail(ErrorCode::kConfig,
                file + ": key 'segmentation.min_radius_m': expected below max_radius_m (" +
                    format_real(seg.max_radius_m) + "), found " + format_real(seg.min_radius_m));
  }
  if (c.method.payload.min_range_m >= c.method.payload.range_crop_m) {
    return fail(ErrorCode::kConfig,
                file + ": key 'payload.min_range_m': expected below range_crop_m (" +
                    format_real(c.method.payload.range_crop_m) + "), found " +
                    format_real(c.method.payload.min_range_m));
  }
  const CanConfig& can = c.drivers.can;
  for (const auto& [key, spec] :
       {std::pair<const char*, const std::string*>{"heartbeat", &can.heartbeat},
        {"state", &can.state},
        {"battery_v", &can.battery_v},
        {"wheel_left_mps", &can.wheel_left_mps},
        {"wheel_right_mps", &can.wheel_right_mps}}) {
    auto parsed = can::parse_signal_spec(*spec, file + ": key 'can." + key + "'");
    if (!parsed) return fail(ErrorCode::kConfig, parsed.error().message);
  }
  const std::string& crs = c.drivers.output.crs;
  if (crs != "local" && (crs.rfind("EPSG:", 0) != 0 || crs.size() == 5 ||
                         crs.find_first_not_of("0123456789", 5) != std::string::npos)) {
    return fail(
        ErrorCode::kConfig,
        file + ": key 'output.crs': expected \"local\" or \"EPSG:<digits>\", found " + quote(crs));
  }
  return {};
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

/// Walks every key in the document; anything not in the schema is an error.
Status check_known(const toml::table& table, const std::string& prefix,
                   const std::set<std::string>& known_keys,
                   const std::set<std::string>& known_tables, const std::string& file) {
  for (auto&& [key, node] : table) {
    const std::string full =
        prefix.empty() ? std::string(key.str()) : prefix + "." + std::string(key.str());
    if (const auto* sub = node.as_table(); sub != nullptr && known_tables.count(full) != 0) {
      if (auto status = check_known(*sub, full, known_keys, known_tables, file); !status)
        return status;
      continue;
    }
    if (node.is_table() && known_keys.count(full) == 0) {
      return fail(ErrorCode::kConfig, file + ":" + std::to_string(key.source().begin.line) +
                                          ": table '" + full +
                                          "': unknown table; `sylva config check` lists every key");
    }
    if (known_keys.count(full) == 0) {
      std::string hint;
      std::size_t best = 4;  // suggest only close spellings
      for (const auto& k : known_keys) {
        const std::size_t d = edit_distance(k, full);
        if (d < best) {
          best = d;
          hint = " (did you mean '" + k + "'?)";
        }
      }
      return fail(ErrorCode::kConfig, file + ":" + std::to_string(key.source().begin.line) +
                                          ": key '" + full + "': unknown key" + hint +
                                          "; `sylva config check` lists every key");
    }
  }
  return {};
}

}  // namespace

Result<SylvaConfig> load_config_text(std::string_view toml_text, const std::string& source_name,
                                     const LoadOptions& options) {
  toml::table document;
  try {
    document = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    return fail(ErrorCode::kConfig, source_name + ":" + std::to_string(e.source().begin.line) +
                                        ": not valid TOML: " + std::string(e.description()));
  }
  std::set<std::string> known_keys;
  std::set<std::string> known_tables;
  for (const Field& f : schema()) {
    known_keys.insert(f.full_key());
    for (std::size_t dot = f.section.find('.');; dot = f.section.find('.', dot + 1)) {
      known_tables.insert(f.section.substr(0, dot));
      if (dot == std::string::npos) break;
    }
  }
  if (auto status = check_known(document, "", known_keys, known_tables, source_name); !status) {
    return std::move(status).error();
  }

  SylvaConfig config;
  for (const Field& f : schema()) {
    const std::string full = f.full_key();
    const toml::node* node = document.at_path(full).node();
    if (node == nullptr) {
      if (f.required || options.require_every_key) {
        return fail(ErrorCode::kConfig, source_name + ":1: key '" + full +
                                            "': required key is missing; add `" + f.key + " = " +
                                            f.write(config) + "`");
      }
      continue;
    }
    const ReadContext ctx{source_name, full, node->source().begin.line};
    if (auto status = f.read(*node, config, ctx); !status) return std::move(status).error();
  }
  if (auto status = check_cross_field(config, source_name); !status)
    return std::move(status).error();
  return config;
}

Result<SylvaConfig> load_config(const std::string& path, const LoadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorCode::kIo, path + ": cannot open the configuration file for reading");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return fail(ErrorCode::kIo, path + ": read failed");
  return load_config_text(text.str(), path, options);
}

std::string format_config(const SylvaConfig& config) {
  std::ostringstream out;
  out << "# sylva effective configuration (every key, with its value in force)\n";
  std::string section = "\x01";
  for (const Field& f : schema()) {
    if (f.section != section) {
      section = f.section;
      if (!section.empty()) out << "\n[" << section << "]\n";
    }
    out << f.key << " = " << f.write(config) << "  # " << f.help << "\n";
  }
  return out.str();
}

}  // namespace sylva
