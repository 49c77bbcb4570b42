# Speed is measured here, never asserted in a test. Run in Release:
#   build/release/bench/armopt_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
file(GLOB dynamics_bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
# bench_optimal_control.cpp solves the arm's problem files through the app glue (armopt::app).
if(NOT TARGET armopt::app)
  list(FILTER dynamics_bench_sources EXCLUDE REGEX "bench_optimal_control\\.cpp$")
endif()
if(dynamics_bench_sources)
  add_executable(armopt_bench ${dynamics_bench_sources})
  target_link_libraries(armopt_bench PRIVATE armopt::dynamics armopt::identification benchmark::benchmark benchmark::benchmark_main armopt_warnings)
  if(TARGET armopt::app)
    target_link_libraries(armopt_bench PRIVATE armopt::app)
    target_compile_definitions(armopt_bench PRIVATE ARMOPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
endif()
