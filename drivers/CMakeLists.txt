# sylva_embree: the one place that includes Embree 3.
add_library(sylva_embree STATIC embree/ray_scene.cpp)
target_link_libraries(sylva_embree PUBLIC sylva_base PRIVATE embree)
sylva_warnings(sylva_embree)

# sylva_http: the live view's HTTP server, the one place that includes cpp-httplib
# (toolchains/dependencies.cmake says why its flags come from its pkg-config file).
add_library(sylva_http STATIC http/live_server.cpp http/live_page.cpp)
target_link_libraries(sylva_http PUBLIC sylva_base PRIVATE PkgConfig::CPPHTTPLIB Threads::Threads)
sylva_warnings(sylva_http)

# sylva_drivers: HAL back-ends, sensor parsers, file formats, recordings, the simulator.
# Every .cpp under drivers/ outside drivers/embree and drivers/http belongs to sylva_drivers.
file(GLOB_RECURSE SYLVA_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SYLVA_DRIVERS_SOURCES EXCLUDE REGEX "/drivers/(embree|http)/")
add_library(sylva_drivers STATIC ${SYLVA_DRIVERS_SOURCES})
target_link_libraries(sylva_drivers PUBLIC sylva_base sylva_hal sylva_embree Eigen3::Eigen PkgConfig::GPIOD
                      PRIVATE tomlplusplus::tomlplusplus GDAL::GDAL SQLite::SQLite3 PkgConfig::LIBDEFLATE)
sylva_warnings(sylva_drivers)
