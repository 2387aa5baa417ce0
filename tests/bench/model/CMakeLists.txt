# Arm model benchmarks: every algorithm side by side with Orocos KDL's equivalent in the same run, plus the
# derivative strategies (dual-number RNEA + M^-1, all-dual ABA, finite differences) and Eigen product forms.
# Run: build/tests/bench/model/bench_model --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
find_package(orocos_kdl CONFIG QUIET)
if(NOT orocos_kdl_FOUND)
  retro_missing_test_package(liborocos-kdl-dev "bench_model (its KDL baseline)")
  return()
endif()
retro_add_benchmark(bench_model SOURCES bench_model.cpp LIBS ${orocos_kdl_LIBRARIES})
target_include_directories(bench_model SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_include_directories(bench_model PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../../model")
# Instruction counts of the derivatives, shipped vs previous, one version per executable (docs/model.md):
#   valgrind --tool=callgrind --toggle-collect='*run_calls*' build/tests/bench/model/derivatives_callgrind aba
add_executable(derivatives_callgrind derivatives_callgrind.cpp)
target_link_libraries(derivatives_callgrind PRIVATE retro::firmware_core)
retro_target_warnings(derivatives_callgrind)
add_executable(derivatives_callgrind_old derivatives_callgrind.cpp)
target_link_libraries(derivatives_callgrind_old PRIVATE retro::firmware_core)
target_compile_definitions(derivatives_callgrind_old PRIVATE RETRO_OLD_DERIVATIVES)
retro_target_warnings(derivatives_callgrind_old)
