// GeoPackage and GeoTIFF writers (see gdal_export.hpp). GDAL's C API: stable across 3.x.
#include "drivers/export/gdal_export.hpp"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <gdal.h>
#include <ogr_api.h>
#include <ogr_srs_api.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <mutex>

#include "drivers/export/atomic_file.hpp"

namespace sylva::exports {
namespace {

void register_gdal() {
  static std::once_flag once;
  std::call_once(once, [] { GDALAllRegister(); });
}

Error gdal_error(const std::string& path, const std::string& what) {
  const char* msg = CPLGetLastErrorMsg();
  return fail(ErrorCode::kIo,
              path + ": " + what + (msg != nullptr && *msg != 0 ? std::string(": ") + msg : ""));
}

struct SrsDeleter {
  void operator()(void* srs) const {
    if (srs != nullptr) OSRDestroySpatialReference(static_cast<OGRSpatialReferenceH>(srs));
  }
};
using SrsPtr = std::unique_ptr<void, SrsDeleter>;

/// A local engineering CRS in metres for "local"; an error for a CRS PROJ does not know.
Result<SrsPtr> make_srs(const std::string& crs, const std::string& path) {
  if (crs == "local" || crs.empty()) {
    // Without an SRS the GeoPackage driver files the layers under srs_id 0, "undefined
    // geographic", and QGIS would read plot metres as degrees: name the local frame instead.
    SrsPtr srs(OSRNewSpatialReference(nullptr));
    auto* h = static_cast<OGRSpatialReferenceH>(srs.get());
    OSRSetLocalCS(h, "sylva local plot frame");
    OSRSetLinearUnits(h, SRS_UL_METER, 1.0);
    return srs;
  }
  if (crs.rfind("EPSG:", 0) != 0) {
    return fail(ErrorCode::kInvalidArgument,
                path + ": crs: expected \"local\" or \"EPSG:nnnn\", found \"" + crs + "\"");
  }
  const int code = std::atoi(crs.c_str() + 5);
  SrsPtr srs(OSRNewSpatialReference(nullptr));
  if (OSRImportFromEPSG(static_cast<OGRSpatialReferenceH>(srs.get()), code) != OGRERR_NONE) {
    return gdal_error(path, "crs " + crs + " is not known to PROJ");
  }
  OSRSetAxisMappingStrategy(static_cast<OGRSpatialReferenceH>(srs.get()),
                            OAMS_TRADITIONAL_GIS_ORDER);
  return srs;
}

void add_field(OGRLayerH layer, const char* name, OGRFieldType type) {
  OGRFieldDefnH field = OGR_Fld_Create(name, type);
  OGR_L_CreateField(layer, field, TRUE);
  OGR_Fld_Destroy(field);
}

void set_real(OGRFeatureH f, const char* name, double v, bool present = true) {
  const int i = OGR_F_GetFieldIndex(f, name);
  if (present && std::isfinite(v)) {
    OGR_F_SetFieldDouble(f, i, v);
  } else {
    OGR_F_SetFieldNull(f, i);
  }
}

void set_int(OGRFeatureH f, const char* name, long long v) {
  OGR_F_SetFieldInteger64(f, OGR_F_GetFieldIndex(f, name), v);
}

/// Creates the feature (taking ownership of `geometry`); false on failure.
bool emit(OGRLayerH layer, OGRFeatureH f, OGRGeometryH geometry) {
  OGR_F_SetGeometryDirectly(f, geometry);
  const bool ok = OGR_L_CreateFeature(layer, f) == OGRERR_NONE;
  OGR_F_Destroy(f);
  return ok;
}

OGRGeometryH ring_polygon(std::span<const Point3d> ring, const Point3d& o) {
  OGRGeometryH r = OGR_G_CreateGeometry(wkbLinearRing);
  for (const Point3d& p : ring) OGR_G_AddPoint_2D(r, p.x_m + o.x_m, p.y_m + o.y_m);
  OGR_G_AddPoint_2D(r, ring.front().x_m + o.x_m, ring.front().y_m + o.y_m);
  OGRGeometryH poly = OGR_G_CreateGeometry(wkbPolygon);
  OGR_G_AddGeometryDirectly(poly, r);
  return poly;
}

Status write_layers(GDALDatasetH ds, const Marteloscope& m, OGRSpatialReferenceH srs,
                    const std::string& path) {
  const Point3d& o = m.origin_m;
  // trees: points with all traits
  OGRLayerH trees = GDALDatasetCreateLayer(ds, "trees", srs, wkbPoint25D, nullptr);
  if (trees == nullptr) return gdal_error(path, "cannot create layer trees");
  add_field(trees, "tree_id", OFTInteger);
  add_field(trees, "reconstructed", OFTInteger);
  for (const char* name : {"dbh_m", "height_m", "stem_height_m", "lean_deg", "stem_volume_m3",
                           "crown_area_m2", "crown_volume_m3", "coverage_deg"}) {
    add_field(trees, name, OFTReal);
  }
  add_field(trees, "n_clusters", OFTInteger);
  add_field(trees, "quality", OFTReal);
  add_field(trees, "species", OFTString);
  add_field(trees, "plot_x_m", OFTReal);
  add_field(trees, "plot_y_m", OFTReal);
  for (const ExportTree& t : m.trees) {
    OGRFeatureH f = OGR_F_Create(OGR_L_GetLayerDefn(trees));
    const bool r = t.reconstructed;
    set_int(f, "tree_id", t.id);
    set_int(f, "reconstructed", r ? 1 : 0);
    set_real(f, "dbh_m", t.dbh_m, r);
    set_real(f, "height_m", t.height_m, r);
    set_real(f, "stem_height_m", t.stem_height_m, r);
    set_real(f, "lean_deg", t.lean_deg, r);
    set_real(f, "stem_volume_m3", t.stem_volume_m3, r);
    set_real(f, "crown_area_m2", t.crown_area_m2, r);
    set_real(f, "crown_volume_m3", t.crown_volume_m3, r);
    set_real(f, "coverage_deg", t.coverage_deg);
    set_int(f, "n_clusters", t.n_clusters);
    set_real(f, "quality", t.quality, r);
    OGR_F_SetFieldString(f, OGR_F_GetFieldIndex(f, "species"), t.species.c_str());
    set_real(f, "plot_x_m", t.x_m);
    set_real(f, "plot_y_m", t.y_m);
    OGRGeometryH g = OGR_G_CreateGeometry(wkbPoint25D);
    OGR_G_SetPoint(g, 0, t.x_m + o.x_m, t.y_m + o.y_m, std::isfinite(t.z_m) ? t.z_m + o.z_m : 0.0);
    if (!emit(trees, f, g)) return gdal_error(path, "trees: tree " + std::to_string(t.id));
  }
  // crowns: XY hull polygons
  OGRLayerH crowns = GDALDatasetCreateLayer(ds, "crowns", srs, wkbPolygon, nullptr);
  if (crowns == nullptr) return gdal_error(path, "cannot create layer crowns");
  add_field(crowns, "tree_id", OFTInteger);
  add_field(crowns, "crown_area_m2", OFTReal);
  for (const ExportTree& t : m.trees) {
    if (t.crown_outline.size() < 3) continue;
    OGRFeatureH f = OGR_F_Create(OGR_L_GetLayerDefn(crowns));
    set_int(f, "tree_id", t.id);
    set_real(f, "crown_area_m2", t.crown_area_m2, t.reconstructed);
    if (!emit(crowns, f, ring_polygon(t.crown_outline, o)))
      return gdal_error(path, "crowns: tree " + std::to_string(t.id));
  }
  // stems: the stem curve as a 3-D line
  OGRLayerH stems = GDALDatasetCreateLayer(ds, "stems", srs, wkbLineString25D, nullptr);
  if (stems == nullptr) return gdal_error(path, "cannot create layer stems");
  add_field(stems, "tree_id", OFTInteger);
  add_field(stems, "dbh_m", OFTReal);
  add_field(stems, "stem_height_m", OFTReal);
  for (const ExportTree& t : m.trees) {
    if (t.curve.size() < 2) continue;
    OGRFeatureH f = OGR_F_Create(OGR_L_GetLayerDefn(stems));
    set_int(f, "tree_id", t.id);
    set_real(f, "dbh_m", t.dbh_m, t.reconstructed);
    set_real(f, "stem_height_m", t.stem_height_m, t.reconstructed);
    OGRGeometryH g = OGR_G_CreateGeometry(wkbLineString25D);
    for (const StemCurvePoint& c : t.curve)
      OGR_G_AddPoint(g, c.x_m + o.x_m, c.y_m + o.y_m, c.z_m + o.z_m);
    if (!emit(stems, f, g)) return gdal_error(path, "stems: tree " + std::to_string(t.id));
  }
  // trajectory: one 3-D line
  OGRLayerH trajectory = GDALDatasetCreateLayer(ds, "trajectory", srs, wkbLineString25D, nullptr);
  if (trajectory == nullptr) return gdal_error(path, "cannot create layer trajectory");
  add_field(trajectory, "length_m", OFTReal);
  if (m.trajectory.size() >= 2) {
    OGRFeatureH f = OGR_F_Create(OGR_L_GetLayerDefn(trajectory));
    OGRGeometryH g = OGR_G_CreateGeometry(wkbLineString25D);
    double length_m = 0.0;
    for (std::size_t i = 0; i < m.trajectory.size(); ++i) {
      const Point3d& p = m.trajectory[i];
      OGR_G_AddPoint(g, p.x_m + o.x_m, p.y_m + o.y_m, p.z_m + o.z_m);
      if (i > 0) {
        const Point3d& q = m.trajectory[i - 1];
        length_m += std::hypot(p.x_m - q.x_m, p.y_m - q.y_m, p.z_m - q.z_m);
      }
    }
    set_real(f, "length_m", length_m);
    if (!emit(trajectory, f, g)) return gdal_error(path, "trajectory");
  }
  // plot: the outline
  OGRLayerH plot = GDALDatasetCreateLayer(ds, "plot", srs, wkbPolygon, nullptr);
  if (plot == nullptr) return gdal_error(path, "cannot create layer plot");
  add_field(plot, "area_m2", OFTReal);
  add_field(plot, "trees", OFTInteger);
  if (m.plot_outline.size() >= 3) {
    OGRFeatureH f = OGR_F_Create(OGR_L_GetLayerDefn(plot));
    double area2 = 0.0;
    for (std::size_t i = 0; i < m.plot_outline.size(); ++i) {
      const Point3d& a = m.plot_outline[i];
      const Point3d& b = m.plot_outline[(i + 1) % m.plot_outline.size()];
      area2 += a.x_m * b.y_m - b.x_m * a.y_m;
    }
    set_real(f, "area_m2", std::abs(area2) / 2.0);
    set_int(f, "trees", static_cast<long long>(m.trees.size()));
    if (!emit(plot, f, ring_polygon(m.plot_outline, o))) return gdal_error(path, "plot");
  }
  return {};
}

}  // namespace

Status write_geopackage(const std::string& path, const Marteloscope& m) {
  register_gdal();
  auto srs = make_srs(m.crs, path);
  if (!srs) return std::move(srs).error();
  GDALDriverH driver = GDALGetDriverByName("GPKG");
  if (driver == nullptr) return fail(ErrorCode::kUnsupported, path + ": GDAL has no GPKG driver");
  const std::string temporary = temporary_path_for(path);
  ::unlink(temporary.c_str());
  CPLErrorReset();
  GDALDatasetH ds = GDALCreate(driver, temporary.c_str(), 0, 0, 0, GDT_Unknown, nullptr);
  if (ds == nullptr) return gdal_error(temporary, "cannot create the GeoPackage");
  Status status;
  if (GDALDatasetStartTransaction(ds, FALSE) != OGRERR_NONE) {
    status = gdal_error(temporary, "cannot start a transaction");
  } else {
    status = write_layers(ds, m, static_cast<OGRSpatialReferenceH>(srs->get()), temporary);
    if (status && GDALDatasetCommitTransaction(ds) != OGRERR_NONE)
      status = gdal_error(temporary, "commit failed (disk full?)");
  }
  GDALClose(ds);
  if (!status) {
    ::unlink(temporary.c_str());
    return status;
  }
  if (CPLGetLastErrorType() >= CE_Failure) {
    Status s = gdal_error(temporary, "writing failed");
    ::unlink(temporary.c_str());
    return s;
  }
  return commit_temporary(temporary, path);
}

Status write_dtm_geotiff(const std::string& path, const Marteloscope& m) {
  register_gdal();
  const TerrainRaster& g = m.terrain;
  if (g.nx == 0 || g.ny == 0) return fail(ErrorCode::kNotFound, path + ": the terrain is empty");
  auto srs = make_srs(m.crs, path);
  if (!srs) return std::move(srs).error();
  GDALDriverH driver = GDALGetDriverByName("GTiff");
  if (driver == nullptr) return fail(ErrorCode::kUnsupported, path + ": GDAL has no GTiff driver");
  const std::string temporary = temporary_path_for(path);
  char* options[] = {const_cast<char*>("COMPRESS=DEFLATE"), const_cast<char*>("PREDICTOR=3"),
                     nullptr};
  CPLErrorReset();
  GDALDatasetH ds = GDALCreate(driver, temporary.c_str(), static_cast<int>(g.nx),
                               static_cast<int>(g.ny), 1, GDT_Float32, options);
  if (ds == nullptr) return gdal_error(temporary, "cannot create the GeoTIFF");
  // Pixel (col, row) is centred on node (col, ny - 1 - row): north up.
  double transform[6] = {
      g.origin_x_m - g.resolution_m / 2 + m.origin_m.x_m,
      g.resolution_m,
      0.0,
      g.origin_y_m + (g.ny - 1) * g.resolution_m + g.resolution_m / 2 + m.origin_m.y_m,
      0.0,
      -g.resolution_m};
  Status status;
  if (GDALSetGeoTransform(ds, transform) != CE_None) status = gdal_error(temporary, "geotransform");
  if (status && srs->get() != nullptr) {
    if (GDALSetSpatialRef(ds, static_cast<OGRSpatialReferenceH>(srs->get())) != CE_None)
      status = gdal_error(temporary, "spatial reference");
  }
  GDALRasterBandH band = GDALGetRasterBand(ds, 1);
  if (status) {
    GDALSetRasterNoDataValue(band, kDtmNodata);
    std::vector<float> row(g.nx);
    for (std::uint32_t r = 0; r < g.ny && status; ++r) {
      const std::uint32_t iy = g.ny - 1 - r;
      for (std::uint32_t ix = 0; ix < g.nx; ++ix) {
        const float h = g.height_m[static_cast<std::size_t>(iy) * g.nx + ix];
        row[ix] = std::isfinite(h) ? h + static_cast<float>(m.origin_m.z_m) : kDtmNodata;
      }
      if (GDALRasterIO(band, GF_Write, 0, static_cast<int>(r), static_cast<int>(g.nx), 1,
                       row.data(), static_cast<int>(g.nx), 1, GDT_Float32, 0, 0) != CE_None)
        status = gdal_error(temporary, "raster write failed (disk full?)");
    }
  }
  CPLErrorReset();
  GDALClose(ds);  // void in GDAL 3.6: a failed flush shows as the last error
  if (status && CPLGetLastErrorType() >= CE_Failure) status = gdal_error(temporary, "close failed");
  if (!status) {
    ::unlink(temporary.c_str());
    return status;
  }
  return commit_temporary(temporary, path);
}

}  // namespace sylva::exports
