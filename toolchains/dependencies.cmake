# Finds every third-party dependency, all from Debian 12 packages installed by
# toolchains/install-deps-debian.sh (the one place that lists the packages). No downloads.
#
# Each version-skewed API is wrapped in exactly one source file, so an upgrade touches one place:
#   nanoflann 1.4  -> core/algo/kdtree.hpp
#   Embree 3       -> drivers/embree/embree_scene.cpp
#   libgpiod 1.6   -> drivers/gpio/gpiod_chip.cpp
#   GDAL 3.6       -> drivers/export/gdal_export.cpp
#   SQLite 3.40    -> drivers/store/tree_store.cpp

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(Threads REQUIRED)

if(NOT SYLVA_PORTABLE_ONLY)
  find_package(embree 3 REQUIRED)
  find_package(tomlplusplus REQUIRED)
  find_package(CLI11 REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)
  pkg_check_modules(SYSTEMD IMPORTED_TARGET libsystemd)
  find_package(GDAL 3 REQUIRED)
  find_package(SQLite3 REQUIRED)
endif()

if(SYLVA_BUILD_TESTS)
  if(NOT CMAKE_CROSSCOMPILING)
    find_package(GTest QUIET)
  endif()
  if(NOT GTest_FOUND)
    # Cross builds: Debian's googletest package ships its sources; build them for the target.
    if(EXISTS /usr/src/googletest/CMakeLists.txt)
      set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
      add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
      if(NOT TARGET GTest::gtest)  # googletest >= 1.11 defines the aliases itself
        add_library(GTest::gtest ALIAS gtest)
        add_library(GTest::gtest_main ALIAS gtest_main)
      endif()
    else()
      message(FATAL_ERROR "GoogleTest not found: run toolchains/install-deps-debian.sh")
    endif()
  endif()
endif()
if(SYLVA_BUILD_BENCH AND NOT SYLVA_PORTABLE_ONLY)
  find_package(benchmark REQUIRED)
endif()
