# Tests: one GoogleTest binary per module. Real data from ../shared/data is found through
# SYLVA_SHARED_DATA (default: the shared/data folder beside the source tree); tests that need it
# skip with a message when it is absent.
include(GoogleTest)


# The test binaries run under qemu-user in the aarch64 cross build; the others are cross-built
# (which proves they compile for ARM) but not run there: emulated, the heavy core oracles would
# take most of CI's time (docs/ARCHITECTURE.md, "Builds").
set(SYLVA_QEMU_TESTS test_base test_geometry test_rt test_ring test_ring_concurrency test_tree_manager
    test_mapping)

# sylva_test(NAME SOURCES... LIBS ...): a test binary with the allocation-guard hooks linked in.
function(sylva_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES} $<TARGET_OBJECTS:sylva_alloc_guard_hooks>)
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    SYLVA_SHARED_DATA="${SYLVA_SHARED_DATA}" SYLVA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  sylva_warnings(${name})
  if(CMAKE_CROSSCOMPILING AND NOT name IN_LIST SYLVA_QEMU_TESTS)
    return()  # built for the target, not run under emulation
  endif()
  # One label per binary: gtest_discover_tests cannot pass a list through PROPERTIES.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES LABELS "${T_LABELS}")
endfunction()

sylva_test(test_base SOURCES unit/test_result.cpp unit/test_fixed_vector.cpp unit/test_arena.cpp
           unit/test_alloc_guard.cpp LIBS sylva_base LABELS unit)
sylva_test(test_geometry SOURCES unit/test_pose_math.cpp LIBS sylva_core LABELS unit)
sylva_test(test_rt SOURCES unit/test_thread_setup.cpp unit/test_resident_memory.cpp LIBS sylva_rt
           LABELS unit)

# The dependency rules between targets, checked on the real tree, and on fixtures that break them.
add_test(NAME deps.include_rules
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/deps/check_include_rules.cmake)
add_test(NAME deps.include_rules_catch_core_including_rt
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/deps/fixtures/core_includes_rt
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/deps/check_include_rules.cmake)
add_test(NAME deps.include_rules_catch_drivers_including_core
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/deps/fixtures/drivers_include_core
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/deps/check_include_rules.cmake)
# Each fixture must be reported with the exact rule it breaks (not merely "the script failed").
set_tests_properties(deps.include_rules_catch_core_including_rt PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "core/algo/bad.cpp:3: core/ must not include \"rt/thread_setup.hpp\".*core/algo/bad.cpp:4: core/ algorithms must not use I/O, threads or clocks")
set_tests_properties(deps.include_rules_catch_drivers_including_core PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION
  "drivers/lidar/bad.cpp:3: drivers/ must not include \"core/config.hpp\"")
set_tests_properties(deps.include_rules PROPERTIES LABELS unit)

if(NOT SYLVA_PORTABLE_ONLY)
  sylva_test(test_config SOURCES unit/test_config.cpp LIBS sylva_pipeline LABELS unit)
  sylva_test(test_embree SOURCES unit/test_ray_scene.cpp LIBS sylva_embree LABELS unit)
endif()

# One file per module under tests/modules/ declares that module's tests (portable modules check
# SYLVA_PORTABLE_ONLY themselves).
file(GLOB SYLVA_TEST_MODULES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/modules/*.cmake)
foreach(module IN LISTS SYLVA_TEST_MODULES)
  include(${module})
endforeach()
