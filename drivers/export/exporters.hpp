// Writers of the marteloscope files that need no third-party library: the CSV tables, the PLY
// meshes and the LAS 1.4 cloud of segmented tree points. Every file is written atomically
// (atomic_file.hpp). Formats: docs/FORMATS.md; choices: docs/EXPORTS.md.
#pragma once

#include <cstddef>
#include <span>
#include <string>

#include "core/base/result.hpp"
#include "drivers/export/marteloscope.hpp"

namespace sylva::exports {

/// The trees.csv header: the tree-manager columns, then species (empty) and plot coordinates.
inline constexpr const char* kTreesCsvHeader =
    "tree_id,x_m,y_m,z_m,dbh_m,height_m,stem_height_m,lean_deg,stem_volume_m3,crown_area_m2,"
    "crown_volume_m3,coverage_deg,n_clusters,reconstructed,quality,species,plot_x_m,plot_y_m";

/// trees.csv (see kTreesCsvHeader): x_m y_m z_m in output coordinates (map + origin), plot_x_m
/// plot_y_m in the local plot frame; traits of trees not reconstructed are empty.
Status write_trees_csv(const std::string& path, const Marteloscope& m);
/// stem_curve.csv: tree_id,h_m,x_m,y_m,diameter_m (output coordinates).
Status write_stem_curve_csv(const std::string& path, const Marteloscope& m);
/// terrain.csv: x_m,y_m,z_m of every known terrain node (output coordinates).
Status write_terrain_csv(const std::string& path, const Marteloscope& m);
/// trajectory.csv: x_m,y_m,z_m of the sensor path (output coordinates).
Status write_trajectory_csv(const std::string& path, const Marteloscope& m);

/// A mesh PLY (binary little-endian): vertex x y z as double (output coordinates), face
/// vertex_indices (uchar count, uint indices) and an int `tree_id` per face (-1 for none).
Status write_mesh_ply(const std::string& path, std::span<const MeshPart> parts,
                      const Point3d& origin_m);
/// The terrain raster as a mesh: two triangles per grid cell whose four nodes are known.
MeshPart terrain_mesh(const TerrainRaster& terrain);

/// trees.las: LAS 1.4 point format 6 of the segmented tree points with the uint32 extra-bytes
/// field `tree_id` (LASF_Spec record 4); offset = origin_m, scale 1 mm. Streamed to the file in
/// chunks of kLasChunkPoints records (the bytes io::encode_las would give), so its memory does
/// not grow with the cloud.
Status write_trees_las(const std::string& path, const Marteloscope& m);
inline constexpr std::size_t kLasChunkPoints = 65'536;  ///< 2.2 MB of records per write

}  // namespace sylva::exports
