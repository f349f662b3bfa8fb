# Fuzzing (docs/FUZZING.md). One libFuzzer harness per parser in tests/fuzz/fuzz_<name>.cpp.
#  - Always (any compiler): fuzz_replay_<name> feeds the generated seed corpus and the committed
#    regression inputs (tests/fuzz/regressions/<name>/) to the harness as an ordinary test.
#  - With -DSYLVA_FUZZ=ON and clang: fuzz_<name>, the libFuzzer binary, for campaigns
#    (tests/fuzz/run_campaigns.sh).
if(SYLVA_PORTABLE_ONLY)
  return()
endif()

set(SYLVA_FUZZ_TARGETS xt32 vlp16 vlp16_position pose can_mapping candump mcap las ply pcd toml)
set(SYLVA_FUZZ_SEEDS ${CMAKE_CURRENT_BINARY_DIR}/fuzz_seeds)
set(SYLVA_FUZZ_DIR ${CMAKE_CURRENT_SOURCE_DIR}/fuzz)

add_executable(fuzz_seed_corpus ${SYLVA_FUZZ_DIR}/seed_corpus.cpp)
target_link_libraries(fuzz_seed_corpus PRIVATE sylva_drivers)
sylva_warnings(fuzz_seed_corpus)
if(NOT SYLVA_FUZZ)
  add_test(NAME fuzz.seed_corpus
           COMMAND fuzz_seed_corpus ${SYLVA_FUZZ_SEEDS} ${SYLVA_SHARED_DATA} ${PROJECT_SOURCE_DIR})
  set_tests_properties(fuzz.seed_corpus PROPERTIES FIXTURES_SETUP fuzz_seeds LABELS unit)
endif()

foreach(name IN LISTS SYLVA_FUZZ_TARGETS)
  set(sources ${SYLVA_FUZZ_DIR}/fuzz_${name}.cpp)
  set(libs sylva_drivers)
  if(name STREQUAL "toml")
    # The loader alone (not all of sylva_pipeline): it needs only the config headers and toml++.
    list(APPEND sources ${PROJECT_SOURCE_DIR}/rt/pipeline/config_loader.cpp)
    list(APPEND libs tomlplusplus::tomlplusplus)
  endif()
  if(SYLVA_FUZZ)
    add_executable(fuzz_${name} ${sources})
    target_link_libraries(fuzz_${name} PRIVATE ${libs})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_replay_${name} ${sources} ${SYLVA_FUZZ_DIR}/replay_main.cpp)
    target_link_libraries(fuzz_replay_${name} PRIVATE ${libs})
    sylva_warnings(fuzz_replay_${name})
    set(inputs ${SYLVA_FUZZ_SEEDS}/${name})
    if(EXISTS ${SYLVA_FUZZ_DIR}/regressions/${name})
      list(APPEND inputs ${SYLVA_FUZZ_DIR}/regressions/${name})
    endif()
    if(EXISTS ${SYLVA_FUZZ_DIR}/corpus/${name})  # committed seeds
      list(APPEND inputs ${SYLVA_FUZZ_DIR}/corpus/${name})
    endif()
    add_test(NAME fuzz.replay_${name} COMMAND fuzz_replay_${name} ${inputs})
    set_tests_properties(fuzz.replay_${name} PROPERTIES FIXTURES_REQUIRED fuzz_seeds LABELS unit)
  endif()
endforeach()
