# Evaluation against truth (core/eval, rt/pipeline/evaluation) and `sylva eval` through the binary.
if(SYLVA_PORTABLE_ONLY)
  return()
endif()
sylva_test(test_eval SOURCES eval/test_eval_metrics.cpp eval/test_evaluation.cpp
           LIBS sylva_pipeline LABELS unit)

# The binary on small fixed fixtures (tests/eval/fixtures); sylva_cli_test is in modules/cli.cmake,
# so this file declares its own with the same pattern.
function(sylva_eval_cli_test name status regex)
  add_test(NAME cli.${name}
           COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:sylva>;${ARGN}" -DEXPECT_STATUS=${status}
                   "-DEXPECT_OUTPUT=${regex}" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.cmake)
  set_tests_properties(cli.${name} PROPERTIES LABELS "unit;cli")
endfunction()
set(EF ${CMAKE_CURRENT_SOURCE_DIR}/eval/fixtures)
sylva_eval_cli_test(eval_help 0 "Evaluate a result folder" eval --help)
sylva_eval_cli_test(eval_good 0
  "TP / FN / FP +2 / 0 / 1 \\(matched to small: 0\\).*recall / precision +1.000 / 0.667.*terrain RMSE / bias +5.00 / 5.00 cm"
  eval --truth ${EF}/truth --result ${EF}/result --out ${CMAKE_CURRENT_BINARY_DIR}/eval_good_metrics
  --whole-map --no-align)
# By default only detections inside the truth terrain's extent (grown by 0.2 m) count (here a
# 0.25 m square around the origin: trees 8 and 9 lie beyond it). Without the alignment, which
# would move tree 7 across the square's edge.
sylva_eval_cli_test(eval_plot_only 0
  "detections \\(recon.\\) +1 \\(1\\), 2 outside the plot.*TP / FN / FP +1 / 1 / 0"
  eval --truth ${EF}/truth --result ${EF}/result --out ${CMAKE_CURRENT_BINARY_DIR}/eval_plot_metrics
  --no-align)
sylva_eval_cli_test(eval_bad_number 2
  "result_bad/trees.csv:3: column 'y_m' \\(field 3\\): expected a number, found 'abc'"
  eval --truth ${EF}/truth --result ${EF}/result_bad --out ${CMAKE_CURRENT_BINARY_DIR}/eval_bad_metrics)
sylva_eval_cli_test(eval_missing_truth 1 "cannot open"
  eval --truth ${EF}/no_such_truth --result ${EF}/result --out ${CMAKE_CURRENT_BINARY_DIR}/eval_x)
sylva_eval_cli_test(eval_bad_radius 2 "--match-radius-m must be > 0"
  eval --truth ${EF}/truth --result ${EF}/result --match-radius-m 0)
sylva_eval_cli_test(eval_missing_option 2 "--truth is required"
  eval --result ${EF}/result)
