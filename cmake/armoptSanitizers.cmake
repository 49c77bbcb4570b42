# Sanitizer and fuzzer builds (the presets asan and fuzz of CMakePresets.json; README, "Sanitizers
# and fuzzing"). Off by default: the release build is untouched.
#
# ARMOPT_SANITIZE is the list given to -fsanitize= (e.g. "address,undefined"). It applies to every
# target of the tree, armopt's and the test framework's alike, through add_compile_options and
# add_link_options, so no target needs its own flags. -fno-sanitize-recover=all makes every report
# (UBSan's included, which by default only prints) end the process with an error, so that ctest
# sees it; -fno-omit-frame-pointer keeps the reports' stacks whole at -O1.
#
# ARMOPT_BUILD_FUZZERS adds fuzz/ (libFuzzer: clang only). Its libraries are then compiled with
# -fsanitize=fuzzer-no-link as well (coverage instrumentation without libFuzzer's main), and the
# fuzz targets themselves link with -fsanitize=fuzzer.
set(ARMOPT_SANITIZE "" CACHE STRING "Sanitizers for every target, as given to -fsanitize= (empty: none)")
option(ARMOPT_BUILD_FUZZERS "Build the libFuzzer targets of fuzz/ (clang; implies coverage instrumentation)" OFF)

if(ARMOPT_BUILD_FUZZERS AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "ARMOPT_BUILD_FUZZERS needs clang++ (libFuzzer): configure with "
                      "-DCMAKE_CXX_COMPILER=clang++ or use the preset fuzz")
endif()

if(ARMOPT_SANITIZE)
  add_compile_options(-fsanitize=${ARMOPT_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${ARMOPT_SANITIZE})
endif()
if(ARMOPT_BUILD_FUZZERS)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
