# RETRO adjustment benchmark (owner: adjustment engineer). Run by hand; docs/retro_math.md has the figures.
retro_add_benchmark(bench_adjust SOURCES bench_adjust.cpp)
