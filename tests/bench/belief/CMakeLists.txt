# Belief benchmarks: one observation update + full horizon prediction (T = 100), and its parts.
retro_add_benchmark(bench_belief SOURCES bench_belief.cpp)
target_include_directories(bench_belief PRIVATE "${PROJECT_SOURCE_DIR}/host_tools/include")
