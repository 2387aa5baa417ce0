# Worst-case timing harness: `retro timing` runs and reports a sane structure (small N), the
# harness reproduces `retro sim`'s run tick by tick, and a callgrind instruction-count bound on fixed
# controller ticks. Timing itself is never asserted (docs/verification.md has the figures).
# Labels: timing (listed first: with CMake 3.25's gtest_discover_tests only the first label of a list
# arrived, until retro_add_test labels after discovery); long makes them Release only (the retro tool is
# not built in the sanitizer tree, and valgrind runs on the Release binary only).
find_package(nlohmann_json 3.10 QUIET)
if(TARGET retro AND TARGET sim_hal AND TARGET nlohmann_json::nlohmann_json)
  retro_add_test(test_timing_harness SOURCES test_timing_harness.cpp
                 LIBS nlohmann_json::nlohmann_json LABELS timing tools long RESOURCE_LOCK realtime_cpu)
endif()
if(TARGET test_timing_harness)
  target_compile_definitions(test_timing_harness PRIVATE RETRO_BIN="$<TARGET_FILE:retro>")
  add_dependencies(test_timing_harness retro)
endif()

find_program(RETRO_VALGRIND_EXECUTABLE valgrind)
if(NOT RETRO_VALGRIND_EXECUTABLE AND CMAKE_BUILD_TYPE STREQUAL "Release")
  retro_missing_test_package(valgrind "test_timing_callgrind (instruction-count bounds)")
endif()
if(TARGET retro AND TARGET sim_hal AND RETRO_VALGRIND_EXECUTABLE AND CMAKE_BUILD_TYPE STREQUAL "Release")
  retro_add_test(test_timing_callgrind SOURCES test_timing_callgrind.cpp LABELS timing long TIMEOUT 300)
  target_compile_definitions(test_timing_callgrind PRIVATE RETRO_BIN="$<TARGET_FILE:retro>"
                             RETRO_VALGRIND="${RETRO_VALGRIND_EXECUTABLE}")
  add_dependencies(test_timing_callgrind retro)
endif()
