# The pose wire protocol: encode/parse, CRC, fragments, the receiver over UDP and Unix sockets.
if(NOT SYLVA_PORTABLE_ONLY)
  sylva_test(test_pose_protocol SOURCES pose/test_pose_protocol.cpp LIBS sylva_drivers LABELS unit)
endif()
