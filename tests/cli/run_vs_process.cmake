# `sylva run --replay REC --speed 0` (the daemon's threads, lockstep) must give the same trees as
# `sylva process --recording REC` (both with --reconstruct-all, so the stems are compared too): trees.csv, stem_curve.csv and terrain.csv byte for byte (the
# tolerance in lockstep is zero: same messages in the same order into the same Mission).
#   cmake -DSYLVA=<sylva> -DRECORDING=<mcap> -DCONFIG=<toml> -DWORK=<dir> -P run_vs_process.cmake
file(REMOVE_RECURSE ${WORK})
execute_process(COMMAND ${SYLVA} process --recording ${RECORDING} --config ${CONFIG} --reconstruct-all --out ${WORK}/process
                RESULT_VARIABLE s1 OUTPUT_VARIABLE o1 ERROR_VARIABLE e1)
if(NOT s1 EQUAL 0)
  message(FATAL_ERROR "sylva process failed (${s1}):\n${o1}${e1}")
endif()
execute_process(COMMAND ${SYLVA} run --replay ${RECORDING} --speed 0 --config ${CONFIG} --reconstruct-all --out ${WORK}/run
                RESULT_VARIABLE s2 OUTPUT_VARIABLE o2 ERROR_VARIABLE e2)
if(NOT s2 EQUAL 0)
  message(FATAL_ERROR "sylva run failed (${s2}):\n${o2}${e2}")
endif()
if(NOT o2 MATCHES "scans \\(0 dropped\\)")
  message(FATAL_ERROR "sylva run dropped scans in lockstep:\n${o2}${e2}")
endif()
# Both write the tree list through the same marteloscope exports: compared byte for byte.
foreach(f trees.csv stem_curve.csv terrain.csv)
  file(READ ${WORK}/process/${f} a)
  file(READ ${WORK}/run/${f} b)
  if(NOT a STREQUAL b)
    message(FATAL_ERROR "${f} differs between sylva process and sylva run --replay:\n--- process ---\n${a}\n--- run ---\n${b}")
  endif()
endforeach()
file(STRINGS ${WORK}/run/trees.csv rows)
list(LENGTH rows n)
if(n LESS 2)
  message(FATAL_ERROR "no tree in trees.csv: the fixture recording is too short to test anything")
endif()
file(STRINGS ${WORK}/run/stem_curve.csv curve_rows)
list(LENGTH curve_rows m)
if(m LESS 2)
  message(FATAL_ERROR "no stem curve row: nothing reconstructed, the comparison would be vacuous")
endif()
message(STATUS "ok: ${n} tree rows and ${m} stem-curve rows identical\n${o1}\n${o2}")
