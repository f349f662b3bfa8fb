# The runtime: rings. Multi-threaded tests live in their own binaries with the "concurrency"
# label, which the TSan preset runs.
sylva_test(test_ring SOURCES rt/test_spsc_ring.cpp LIBS sylva_rt LABELS unit)
sylva_test(test_ring_concurrency SOURCES rt/test_spsc_ring_concurrency.cpp LIBS sylva_rt
           LABELS concurrency)
# The task pool (rt/task_pool.*) and the payload segmenter's parallel tasks on it.
sylva_test(test_task_pool_concurrency SOURCES rt/test_task_pool_concurrency.cpp
           LIBS sylva_rt sylva_core LABELS concurrency)
