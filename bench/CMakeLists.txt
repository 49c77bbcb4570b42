# Speed is measured here, never asserted in a test. Run in Release:
#   build/release/bench/armopt_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
file(GLOB dynamics_bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
if(dynamics_bench_sources)
  add_executable(armopt_bench ${dynamics_bench_sources})
  target_link_libraries(armopt_bench PRIVATE armopt::dynamics armopt::identification armopt::arm_optimal_control
    armopt::control benchmark::benchmark benchmark::benchmark_main armopt_warnings)
  target_compile_definitions(armopt_bench PRIVATE ARMOPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
