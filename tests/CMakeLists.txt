# Tests. Each area owns tests/<area>/CMakeLists.txt and registers its executables with
# retro_add_test(); benchmarks live in tests/bench/<area>/ and use retro_add_benchmark().
find_package(GTest REQUIRED)
include(GoogleTest)
include(RetroTesting)

add_subdirectory(support)

file(GLOB children LIST_DIRECTORIES true CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*")
list(SORT children)
foreach(child IN LISTS children)
  get_filename_component(name "${child}" NAME)
  if(IS_DIRECTORY "${child}" AND EXISTS "${child}/CMakeLists.txt"
     AND NOT name STREQUAL "support" AND NOT name STREQUAL "bench")
    add_subdirectory("${child}")
  endif()
endforeach()

if(RETRO_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
