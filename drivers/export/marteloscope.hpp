// The marteloscope: everything the forester takes home from one mission, as plain data.
//
// A Marteloscope is filled by the pipeline (rt/pipeline/marteloscope_adapter.hpp) from a Mission
// or from a tree store, and written by the exporters of drivers/export/ (CSV, GeoPackage, LAS,
// PLY meshes, GeoTIFF). It uses core/base types only, so the writers need nothing of the
// algorithms. Geometry is held in the map frame (double, local metres); every writer adds
// `origin_m` to reach the output coordinates (a cloud's UTM origin; zero for a simulated plot),
// and the local "plot" coordinates are the map-frame ones.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/base/types.hpp"

namespace sylva::exports {

/// One row of a tree's stem curve: height above its base, centre (map frame) and diameter.
struct StemCurvePoint {
  double h_m = 0.0;
  double x_m = 0.0;
  double y_m = 0.0;
  double z_m = 0.0;  ///< absolute height of the slice (base terrain + h_m)
  double diameter_m = 0.0;
};

/// A tree with all its traits. Traits of a tree not yet reconstructed are NaN (written empty).
struct ExportTree {
  std::uint32_t id = 0;
  bool reconstructed = false;
  double x_m = 0.0;  ///< map frame: stem base when reconstructed, else the cluster mean
  double y_m = 0.0;
  double z_m = 0.0;  ///< terrain under the stem (NaN unknown)
  double dbh_m = 0.0;
  double height_m = 0.0;
  double stem_height_m = 0.0;
  double lean_deg = 0.0;
  double stem_volume_m3 = 0.0;
  double crown_area_m2 = 0.0;
  double crown_volume_m3 = 0.0;
  double coverage_deg = 0.0;
  std::uint32_t n_clusters = 0;
  double quality = 0.0;  ///< share of the slices fitted
  std::string species;   ///< left empty: the forester fills it in
  std::vector<StemCurvePoint> curve;
  /// The crown's outline: XY convex hull of the canopy points (map frame, z = their mean
  /// height), counter-clockwise, not closed; empty when the tree has no canopy points.
  std::vector<Point3d> crown_outline;
};

/// A triangle mesh belonging to one tree (or to none: tree_id = kNoTree).
struct MeshPart {
  static constexpr std::uint32_t kNoTree = 0xFFFFFFFFu;
  std::uint32_t tree_id = kNoTree;
  std::vector<Point3d> vertices;                    ///< map frame
  std::vector<std::array<std::uint32_t, 3>> faces;  ///< counter-clockwise seen from outside
};

/// The global terrain as a raster of node heights (map frame), row-major from (origin_x, origin_y)
/// growing in x then y; NaN where unknown.
struct TerrainRaster {
  double origin_x_m = 0.0;
  double origin_y_m = 0.0;
  double resolution_m = 1.0;
  std::uint32_t nx = 0;
  std::uint32_t ny = 0;
  std::vector<float> height_m;
};

struct Marteloscope {
  /// "local" (a plot frame in metres) or "EPSG:nnnn".
  std::string crs = "local";
  /// Added to every map-frame coordinate in the outputs.
  Point3d origin_m{};
  std::vector<ExportTree> trees;
  std::vector<MeshPart> stem_meshes;   ///< frustum stacks, one part per reconstructed tree
  std::vector<MeshPart> crown_meshes;  ///< 3-D convex hulls of the canopies
  std::vector<Point3d> trajectory;     ///< sensor path, map frame, in time order
  std::vector<Point3d> plot_outline;   ///< counter-clockwise polygon, not closed
  TerrainRaster terrain;
  /// The segmented tree points (map frame, relative: float) and the tree each belongs to.
  std::vector<Point3f> points;
  std::vector<std::uint32_t> point_tree_ids;
};

}  // namespace sylva::exports
