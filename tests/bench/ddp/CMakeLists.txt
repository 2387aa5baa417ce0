# DDP benchmarks (owner: DDP engineer). Run by hand; docs/ddp.md has the table and the commands.
# bench_ddp uses RETRO_ARCH_FLAGS (-mavx2 -mfma); bench_ddp_native adds -march=native for the comparison.
retro_add_benchmark(bench_ddp SOURCES bench_ddp.cpp)
retro_add_benchmark(bench_ddp_native SOURCES bench_ddp.cpp)
# GCC 12 reports a false -Wmaybe-uninitialized inside its own avx512fintrin.h at -march=native.
  target_compile_options(bench_ddp_native PRIVATE -march=native -Wno-maybe-uninitialized)
