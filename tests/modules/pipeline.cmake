# Pipeline pieces that join core and drivers: the global terrain, the mission's pose view.
if(SYLVA_PORTABLE_ONLY)
  return()
endif()
sylva_test(test_pipeline SOURCES pipeline/test_global_terrain.cpp pipeline/test_mission_poses.cpp pipeline/test_mission_budget.cpp pipeline/test_mission_allocations.cpp pipeline/test_caliper_limit.cpp LIBS
           sylva_pipeline LABELS unit)
