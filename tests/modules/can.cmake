# SocketCAN through socket pairs, the signal mapping, sylva's status frame, candump logs.
if(NOT SYLVA_PORTABLE_ONLY)
  sylva_test(test_can SOURCES can/test_can.cpp LIBS sylva_drivers LABELS unit)
endif()
