# The real-time runtime: ladder, budget, replay, sd_notify, the threads around Mission. The
# multi-threaded hand-over test is its own binary with the "concurrency" label (TSan preset).
if(SYLVA_PORTABLE_ONLY)
  return()
endif()
sylva_test(test_runtime SOURCES runtime/test_runtime.cpp LIBS sylva_pipeline LABELS unit)
# The daemon's CAN bus and GPIO (rt/pipeline/peripherals.hpp): socketpair CAN, fake GPIO, manual clock.
sylva_test(test_peripherals SOURCES runtime/test_peripherals.cpp LIBS sylva_pipeline LABELS unit)
sylva_test(test_runtime_concurrency SOURCES runtime/test_runtime_concurrency.cpp
           LIBS sylva_pipeline LABELS concurrency)
