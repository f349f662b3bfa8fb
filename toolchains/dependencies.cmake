# Finds every third-party dependency, all from Debian 12 packages installed by
# toolchains/install-deps-debian.sh (the one place that lists the packages). No downloads.
#
# Each version-skewed API is wrapped in exactly one source file, so an upgrade touches one place:
#   nanoflann 1.4  -> core/algo/kdtree.hpp
#   Embree 3       -> drivers/embree/embree_scene.cpp
#   libgpiod 1.6   -> drivers/gpio/gpiod_chip.cpp
#   GDAL 3.6       -> drivers/export/gdal_export.cpp
#   SQLite 3.40    -> drivers/store/tree_store.cpp
#   cpp-httplib 0.11 -> drivers/http/live_server.cpp
#   libdeflate 1.14 -> drivers/io/crc32.cpp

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
  # libdeflate 1.14: the CRC-32 of recordings, the tree store and pose datagrams
  # (drivers/io/crc32.cpp)
  pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
  find_package(GDAL 3 REQUIRED)
  find_package(SQLite3 REQUIRED)
  # cpp-httplib 0.11.4 (libcpp-httplib-dev): Debian ships httplib.h split into a header and a
  # compiled libcpp-httplib.so built with CPPHTTPLIB_OPENSSL/ZLIB/BROTLI_SUPPORT. Those defines
  # change the layout of httplib::Request, so the one file that includes the header must use the
  # library's own flags (its pkg-config file) to match its ABI. sylva serves plain HTTP only: no
  # TLS, no compression is ever configured.
  find_path(HTTPLIB_INCLUDE_DIR httplib.h)
  if(NOT HTTPLIB_INCLUDE_DIR)
    message(FATAL_ERROR "httplib.h not found: run toolchains/install-deps-debian.sh (libcpp-httplib-dev)")
  endif()
  pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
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
