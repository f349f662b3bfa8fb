# The daemon's command line: `sylva run` against `sylva process` on the same recording, SIGTERM,
# the budget check, `sylva bench deadline --check`, the live back-end over loopback sockets, the
# systemd unit. One fixture recording (the `small` scenario, 8 s of walk) is simulated once and
# shared.
if(SYLVA_PORTABLE_ONLY)
  return()
endif()
set(RT_F ${CMAKE_CURRENT_SOURCE_DIR}/cli/fixtures/runtime)
set(RT_WORK ${CMAKE_CURRENT_BINARY_DIR}/runtime_cli)
set(RT_REC ${RT_WORK}/small/recording.mcap)

add_test(NAME runtime.fixture_recording
         COMMAND $<TARGET_FILE:sylva> simulate --scenario small --duration-s 8 --threads 2
                 --out ${RT_WORK}/small)
set_tests_properties(runtime.fixture_recording PROPERTIES FIXTURES_SETUP rt_recording LABELS "unit;cli")
# 45 s of the same walk (3 payloads) for the kill-and-resume test, which needs payloads to lose.
add_test(NAME runtime.fixture_recording_45s
         COMMAND $<TARGET_FILE:sylva> simulate --scenario small --duration-s 45 --threads 2
                 --out ${RT_WORK}/small45)
set_tests_properties(runtime.fixture_recording_45s PROPERTIES FIXTURES_SETUP rt_recording_45s
                     LABELS "unit;cli")

add_test(NAME runtime.run_equals_process
         COMMAND ${CMAKE_COMMAND} -DSYLVA=$<TARGET_FILE:sylva> -DRECORDING=${RT_REC}
                 -DCONFIG=${RT_F}/test.toml -DWORK=${RT_WORK}/equal -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/run_vs_process.cmake)
add_test(NAME runtime.sigterm
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/sigterm.sh $<TARGET_FILE:sylva> ${RT_REC}
                 ${RT_F}/test.toml ${RT_WORK}/sigterm)
add_test(NAME runtime.budget_too_small
         COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:sylva>;run;--config;${RT_F}/tiny_budget.toml;--replay;${RT_REC};--out;${RT_WORK}/tiny"
                 -DEXPECT_STATUS=2
                 "-DEXPECT_OUTPUT=memory.memory_budget_mb: the buffers need [0-9.]+ MB but the budget is 16.0 MB.*scan slots \\(64 x 131072 points x 24 B\\): 192.0 MB"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.cmake)
add_test(NAME runtime.bench_check_fails_on_a_broken_budget
         COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:sylva>;bench;deadline;--recording;${RT_REC};--speed;0;--config;${RT_F}/rss_budget.toml;--out;${RT_WORK}/bench.json;--check"
                 -DEXPECT_STATUS=1 "-DEXPECT_OUTPUT=budget broken: peak_rss_mb = [0-9.]+, budget 1.000.*|wrote .*bench.json.*budget broken: peak_rss_mb"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.cmake)
# The live back-end end to end: `sylva replay` sends the recording over loopback UDP (packets) and
# a Unix socket (poses) at 1x into `sylva run` with sources.backend = "live"; it ends by
# sources.live_idle_end_s (about 15 s in release).
add_test(NAME runtime.live_end_to_end
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/live_e2e.sh $<TARGET_FILE:sylva> ${RT_REC}
                 ${RT_F}/test.toml ${RT_WORK}/live 1)
add_test(NAME runtime.live_end_to_end_4x
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/live_e2e.sh $<TARGET_FILE:sylva> ${RT_REC}
                 ${RT_F}/test.toml ${RT_WORK}/live4 4)
# Kill and resume (issue 8): 20 SIGKILLs at random moments of a lockstep replay with --store, each
# followed by a restart on the same store; nothing stored is lost and the final trees match an
# uninterrupted run (tests/cli/kill_resume.sh, docs/RUNTIME.md).
add_test(NAME runtime.kill_and_resume
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/kill_resume.sh $<TARGET_FILE:sylva>
                 ${RT_WORK}/small45/recording.mcap ${RT_F}/test.toml ${RT_WORK}/kill_resume 0 20)
set_tests_properties(runtime.kill_and_resume PROPERTIES FIXTURES_REQUIRED rt_recording_45s
                     LABELS "unit;cli")
# CAN hardware-in-the-loop (issue 7): `sylva run --replay` with can.interface = "unix:...", a
# candump log sent by `sylva replay --can-log --can-unix`; every frame counted, status frames back.
# runtime.can_hil_live: the live back-ends too, one `sylva replay` sending packets, poses and CAN.
add_test(NAME runtime.can_hil
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/can_hil.sh $<TARGET_FILE:sylva> ${RT_REC}
                 ${RT_F}/test.toml ${RT_WORK}/can_hil replay)
add_test(NAME runtime.can_hil_live
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/can_hil.sh $<TARGET_FILE:sylva> ${RT_REC}
                 ${RT_F}/test.toml ${RT_WORK}/can_hil_live live)
# A CAN device that cannot be opened: exit 2, the key and the device named.
add_test(NAME runtime.can_open_error_names_the_key
         COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:sylva>;run;--config;${RT_F}/can_bad_socket.toml;--replay;${RT_REC};--out;${RT_WORK}/can_bad"
                 -DEXPECT_STATUS=2 "-DEXPECT_OUTPUT=can.interface = \"unix:/nonexistent-sylva-dir/can.sock\": unix /nonexistent-sylva-dir/can.sock: bind: "
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.cmake)
# `sylva replay --can-log` with nobody listening names the key to set; --can-log needs --can-unix.
add_test(NAME runtime.replay_can_without_a_daemon
         COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:sylva>;replay;--can-log;${RT_F}/robot.log;--can-unix;${RT_WORK}/nobody-listens.sock"
                 -DEXPECT_STATUS=1 "-DEXPECT_OUTPUT=--can-log .*robot.log: .*nobody-listens.sock: connect: .*can.interface = \"unix:"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.cmake)
add_test(NAME runtime.replay_can_log_needs_can_unix
         COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:sylva>;replay;--can-log;${RT_F}/robot.log"
                 -DEXPECT_STATUS=2 "-DEXPECT_OUTPUT=--can-log and --can-unix go together"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.cmake)
set_tests_properties(runtime.replay_can_without_a_daemon runtime.replay_can_log_needs_can_unix
                     PROPERTIES LABELS "unit;cli")
set_tests_properties(runtime.can_hil runtime.can_hil_live runtime.can_open_error_names_the_key
                     PROPERTIES FIXTURES_REQUIRED rt_recording LABELS "unit;cli")
set_tests_properties(runtime.run_equals_process runtime.sigterm runtime.budget_too_small
                     runtime.bench_check_fails_on_a_broken_budget runtime.live_end_to_end
                     runtime.live_end_to_end_4x
                     PROPERTIES FIXTURES_REQUIRED rt_recording LABELS "unit;cli")
add_test(NAME runtime.live_bind_error_names_the_keys
         COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:sylva>;run;--config;${RT_F}/live.toml"
                 -DEXPECT_STATUS=2 "-DEXPECT_OUTPUT=lidar.bind_address:lidar.data_port = 192.0.2.1:2368: udp 192.0.2.1:2368: bind: "
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.cmake)
add_test(NAME runtime.systemd_unit_verifies
         COMMAND ${CMAKE_COMMAND} -DUNIT=${PROJECT_SOURCE_DIR}/config/systemd/sylva.service
                 -DSYLVA=$<TARGET_FILE:sylva> -DWORK=${RT_WORK}/systemd
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/systemd_verify.cmake)
set_tests_properties(runtime.live_bind_error_names_the_keys runtime.systemd_unit_verifies
                     PROPERTIES LABELS "unit;cli")
set_tests_properties(runtime.systemd_unit_verifies PROPERTIES SKIP_RETURN_CODE 77)
