// A small hand-made Marteloscope for the export tests: three trees (two reconstructed), their
// curves, crowns and meshes, a trajectory, a plot outline, a 6 x 5 terrain with holes, points.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <string>
#include <system_error>

#include "drivers/export/marteloscope.hpp"

namespace sylva::exports::test {

/// A fresh, empty folder under the system's temporary directory, named after the test and the
/// process; removed with everything in it when the test is over, unless the test failed (then it
/// stays for inspection and its path is printed).
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name)
      : path_((std::filesystem::temp_directory_path() /
               ("sylva_" + name + "_" + std::to_string(::getpid())))
                  .string()) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    if (::testing::Test::HasFailure()) {
      std::fprintf(stderr, "kept the failed test's folder %s\n", path_.c_str());
      return;
    }
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

inline Marteloscope sample_marteloscope(const std::string& crs = "local",
                                        Point3d origin = {0, 0, 0}) {
  Marteloscope m;
  m.crs = crs;
  m.origin_m = origin;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::uint32_t id : {3u, 7u, 11u}) {
    ExportTree t;
    t.id = id;
    t.reconstructed = id != 11;
    t.x_m = 2.0 * id;
    t.y_m = 1.0 + id;
    t.z_m = 0.5;
    t.n_clusters = id;
    t.coverage_deg = 190.0 + id;
    if (t.reconstructed) {
      t.dbh_m = 0.01 * id + 0.2;
      t.height_m = 20.0 + id;
      t.stem_height_m = 8.0;
      t.lean_deg = 1.5;
      t.stem_volume_m3 = 0.3;
      t.crown_area_m2 = 12.0;
      t.crown_volume_m3 = 40.0;
      t.quality = 0.9;
      for (int k = 0; k < 5; ++k) {
        t.curve.push_back({0.5 + k, t.x_m + 0.01 * k, t.y_m, t.z_m + 0.5 + k, t.dbh_m - 0.01 * k});
      }
      t.crown_outline = {{t.x_m - 2, t.y_m - 2, 15},
                         {t.x_m + 2, t.y_m - 2, 15},
                         {t.x_m + 2, t.y_m + 2, 15},
                         {t.x_m - 2, t.y_m + 2, 15}};
      MeshPart stem;
      stem.tree_id = id;
      stem.vertices = {
          {t.x_m, t.y_m, 0}, {t.x_m + 0.1, t.y_m, 0}, {t.x_m, t.y_m + 0.1, 0}, {t.x_m, t.y_m, 8}};
      stem.faces = {{{0, 2, 1}}, {{0, 1, 3}}, {{1, 2, 3}}, {{2, 0, 3}}};
      m.stem_meshes.push_back(stem);
      m.crown_meshes.push_back(stem);
    } else {
      t.dbh_m = t.height_m = t.stem_height_m = t.lean_deg = nan;
      t.stem_volume_m3 = t.crown_area_m2 = t.crown_volume_m3 = t.quality = nan;
    }
    m.trees.push_back(t);
    for (int k = 0; k < 10; ++k) {
      m.points.push_back({static_cast<float>(t.x_m + 0.01 * k), static_cast<float>(t.y_m),
                          static_cast<float>(0.1 * k)});
      m.point_tree_ids.push_back(id);
    }
  }
  m.trajectory = {{0, 0, 1}, {10, 0, 1}, {10, 10, 1.2}, {0, 10, 1.1}};
  m.plot_outline = {{-5, -5, 0}, {30, -5, 0}, {30, 20, 0}, {-5, 20, 0}};
  m.terrain.origin_x_m = -2.0;
  m.terrain.origin_y_m = -1.0;
  m.terrain.resolution_m = 0.5;
  m.terrain.nx = 6;
  m.terrain.ny = 5;
  for (std::uint32_t iy = 0; iy < 5; ++iy) {
    for (std::uint32_t ix = 0; ix < 6; ++ix) {
      m.terrain.height_m.push_back(static_cast<float>(0.1 * ix + 0.01 * iy));
    }
  }
  m.terrain.height_m[0] = std::numeric_limits<float>::quiet_NaN();  // node (0, 0) unknown
  return m;
}

}  // namespace sylva::exports::test
