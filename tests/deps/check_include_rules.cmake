# Checks the dependency rules between sylva's targets by reading every #include under ROOT.
#   cmake -DROOT=<source tree> -P check_include_rules.cmake
# Prints one line per violation ("<file>:<line>: <rule>") and fails if there is any.
#
# Rules (docs/ARCHITECTURE.md):
#   core/base/         std only: includes nothing of sylva outside core/base/
#   core/ (the rest)   may include core/ only: never rt/ or drivers/; and no I/O, threads or clocks
#   drivers/hal/       core/base/ and drivers/hal/ only
#   drivers/embree/    core/base/ and drivers/embree/ only
#   drivers/ (rest)    core/base/ and drivers/ only: never the algorithms in core/, never rt/
#   rt/ (but pipeline, app)  core/base/, drivers/hal/ and rt/ only
#   rt/pipeline/, rt/app/    anything
#   Embree is included by drivers/embree/ray_scene.cpp alone; libgpiod by drivers/gpio/gpiod_chip.cpp
#   alone; nanoflann by core/algo/kdtree.hpp alone; GDAL by drivers/export/gdal_export.cpp alone;
#   SQLite by drivers/store/tree_store.cpp alone; cpp-httplib by drivers/http/live_server.cpp alone;
#   libdeflate by drivers/io/crc32.cpp alone.
if(NOT ROOT)
  message(FATAL_ERROR "usage: cmake -DROOT=<dir> -P check_include_rules.cmake")
endif()

get_filename_component(ROOT "${ROOT}" ABSOLUTE)
set(violations "")
set(checked 0)
file(GLOB_RECURSE sources RELATIVE ${ROOT}
     ${ROOT}/core/*.hpp ${ROOT}/core/*.cpp ${ROOT}/core/*.h
     ${ROOT}/drivers/*.hpp ${ROOT}/drivers/*.cpp ${ROOT}/drivers/*.h
     ${ROOT}/rt/*.hpp ${ROOT}/rt/*.cpp ${ROOT}/rt/*.h ${ROOT}/rt/*.in)

# Angle-bracket headers that mean I/O, threads or clocks: forbidden in core/ outside core/base.
set(core_forbidden_system
    "thread" "mutex" "condition_variable" "future" "chrono" "ctime" "fstream" "iostream" "cstdio"
    "filesystem" "stdio.h" "time.h" "unistd.h" "fcntl.h" "pthread.h")

foreach(rel IN LISTS sources)
  math(EXPR checked "${checked} + 1")
  file(STRINGS ${ROOT}/${rel} lines REGEX "^[ \t]*#[ \t]*include")
  # file(STRINGS) drops line numbers; recover them with a second pass over the whole file.
  file(STRINGS ${ROOT}/${rel} all_lines)
  set(line_no 0)
  foreach(line IN LISTS all_lines)
    math(EXPR line_no "${line_no} + 1")
    if(NOT line MATCHES "^[ \t]*#[ \t]*include[ \t]*([<\"])([^>\"]+)[>\"]")
      continue()
    endif()
    set(kind "${CMAKE_MATCH_1}")
    set(header "${CMAKE_MATCH_2}")
    set(where "${rel}:${line_no}")
    if(kind STREQUAL "\"")
      set(allowed "")
      if(rel MATCHES "^core/base/")
        set(allowed "core/base/")
      elseif(rel MATCHES "^core/")
        set(allowed "core/")
      elseif(rel MATCHES "^drivers/hal/")
        set(allowed "core/base/;drivers/hal/")
      elseif(rel MATCHES "^drivers/embree/")
        set(allowed "core/base/;drivers/embree/")
      elseif(rel MATCHES "^drivers/")
        set(allowed "core/base/;drivers/")
      elseif(rel MATCHES "^rt/(pipeline|app)/")
        set(allowed "ANY")
      elseif(rel MATCHES "^rt/")
        set(allowed "core/base/;drivers/hal/;rt/")
      endif()
      if(NOT allowed STREQUAL "ANY" AND header MATCHES "/")
        set(ok FALSE)
        foreach(prefix IN LISTS allowed)
          string(FIND "${header}" "${prefix}" pos)
          if(pos EQUAL 0)
            set(ok TRUE)
          endif()
        endforeach()
        # A generated or same-directory header without a directory part is always fine.
        if(NOT ok)
          string(REGEX MATCH "^[^/]+/" top "${rel}")
          string(REPLACE ";" ", " allowed_text "${allowed}")
          list(APPEND violations "${where}: ${top} must not include \"${header}\" (allowed: ${allowed_text})")
        endif()
      endif()
    else()
      if(rel MATCHES "^core/" AND NOT rel MATCHES "^core/base/")
        foreach(bad IN LISTS core_forbidden_system)
          if(header STREQUAL bad OR header MATCHES "^sys/")
            list(APPEND violations "${where}: core/ algorithms must not use I/O, threads or clocks (<${header}>)")
            break()
          endif()
        endforeach()
      endif()
      if(header MATCHES "^embree" AND NOT rel STREQUAL "drivers/embree/ray_scene.cpp")
        list(APPEND violations "${where}: only drivers/embree/ray_scene.cpp includes Embree")
      endif()
      if(header STREQUAL "gpiod.h" AND NOT rel STREQUAL "drivers/gpio/gpiod_chip.cpp")
        list(APPEND violations "${where}: only drivers/gpio/gpiod_chip.cpp includes libgpiod")
      endif()
      if((header MATCHES "^(gdal|ogr_|cpl_)" OR header MATCHES "^gdal/")
         AND NOT rel STREQUAL "drivers/export/gdal_export.cpp")
        list(APPEND violations "${where}: only drivers/export/gdal_export.cpp includes GDAL")
      endif()
      if(header MATCHES "^sqlite3" AND NOT rel STREQUAL "drivers/store/tree_store.cpp")
        list(APPEND violations "${where}: only drivers/store/tree_store.cpp includes SQLite")
      endif()
      if(header STREQUAL "httplib.h" AND NOT rel STREQUAL "drivers/http/live_server.cpp")
        list(APPEND violations "${where}: only drivers/http/live_server.cpp includes cpp-httplib")
      endif()
      if(header STREQUAL "libdeflate.h" AND NOT rel STREQUAL "drivers/io/crc32.cpp")
        list(APPEND violations "${where}: only drivers/io/crc32.cpp includes libdeflate")
      endif()
      if(header MATCHES "^nanoflann" AND NOT rel STREQUAL "core/algo/kdtree.hpp")
        list(APPEND violations "${where}: only core/algo/kdtree.hpp includes nanoflann")
      endif()
    endif()
  endforeach()
endforeach()

list(LENGTH violations count)
if(count GREATER 0)
  foreach(v IN LISTS violations)
    message("${v}")
  endforeach()
  message(FATAL_ERROR "include rules: ${count} violation(s) in ${checked} files")
endif()
message(STATUS "include rules: ${checked} files checked, no violation")
