# Point-cloud file formats (drivers/io): LAS, PLY, PCD, XYZ readers and writers, LZF; CRC-32.
if(SYLVA_PORTABLE_ONLY)
  return()  # reads files through sylva_drivers
endif()
sylva_test(test_fileio
           SOURCES fileio/test_las.cpp fileio/test_pcd.cpp fileio/test_ply.cpp fileio/test_xyz.cpp
                   fileio/test_real_data.cpp fileio/test_robustness.cpp fileio/test_crc32.cpp
           LIBS sylva_drivers LABELS unit)
