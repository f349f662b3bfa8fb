# The sylva binary's command line: exit statuses and messages (tests/cli/expect.cmake).
if(SYLVA_PORTABLE_ONLY)
  return()
endif()

# sylva_cli_test(NAME STATUS REGEX ARGS...)
function(sylva_cli_test name status regex)
  add_test(NAME cli.${name}
           COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:sylva>;${ARGN}" -DEXPECT_STATUS=${status}
                   "-DEXPECT_OUTPUT=${regex}" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.cmake)
  set_tests_properties(cli.${name} PROPERTIES LABELS "unit;cli")
endfunction()

set(F ${CMAKE_CURRENT_SOURCE_DIR}/cli/fixtures)
sylva_cli_test(help 0 "Subcommands:.*demo.*config.*version" --help)
sylva_cli_test(version 0 "sylva [0-9]+\\.[0-9]+\\.[0-9]+.*build type" version)
sylva_cli_test(unknown_subcommand 2 "sylva: .*frobnicate.*Run 'sylva --help'" frobnicate)
sylva_cli_test(bad_flag 2 "sylva: .*--no-such-flag" demo --no-such-flag)
sylva_cli_test(config_check_help 0 "Validate FILE strictly" config check --help)
sylva_cli_test(config_check_default 0 "configuration is valid" config check ${PROJECT_SOURCE_DIR}/config/sylva.toml)
sylva_cli_test(config_check_unknown_key 2
  "unknown_key.toml:4: key 'payload.voxel_size': unknown key \\(did you mean 'payload.voxel_size_m'\\?\\)"
  config check ${F}/unknown_key.toml)
sylva_cli_test(config_check_wrong_type 2
  "wrong_type.toml:5: key 'segmentation.dbscan_min_points': expected an integer in \\[1, 10000\\], found the string \"twenty\""
  config check ${F}/wrong_type.toml)
sylva_cli_test(config_check_out_of_range 2
  "out_of_range.toml:7: key 'rht.iterations': expected an integer in \\[1, 1000000\\], found the integer 0"
  config check ${F}/out_of_range.toml)
sylva_cli_test(config_check_missing_file 2 "cannot open" config check /nonexistent.toml)
sylva_cli_test(demo_bad_config 2 "unknown_key.toml:4" demo --config ${F}/unknown_key.toml)
sylva_cli_test(config_defaults 0 "config_version = 1" config defaults)

# Exports, tree store and report (issue 8): errors name what is missing.
sylva_cli_test(export_no_store 1 "no_such_store/trees.sqlite: no tree store here"
  export --store ${CMAKE_CURRENT_BINARY_DIR}/no_such_store --out ${CMAKE_CURRENT_BINARY_DIR}/export_out)
sylva_cli_test(report_no_result 1 "sylva report: .*no_such_result/trees.csv"
  report ${CMAKE_CURRENT_BINARY_DIR}/no_such_result)
sylva_cli_test(process_help_exports 0 "--no-clouds.*--store" process --help)
# Drivers (docs/DRIVERS.md): usage errors of the HIL and socket tools, and a short soak.
sylva_cli_test(replay_needs_a_source 2 "exactly one of --recording and --pcap" replay --udp 127.0.0.1:2368)
sylva_cli_test(replay_bad_udp 2 "--udp: expected a port number" replay --pcap x.pcap --udp 127.0.0.1:99999)
sylva_cli_test(send_poses_needs_a_destination 2 "exactly one of --udp HOST:PORT and --unix PATH" send-poses --tum x.tum)
sylva_cli_test(send_poses_g2o_needs_stamps 2 "cannot open|--stamps" send-poses --g2o /nonexistent.g2o --udp 127.0.0.1:5600)
sylva_cli_test(soak_udp_short 0 "lost 0, reordered 0.*kernel drops 0" soak-udp --sensor vlp16 --return strongest --seconds 1)

# sylva decode on a VLP-16 capture with position packets on port 8308 (generated fixture: 4 data
# packets, 3 position packets of which one has a wrong NMEA checksum; stderr comes after stdout).
sylva_cli_test(decode_vlp16_position_packets 0
  "packets: 4 on port 2368, 0 on other ports, 0 of another size, 0 invalid.*position packets: 3 on port 8308, 1 invalid, 1 with a valid fix. last: PPS locked, .GPRMC,120002,A,3351.5230,S.*warning: record 4: position packet: NMEA checksum: sentence says 0x00"
  decode --pcap ${F}/vlp16_with_position.pcap --sensor vlp16 --out ${CMAKE_CURRENT_BINARY_DIR}/vlp16_position.ply)
sylva_cli_test(decode_vlp16_position_port_off 0
  "packets: 4 on port 2368, 3 on other ports, 0 of another size, 0 invalid"
  decode --pcap ${F}/vlp16_with_position.pcap --sensor vlp16 --position-port 0 --out ${CMAKE_CURRENT_BINARY_DIR}/vlp16_position_off.ply)

# A sparse registered cloud: the paper's segmentation finds nothing and says so; the sparse-cloud
# preset finds plausible trees (skipped without ../shared/data).
add_test(NAME cli.process_sparse_cloud
         COMMAND ${CMAKE_COMMAND} -DSYLVA=$<TARGET_FILE:sylva> -DDATA=${SYLVA_SHARED_DATA}
                 -DPRESET=${PROJECT_SOURCE_DIR}/config/sparse_cloud.toml
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/sparse_cloud -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/sparse_cloud.cmake)
set_tests_properties(cli.process_sparse_cloud PROPERTIES LABELS "unit;cli" SKIP_REGULAR_EXPRESSION "SKIPPED:")
