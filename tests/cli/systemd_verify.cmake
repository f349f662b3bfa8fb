# `systemd-analyze verify` on config/systemd/sylva.service, with ExecStart pointing at the built
# binary (the unit names /usr/bin/sylva, absent in a build tree). Skips (status 77) without the tool.
#   cmake -DUNIT=<sylva.service> -DSYLVA=<built sylva> -DWORK=<dir> -P systemd_verify.cmake
find_program(ANALYZE systemd-analyze)
if(NOT ANALYZE)
  message("systemd-analyze not found: skipped")
  cmake_language(EXIT 77)
endif()
file(READ ${UNIT} text)
string(REPLACE "/usr/bin/sylva" "${SYLVA}" text "${text}")
file(MAKE_DIRECTORY ${WORK})
file(WRITE ${WORK}/sylva.service "${text}")
execute_process(COMMAND ${ANALYZE} verify ${WORK}/sylva.service RESULT_VARIABLE status
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT status EQUAL 0 OR NOT "${out}${err}" STREQUAL "")
  message(FATAL_ERROR "systemd-analyze verify: status ${status}\n${out}${err}")
endif()
message(STATUS "ok: systemd-analyze verify passed")
