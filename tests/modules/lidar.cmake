# LiDAR packets: pcap reader, XT32 / VLP-16 parsers, decoders, encoders, revolution assembly.
if(NOT SYLVA_PORTABLE_ONLY)
  sylva_test(test_lidar SOURCES lidar/test_pcap.cpp lidar/test_xt32.cpp lidar/test_vlp16.cpp
             lidar/test_assembler.cpp lidar/test_encoders.cpp lidar/test_vlp16_position.cpp LIBS sylva_drivers LABELS unit)
  # The socket driver over loopback at the sensors' packet rates (a few seconds).
  sylva_test(test_lidar_udp SOURCES lidar/test_lidar_udp.cpp lidar/test_vlp16_position_udp.cpp LIBS sylva_drivers LABELS unit)
endif()
