# sylva: real-time forest inventory from mobile LiDAR. Top-level build.
#
# Targets and who may use whom (docs/ARCHITECTURE.md; tests/deps checks the includes):
#   sylva_base      core/base      std only
#   sylva_core      core/          base, Eigen, nanoflann        (pure algorithms: no I/O, threads, clocks)
#   sylva_hal       drivers/hal    base                          (interfaces only)
#   sylva_embree    drivers/embree base, Embree 3                (the one place that includes Embree)
#   sylva_drivers   drivers/       base, hal, embree
#   sylva_rt        rt/            base, hal                     (rings, scheduler, threads)
#   sylva_pipeline  rt/pipeline    everything above              (where core meets rt and the HAL)
#   sylva           rt/app         the binary: CLI and daemon
cmake_minimum_required(VERSION 3.25)
project(sylva VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SYLVA_WERROR "Treat warnings as errors (CI)" OFF)
set(SYLVA_SANITIZE "" CACHE STRING "Sanitizers: empty, address,undefined or thread")
option(SYLVA_BUILD_TESTS "Build the unit and integration tests" ON)
option(SYLVA_BUILD_BENCH "Build the Google Benchmark micro benchmarks" ON)
# A cross build for ARM robot computers proves the portable targets only (base, core, rt).
option(SYLVA_PORTABLE_ONLY "Build only sylva_base, sylva_core, sylva_rt and their tests" OFF)
# libFuzzer harnesses (tests/fuzz, docs/FUZZING.md): clang only; instruments every target with
# -fsanitize=fuzzer-no-link,address,undefined. Use a build folder of its own (build/fuzz).
option(SYLVA_FUZZ "Build the libFuzzer harnesses (clang only)" OFF)

set(SYLVA_WARNINGS -Wall -Wextra -Wconversion -Wshadow -Wnon-virtual-dtor
    -Wold-style-cast -Wcast-align -Woverloaded-virtual
    -Wformat=2 -Wimplicit-fallthrough)
if(SYLVA_WERROR)
  list(APPEND SYLVA_WARNINGS -Werror)
endif()

if(SYLVA_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SYLVA_FUZZ needs clang (libFuzzer), e.g. -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SYLVA_SANITIZE)
  add_compile_options(-fsanitize=${SYLVA_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${SYLVA_SANITIZE})
endif()

# Applies sylva's warning set to one of our own targets (never to third-party code).
function(sylva_warnings target)
  target_compile_options(${target} PRIVATE ${SYLVA_WARNINGS})
endfunction()

include(toolchains/dependencies.cmake)
# Real data for tests and benchmarks (never copied into the repository); tests skip without it.
set(SYLVA_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Folder of real test data")

add_subdirectory(core)
# sylva_hal (drivers/hal): interfaces only, header-only; rt and drivers both build on it.
add_library(sylva_hal INTERFACE)
target_link_libraries(sylva_hal INTERFACE sylva_base)
add_subdirectory(rt)
if(NOT SYLVA_PORTABLE_ONLY)
  add_subdirectory(drivers)
  add_subdirectory(rt/pipeline)
  add_subdirectory(rt/app)
endif()

if(SYLVA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SYLVA_BUILD_BENCH AND NOT SYLVA_PORTABLE_ONLY)
  add_subdirectory(bench)
endif()
