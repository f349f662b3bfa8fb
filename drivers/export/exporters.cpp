// CSV, PLY-mesh and LAS writers of the marteloscope (see exporters.hpp).
#include "drivers/export/exporters.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <vector>

#include "drivers/export/atomic_file.hpp"
#include "drivers/io/las.hpp"

namespace sylva::exports {
namespace {

std::string fmt(double v, int digits = 4) {
  if (!std::isfinite(v)) return "";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
  return buffer;
}

template <typename T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // x86-64 and aarch64 are little-endian
  out.append(bytes, sizeof(T));
}

}  // namespace

Status write_trees_csv(const std::string& path, const Marteloscope& m) {
  std::ostringstream out;
  out << kTreesCsvHeader << '\n';
  const Point3d& o = m.origin_m;
  for (const ExportTree& t : m.trees) {
    const bool r = t.reconstructed;
    out << t.id << ',' << fmt(t.x_m + o.x_m) << ',' << fmt(t.y_m + o.y_m) << ','
        << fmt(t.z_m + o.z_m) << ',' << (r ? fmt(t.dbh_m) : "") << ','
        << (r ? fmt(t.height_m, 2) : "") << ',' << (r ? fmt(t.stem_height_m, 2) : "") << ','
        << (r ? fmt(t.lean_deg, 2) : "") << ',' << (r ? fmt(t.stem_volume_m3) : "") << ','
        << (r ? fmt(t.crown_area_m2, 2) : "") << ',' << (r ? fmt(t.crown_volume_m3, 2) : "") << ','
        << fmt(t.coverage_deg, 1) << ',' << t.n_clusters << ',' << (r ? 1 : 0) << ','
        << (r ? fmt(t.quality, 3) : "") << ',' << t.species << ',' << fmt(t.x_m) << ','
        << fmt(t.y_m) << '\n';
  }
  return write_file_atomically(path, out.str());
}

Status write_stem_curve_csv(const std::string& path, const Marteloscope& m) {
  std::ostringstream out;
  out << "tree_id,h_m,x_m,y_m,diameter_m\n";
  for (const ExportTree& t : m.trees) {
    for (const StemCurvePoint& c : t.curve) {
      out << t.id << ',' << fmt(c.h_m, 3) << ',' << fmt(c.x_m + m.origin_m.x_m) << ','
          << fmt(c.y_m + m.origin_m.y_m) << ',' << fmt(c.diameter_m) << '\n';
    }
  }
  return write_file_atomically(path, out.str());
}

Status write_terrain_csv(const std::string& path, const Marteloscope& m) {
  std::ostringstream out;
  out << "x_m,y_m,z_m\n";
  const TerrainRaster& g = m.terrain;
  for (std::uint32_t iy = 0; iy < g.ny; ++iy) {
    for (std::uint32_t ix = 0; ix < g.nx; ++ix) {
      const float h = g.height_m[static_cast<std::size_t>(iy) * g.nx + ix];
      if (!std::isfinite(h)) continue;
      out << fmt(g.origin_x_m + ix * g.resolution_m + m.origin_m.x_m, 3) << ','
          << fmt(g.origin_y_m + iy * g.resolution_m + m.origin_m.y_m, 3) << ','
          << fmt(h + m.origin_m.z_m, 3) << '\n';
    }
  }
  return write_file_atomically(path, out.str());
}

Status write_trajectory_csv(const std::string& path, const Marteloscope& m) {
  std::ostringstream out;
  out << "x_m,y_m,z_m\n";
  for (const Point3d& p : m.trajectory) {
    out << fmt(p.x_m + m.origin_m.x_m, 3) << ',' << fmt(p.y_m + m.origin_m.y_m, 3) << ','
        << fmt(p.z_m + m.origin_m.z_m, 3) << '\n';
  }
  return write_file_atomically(path, out.str());
}

Status write_mesh_ply(const std::string& path, std::span<const MeshPart> parts,
                      const Point3d& origin_m) {
  std::size_t vertices = 0, faces = 0;
  for (const MeshPart& p : parts) {
    vertices += p.vertices.size();
    faces += p.faces.size();
  }
  std::string out =
      "ply\nformat binary_little_endian 1.0\ncomment sylva marteloscope mesh\n"
      "element vertex " +
      std::to_string(vertices) +
      "\nproperty double x\nproperty double y\nproperty double z\n"
      "element face " +
      std::to_string(faces) +
      "\nproperty list uchar uint vertex_indices\nproperty int tree_id\nend_header\n";
  out.reserve(out.size() + vertices * 24 + faces * 17);
  for (const MeshPart& p : parts) {
    for (const Point3d& v : p.vertices) {
      put(out, v.x_m + origin_m.x_m);
      put(out, v.y_m + origin_m.y_m);
      put(out, v.z_m + origin_m.z_m);
    }
  }
  std::uint32_t base = 0;
  for (const MeshPart& p : parts) {
    const std::int32_t id =
        p.tree_id == MeshPart::kNoTree ? -1 : static_cast<std::int32_t>(p.tree_id);
    for (const auto& f : p.faces) {
      for (std::uint32_t v : f) {
        if (v >= p.vertices.size()) {
          return fail(ErrorCode::kInternal, path + ": mesh of tree " + std::to_string(id) +
                                                ": face index " + std::to_string(v) +
                                                " beyond its " + std::to_string(p.vertices.size()) +
                                                " vertices");
        }
      }
      put<std::uint8_t>(out, 3);
      for (std::uint32_t v : f) put<std::uint32_t>(out, base + v);
      put<std::int32_t>(out, id);
    }
    base += static_cast<std::uint32_t>(p.vertices.size());
  }
  return write_file_atomically(path, out);
}

MeshPart terrain_mesh(const TerrainRaster& g) {
  MeshPart mesh;
  if (g.nx < 2 || g.ny < 2) return mesh;
  std::vector<std::uint32_t> index(g.height_m.size(), MeshPart::kNoTree);
  for (std::uint32_t iy = 0; iy < g.ny; ++iy) {
    for (std::uint32_t ix = 0; ix < g.nx; ++ix) {
      const std::size_t k = static_cast<std::size_t>(iy) * g.nx + ix;
      if (!std::isfinite(g.height_m[k])) continue;
      index[k] = static_cast<std::uint32_t>(mesh.vertices.size());
      mesh.vertices.push_back(
          {g.origin_x_m + ix * g.resolution_m, g.origin_y_m + iy * g.resolution_m, g.height_m[k]});
    }
  }
  for (std::uint32_t iy = 0; iy + 1 < g.ny; ++iy) {
    for (std::uint32_t ix = 0; ix + 1 < g.nx; ++ix) {
      const std::size_t k = static_cast<std::size_t>(iy) * g.nx + ix;
      const std::uint32_t a = index[k], b = index[k + 1], c = index[k + g.nx + 1],
                          d = index[k + g.nx];
      if (a == MeshPart::kNoTree || b == MeshPart::kNoTree || c == MeshPart::kNoTree ||
          d == MeshPart::kNoTree)
        continue;
      mesh.faces.push_back({a, b, c});  // counter-clockwise seen from above
      mesh.faces.push_back({a, c, d});
    }
  }
  return mesh;
}

Status write_trees_las(const std::string& path, const Marteloscope& m) {
  if (m.points.size() != m.point_tree_ids.size()) {
    return fail(ErrorCode::kInvalidArgument,
                path + ": " + std::to_string(m.points.size()) + " points but " +
                    std::to_string(m.point_tree_ids.size()) + " tree ids");
  }
  // Streamed: the header (a first pass checks every coordinate), then the records in chunks
  // through one reused buffer. Encoding the whole file in memory held the copy of the points,
  // their int32 steps and the file's bytes at once: 1.7 GB more at the end of a deciduous
  // mission (31 M points, a 0.9 GB file), twice what the mission itself needs.
  io::LasPointsView view;
  view.offset_m = m.origin_m;
  view.points = m.points;
  view.tree_ids = std::span<const std::uint32_t>(m.point_tree_ids);
  std::vector<std::byte> buffer;
  buffer.reserve(io::kLasMaxHeaderBytes + kLasChunkPoints * io::las_record_length(view));
  if (auto s = io::encode_las_header(view, path, buffer); !s) return s;
  AtomicFileWriter file;
  if (auto s = file.open(path); !s) return s;
  for (std::size_t begin = 0;; begin += kLasChunkPoints) {
    io::encode_las_records(view, begin, begin + kLasChunkPoints, buffer);
    if (auto s = file.write(buffer); !s) return s;
    buffer.clear();
    if (begin + kLasChunkPoints >= m.points.size()) break;
  }
  return file.commit();
}

}  // namespace sylva::exports
