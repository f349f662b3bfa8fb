# The marteloscope exports (drivers/export): CSV, PLY meshes, LAS 1.4, GeoPackage, GeoTIFF; the
# adapter from a Mission (rt/pipeline/marteloscope_adapter) and the HTML report.
if(SYLVA_PORTABLE_ONLY)
  return()
endif()
sylva_test(test_exports SOURCES export/test_exports.cpp export/test_report.cpp
           export/test_store_replay.cpp
           LIBS sylva_pipeline GDAL::GDAL LABELS unit)
