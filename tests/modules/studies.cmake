# The paper's studies (rt/pipeline/studies, `sylva study ...`): the machinery with a fake runner
# (unit), and each study through the binary on a short walk of the `small` scenario.
if(SYLVA_PORTABLE_ONLY)
  return()
endif()
sylva_test(test_studies SOURCES pipeline/test_studies.cpp LIBS sylva_pipeline LABELS unit)

# The four studies share one simulation: the accuracy study makes it (a fixture), the others
# find it in the same folder and reuse it, and with --reuse-runs also its default run (the
# realigned loop-closure variant and RHT are the same processing). cli.study_clean first removes
# the runs of an earlier ctest, so no result of an older binary is reused. 25 s of the small
# walk; labelled `study`, not `unit`: release CI runs them, the sanitizer builds do not (the
# binary's simulate+process is slow there; the studies' own code runs under the sanitizers in
# test_studies).
set(SYLVA_STUDY_DIR ${CMAKE_CURRENT_BINARY_DIR}/study_small)
add_test(NAME cli.study_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${SYLVA_STUDY_DIR}/runs)
set_tests_properties(cli.study_clean PROPERTIES LABELS "study" FIXTURES_SETUP sylva_study_clean)
function(sylva_study_test study markdown files regexes)
  string(REPLACE "-" "_" name ${study})
  set(reuse "")
  if(NOT study STREQUAL "accuracy")
    set(reuse ";--reuse-runs")
  endif()
  add_test(NAME cli.study_${name}
           COMMAND ${CMAKE_COMMAND}
                   "-DCOMMAND=$<TARGET_FILE:sylva>;study;${study};--scenarios;small;--seeds;1;--duration-s;25;--out;${SYLVA_STUDY_DIR}${reuse}"
                   -DOUT_DIR=${SYLVA_STUDY_DIR} "-DFILES=${files}" -DMARKDOWN=${markdown}
                   "-DEXPECT_MARKDOWN=${regexes}" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_study.cmake)
  set_tests_properties(cli.study_${name} PROPERTIES LABELS "study" RESOURCE_LOCK sylva_study_small)
  if(study STREQUAL "accuracy")
    set_tests_properties(cli.study_${name} PROPERTIES FIXTURES_REQUIRED sylva_study_clean
                                                      FIXTURES_SETUP sylva_study_sim)
  else()
    set_tests_properties(cli.study_${name} PROPERTIES
                         FIXTURES_REQUIRED "sylva_study_clean;sylva_study_sim")
  endif()
endfunction()
sylva_study_test(accuracy accuracy.md "accuracy.json;accuracy.md;accuracy_dbh.svg"
  "\\| small \\(ours\\) \\| small \\(paper\\) \\| All \\(ours\\) \\| All \\(paper\\) \\|;\\| Detection recall \\[%\\] \\|;\\| DBH RMSE \\[cm\\] \\|;\\| Stem centre RMSE \\[cm\\] \\|;\\| Terrain RMSE \\[cm\\] \\|;\\| recall \\(worst plot\\) \\| >= 99 % \\|;\\| Plot \\| Seed \\| True trees \\| Detections \\| Recall \\[%\\] \\| Precision \\[%\\] \\| DBH n \\| DBH RMSE \\[cm\\] \\| Bias \\[cm\\] \\| SD \\[cm\\] \\|;\\| small \\| 1 \\| 6 \\|")
sylva_study_test(loop-closure loop_closure.md "loop_closure.json;loop_closure.md;loop_closure.svg"
  "\\| Variant \\| Detections \\| Recall \\[%\\] \\| Precision \\[%\\] \\| DBH RMSE \\[cm\\] \\|;\\| w/ loop closures \\(realigned\\) \\|;\\| w/o loop closures \\(no realignment\\) \\|;\\| odometry only \\(no pose graph\\) \\|")
sylva_study_test(fitters fitters.md "fitters.json;fitters.md;fitters.svg;configs/config-hough.toml"
  "\\| Fitter \\| small \\[cm\\] \\| All \\[cm\\] \\| Recall \\[%\\] \\| Time per reconstruction \\[ms\\] \\|;\\| RHT \\|;\\| RANSAC\\* \\|;\\| RANSAC \\|;\\| Hough \\|")
sylva_study_test(coverage coverage.md "coverage.json;coverage.md;coverage.svg"
  "\\| Coverage \\[deg\\] \\| Trees with DBH \\| DBH RMSE \\[cm\\] \\| DBH bias \\[cm\\] \\| Stem-curve samples \\| Stem diameter RMSE \\[cm\\] \\|")
# A study that cannot run says why and starts nothing.
sylva_cli_test(study_help 0 "accuracy.*loop-closure.*fitters.*coverage" study --help)
sylva_cli_test(study_bad_config 2 "unknown_key.toml:4" study accuracy --config ${CMAKE_CURRENT_SOURCE_DIR}/cli/fixtures/unknown_key.toml --out ${CMAKE_CURRENT_BINARY_DIR}/study_bad)
sylva_cli_test(study_unknown_scenario 1 "sylva simulate failed with status 2; see .*simulate.log"
  study accuracy --scenarios no_such_scenario --seeds 1 --out ${CMAKE_CURRENT_BINARY_DIR}/study_unknown)
