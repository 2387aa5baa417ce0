# Tests. Each area owns tests/<area>/CMakeLists.txt and registers its executables with
# retro_add_test(); benchmarks live in tests/bench/<area>/ and use retro_add_benchmark().
include(RetroTestPackages)
find_package(GTest QUIET)
if(NOT GTest_FOUND OR NOT TARGET GTest::gmock)
  retro_missing_test_package("libgtest-dev libgmock-dev" "the test suite (tests/)")
  return()
endif()
include(GoogleTest)
include(RetroTesting)

add_subdirectory(support)

# Areas whose tests run only in Release (their labels are excluded from the sanitizer suite, see
# host_tools/bootstrap.sh): skipping them in a Sanitize tree saves CI building what it never runs (the
# embedded host program alone took 18 min to compile with ASan on the 2-core machine).
set(RETRO_RELEASE_ONLY_TEST_AREAS embedded vm install)

# A developer building one area can leave others out (e.g. -DRETRO_SKIP_TEST_AREAS="embedded;vm").
set(RETRO_SKIP_TEST_AREAS "" CACHE STRING "Folder names under tests/ not to configure")

file(GLOB children LIST_DIRECTORIES true CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*")
list(SORT children)
foreach(child IN LISTS children)
  get_filename_component(name "${child}" NAME)
  if(IS_DIRECTORY "${child}" AND EXISTS "${child}/CMakeLists.txt"
     AND NOT name STREQUAL "support" AND NOT name STREQUAL "bench"
     AND NOT (CMAKE_BUILD_TYPE STREQUAL "Sanitize" AND name IN_LIST RETRO_RELEASE_ONLY_TEST_AREAS)
     AND NOT name IN_LIST RETRO_SKIP_TEST_AREAS)
    add_subdirectory("${child}")
  endif()
endforeach()

if(RETRO_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    retro_missing_test_package(libbenchmark-dev "the benchmarks (tests/bench/)")
  endif()
endif()
