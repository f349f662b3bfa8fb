# The live view of `sylva run` (docs/RUNTIME.md "Live view"): its documents from a mission state,
# its HTTP server over loopback sockets, the Runtime's payload hook (in test_runtime), and the
# page in headless Chromium during a replay of the `small` fixture recording (runtime_cli.cmake).
if(SYLVA_PORTABLE_ONLY)
  return()
endif()
sylva_test(test_live_view SOURCES pipeline/test_live_view.cpp LIBS sylva_pipeline LABELS unit)
# The client side of cpp-httplib, with the library's own flags (toolchains/dependencies.cmake).
sylva_test(test_live_server SOURCES pipeline/test_live_server.cpp
           LIBS sylva_http PkgConfig::CPPHTTPLIB Threads::Threads LABELS unit)

find_program(SYLVA_PYTHON3 python3)
set(live_view_python ${SYLVA_PYTHON3})
if(NOT SYLVA_PYTHON3)  # skipped with a message, as without chromium
  set(live_view_python sh -c "echo 'SKIP: python3 not found (toolchains/install-deps-debian.sh)'; exit 77" --)
endif()
add_test(NAME runtime.live_view_browser
         COMMAND ${live_view_python} ${CMAKE_CURRENT_SOURCE_DIR}/cli/live_view.py
                 --sylva $<TARGET_FILE:sylva>
                 --recording ${CMAKE_CURRENT_BINARY_DIR}/runtime_cli/small/recording.mcap
                 --config ${CMAKE_CURRENT_SOURCE_DIR}/cli/fixtures/live_view/live.toml
                 --work ${CMAKE_CURRENT_BINARY_DIR}/live_view)
set_tests_properties(runtime.live_view_browser PROPERTIES
                     FIXTURES_REQUIRED rt_recording LABELS "unit;cli" SKIP_RETURN_CODE 77
                     TIMEOUT 600)
add_test(NAME runtime.live_view_bind_failure
         COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:sylva>;run;--config;${CMAKE_CURRENT_SOURCE_DIR}/cli/fixtures/live_view/not_local.toml;--replay;${CMAKE_CURRENT_BINARY_DIR}/runtime_cli/small/recording.mcap;--out;${CMAKE_CURRENT_BINARY_DIR}/live_view_bind"
                 -DEXPECT_STATUS=2
                 "-DEXPECT_OUTPUT=live view: cannot listen on 192\\.0\\.2\\.1:8080 \\(live_view\\.bind_address = .192\\.0\\.2\\.1., live_view\\.port = 8080\\)"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.cmake)
set_tests_properties(runtime.live_view_bind_failure PROPERTIES
                     FIXTURES_REQUIRED rt_recording LABELS "unit;cli")
