# Hardware-in-the-loop replay over loopback sockets into the live drivers (a 2.5 s recording of
# the small scenario at 1x and 4x: about 8 s).
if(NOT SYLVA_PORTABLE_ONLY)
  sylva_test(test_hil_replay SOURCES replay/test_hil_replay.cpp LIBS sylva_drivers LABELS unit)
endif()
