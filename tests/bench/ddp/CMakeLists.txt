# DDP benchmarks (owner: DDP engineer). Run by hand; docs/ddp.md has the table and the commands.
# bench_ddp uses RETRO_ARCH_FLAGS (-mavx2 -mfma); bench_ddp_native adds -march=native for the comparison.
# Both link Ipopt (the baseline measured in the same run; the transcription is tests/ddp/shooting_nlp.hpp).
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
endif()
if(NOT TARGET PkgConfig::IPOPT)
  retro_missing_test_package(coinor-libipopt-dev "bench_ddp (its Ipopt baseline)")
  return()
endif()
retro_add_benchmark(bench_ddp SOURCES bench_ddp.cpp LIBS PkgConfig::IPOPT)
# A -march=native binary is only meaningful on the machine that built it, so CI (host_tools/bootstrap.sh)
# turns it off and saves the longest compile of the tree (133 s); by hand it is on.
option(RETRO_BENCH_NATIVE "Also build bench_ddp_native (-march=native) for the flags comparison" ON)
if(RETRO_BENCH_NATIVE)
  retro_add_benchmark(bench_ddp_native SOURCES bench_ddp.cpp LIBS PkgConfig::IPOPT)
  # GCC 12 reports a false -Wmaybe-uninitialized inside its own avx512fintrin.h at -march=native.
  target_compile_options(bench_ddp_native PRIVATE -march=native -Wno-maybe-uninitialized)
endif()
