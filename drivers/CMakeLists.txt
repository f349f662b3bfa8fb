# sylva_embree: the one place that includes Embree 3.
add_library(sylva_embree STATIC embree/ray_scene.cpp)
target_link_libraries(sylva_embree PUBLIC sylva_base PRIVATE embree)
sylva_warnings(sylva_embree)

# sylva_drivers: HAL back-ends, sensor parsers, file formats, recordings, the simulator.
# Every .cpp under drivers/ outside drivers/embree belongs to sylva_drivers.
file(GLOB_RECURSE SYLVA_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SYLVA_DRIVERS_SOURCES EXCLUDE REGEX "/drivers/embree/")
add_library(sylva_drivers STATIC ${SYLVA_DRIVERS_SOURCES})
target_link_libraries(sylva_drivers PUBLIC sylva_base sylva_hal sylva_embree Eigen3::Eigen PkgConfig::GPIOD
                      PRIVATE tomlplusplus::tomlplusplus GDAL::GDAL SQLite::SQLite3)
sylva_warnings(sylva_drivers)
