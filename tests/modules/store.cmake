# The crash-safe tree store (drivers/store): SIGKILL and disk-full tests in child processes.
if(SYLVA_PORTABLE_ONLY)
  return()
endif()
sylva_test(test_tree_store SOURCES store/test_tree_store.cpp LIBS sylva_drivers LABELS unit)
