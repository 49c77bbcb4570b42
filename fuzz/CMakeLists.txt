# libFuzzer targets, one per reader of user files (README, "Sanitizers and fuzzing"): built only
# with ARMOPT_BUILD_FUZZERS (clang; cmake/armoptSanitizers.cmake), as the preset fuzz does.
#
# Each runs under ctest (label fuzz) for ARMOPT_FUZZ_SECONDS from its seed corpus corpus/<target>/
# (read only: what the run discovers goes to the build tree's corpus/<target>/, a crashing input to
# artifacts/). Every input once found crashing stays in the seed corpus, so each run replays it.
set(ARMOPT_FUZZ_SECONDS 30 CACHE STRING "Seconds each fuzz test runs (libFuzzer -max_total_time)")

add_custom_target(armopt_fuzzers)

function(armopt_fuzzer name dictionary)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} armopt_warnings)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(armopt_fuzzers ${name})
  set(found ${CMAKE_CURRENT_BINARY_DIR}/corpus/${name})
  set(artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts)
  file(MAKE_DIRECTORY ${found} ${artifacts})
  # -timeout: one input over 10 s is a hang (a refusal takes well under a second); -rss_limit_mb:
  # the readers' own limits (rows, bytes) keep far below 2 GB; -max_len: the seeds are a few KB.
  add_test(NAME ${name}
    COMMAND ${name} -max_total_time=${ARMOPT_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048 -max_len=8192
            -dict=${CMAKE_CURRENT_SOURCE_DIR}/${dictionary} -artifact_prefix=${artifacts}/${name}-
            -print_final_stats=1 ${found} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  # The inputs' scratch directories (fuzz_input.hpp) under the build tree: a run that libFuzzer ends
  # without static destructors (a crash, a timeout) leaves its directory there, not in /tmp.
  set(scratch ${CMAKE_CURRENT_BINARY_DIR}/scratch)
  file(MAKE_DIRECTORY ${scratch})
  set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 300 ENVIRONMENT TMPDIR=${scratch})
endfunction()

armopt_fuzzer(fuzz_model json.dict armopt::dynamics)
armopt_fuzzer(fuzz_problem json.dict armopt::arm_optimal_control armopt::dynamics)
armopt_fuzzer(fuzz_table csv.dict armopt::core)
armopt_fuzzer(fuzz_trajectory csv.dict armopt::arm_optimal_control)
