# retro_add_test(<name> SOURCES <files...> [LIBS <targets...>] [LABELS <labels...>] [TIMEOUT <s>]
#                [RESOURCE_LOCK <name>])
#   One GoogleTest executable; every TEST() becomes its own CTest test (discovered before running).
#   Linked automatically: GTest (gtest_main, gmock), retro::test_support, retro::firmware_core.
#   Label `long` marks tests that are skipped in the sanitizer pass (documented in docs/testing.md).
function(retro_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT;RESOURCE_LOCK" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "retro_add_test(${name}): SOURCES is required")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  # Tests labelled long run in Release only (host_tools/bootstrap.sh excludes the label from the
  # sanitizer suite), so a Sanitize tree does not spend CI minutes compiling them.
  if(CMAKE_BUILD_TYPE STREQUAL "Sanitize" AND "long" IN_LIST ARG_LABELS)
    return()
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE retro::test_support retro::firmware_core ${ARG_LIBS}
                        GTest::gmock GTest::gtest_main)
  retro_target_warnings(${name})
  gtest_discover_tests(${name}
    DISCOVERY_MODE PRE_TEST
    PROPERTIES TIMEOUT ${ARG_TIMEOUT}
    WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
  # Labels are set after discovery: gtest_discover_tests' PROPERTIES (CMake 3.25) flattens a list value,
  # so "sim;faults" would keep only the first label. The discovery script defines ${name}_TESTS; this
  # file, included after it, labels those tests.
  # RESOURCE_LOCK keeps tests that must not share the CPUs apart (a SCHED_FIFO thread starves a QEMU guest
  # whose tests have real-time bounds).
  if(ARG_LABELS OR ARG_RESOURCE_LOCK)
    set(props "")
    if(ARG_LABELS)
      string(APPEND props " LABELS \"${ARG_LABELS}\"")
    endif()
    if(ARG_RESOURCE_LOCK)
      string(APPEND props " RESOURCE_LOCK \"${ARG_RESOURCE_LOCK}\"")
    endif()
    set(labels_file "${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake")
    file(WRITE "${labels_file}"
         "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES${props})\nendif()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${labels_file}")
  endif()
endfunction()

# retro_add_benchmark(<name> SOURCES <files...> [LIBS <targets...>])
#   One Google Benchmark executable (not run by ctest; run it by hand, see docs/peers.md).
function(retro_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE retro::firmware_core ${ARG_LIBS} benchmark::benchmark)
  retro_target_warnings(${name})
endfunction()
