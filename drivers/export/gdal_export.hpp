// The GIS exports, through GDAL (the one file that includes it is gdal_export.cpp):
// marteloscope.gpkg (GeoPackage: layers trees, crowns, stems, trajectory, plot) and dtm.tif
// (GeoTIFF, float32, nodata, north-up geotransform). The CRS is the marteloscope's: "EPSG:nnnn",
// or "local", written as a local engineering CRS in metres ("sylva local plot frame").
#pragma once

#include <string>

#include "core/base/result.hpp"
#include "drivers/export/marteloscope.hpp"

namespace sylva::exports {

/// The nodata value of dtm.tif.
inline constexpr float kDtmNodata = -9999.0f;

/// Writes marteloscope.gpkg atomically (built under a temporary name, then renamed).
Status write_geopackage(const std::string& path, const Marteloscope& m);

/// Writes the terrain raster as a GeoTIFF atomically; one pixel per terrain node, centred on it.
Status write_dtm_geotiff(const std::string& path, const Marteloscope& m);

}  // namespace sylva::exports
