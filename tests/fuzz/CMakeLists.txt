# Fuzz targets (docs/fuzzing.md): one LLVMFuzzerTestOneInput per input surface. This file serves two builds.
#
# 1. Standalone, with clang and libFuzzer (the fuzzers themselves; GCC has no libFuzzer):
#      cmake -S tests/fuzz -B build/fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++
#      cmake --build build/fuzz && build/fuzz/fuzz_canopen_codec tests/fuzz/corpus/fuzz_canopen_codec
#    The retro sources under test are compiled here by path with -fsanitize=fuzzer-no-link,address,undefined;
#    code that is only linked in (the CVODE plant, the lockstep runner) is compiled without instrumentation.
# 2. Inside the main (GCC) tree, picked up by tests/CMakeLists.txt like every area: each target's
#    LLVMFuzzerTestOneInput is linked with replay_main.cpp, and the ctest `<target>_corpus` (label fuzz)
#    replays tests/fuzz/corpus/<target>/, so the seeds and every crash reproducer added there stay
#    regression tests in the Release and the Sanitize suites.
set(RETRO_FUZZ_TARGETS fuzz_canopen_codec fuzz_canopen_master fuzz_ball_packet fuzz_candump_line fuzz_scenario fuzz_catch_config)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  # ---- standalone libFuzzer build ---------------------------------------------------------------------
  cmake_minimum_required(VERSION 3.25)
  project(retro_fuzz LANGUAGES CXX)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "tests/fuzz needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++ "
                        "(Debian: clang and libclang-rt-14-dev)")
  endif()
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Fuzz CACHE STRING "" FORCE)  # no build-type flags: the options below are all
  endif()
  set(RETRO_FUZZ_ARCH_FLAGS "-mavx2;-mfma" CACHE STRING "Architecture flags (as RETRO_ARCH_FLAGS of the main tree)")
  option(RETRO_FUZZ_CATCH_CONFIG "Build fuzz_catch_config (the retro tool's catch configuration parser)" ON)
  get_filename_component(RETRO_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)

  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
  find_package(yaml-cpp REQUIRED)
  find_package(SUNDIALS REQUIRED)

  # Include paths and common flags of everything compiled here.
  add_library(fuzz_base INTERFACE)
  target_include_directories(fuzz_base INTERFACE
    "${RETRO_ROOT}/firmware_core/include" "${RETRO_ROOT}/hal/include" "${RETRO_ROOT}/sim_hal/include"
    "${RETRO_ROOT}/sim_hal/drives/include" "${RETRO_ROOT}/host_tools/include" "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(fuzz_base INTERFACE Eigen3::Eigen)
  target_compile_options(fuzz_base INTERFACE -ffp-contract=off ${RETRO_FUZZ_ARCH_FLAGS} -Wall -Wextra)

  # Code under test: coverage-guided and sanitized.
  set(fuzz_cflags -O1 -gline-tables-only -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined
                  -fno-sanitize-recover=all)
  add_library(fuzz_instrumented INTERFACE)
  target_link_libraries(fuzz_instrumented INTERFACE fuzz_base)
  target_compile_options(fuzz_instrumented INTERFACE ${fuzz_cflags})

  # Only linked in (the plant, the runner, the drives and the master behind the tool's --over-can runs,
  # none of them reached from a fuzz input): no instrumentation, -O0 for a short build. Globbed, so that
  # sources added to those areas need no change here.
  file(GLOB fuzz_dep_sources CONFIGURE_DEPENDS "${RETRO_ROOT}/sim_hal/src/*.cpp" "${RETRO_ROOT}/sim_hal/drives/src/*.cpp"
       "${RETRO_ROOT}/hal/src/*.cpp")
  list(REMOVE_ITEM fuzz_dep_sources "${RETRO_ROOT}/sim_hal/src/scenario.cpp")
  add_library(fuzz_sim_deps STATIC ${fuzz_dep_sources})
  target_link_libraries(fuzz_sim_deps PRIVATE fuzz_base
    PUBLIC SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunlinsoldense SUNDIALS::sunmatrixdense)
  target_compile_definitions(fuzz_sim_deps PUBLIC RETRO_SIM_DRIVES_HAVE_PLANT=1)
  target_compile_options(fuzz_sim_deps PRIVATE -O0 -g0)

  # retro_fuzz_target(<name> [SOURCES <retro sources under test>] [LIBS <libs>] [FLAGS <extra flags>])
  function(retro_fuzz_target name)
    cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;FLAGS" ${ARGN})
    add_executable(${name} ${name}.cpp ${ARG_SOURCES})
    target_link_libraries(${name} PRIVATE fuzz_instrumented ${ARG_LIBS})
    target_compile_options(${name} PRIVATE ${ARG_FLAGS})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  endfunction()

  retro_fuzz_target(fuzz_canopen_codec)
  retro_fuzz_target(fuzz_canopen_master
    SOURCES "${RETRO_ROOT}/hal/src/canopen_master.cpp" "${RETRO_ROOT}/sim_hal/drives/src/sim_drive.cpp")
  # Writes the recorded seeds of fuzz_canopen_master (see the end of fuzz_canopen_master.cpp); on demand only.
  add_executable(fuzz_canopen_master_seed_writer EXCLUDE_FROM_ALL fuzz_canopen_master.cpp
    "${RETRO_ROOT}/hal/src/canopen_master.cpp" "${RETRO_ROOT}/sim_hal/drives/src/sim_drive.cpp")
  target_link_libraries(fuzz_canopen_master_seed_writer PRIVATE fuzz_base)
  target_compile_definitions(fuzz_canopen_master_seed_writer PRIVATE RETRO_FUZZ_SEED_WRITER=1)
  target_compile_options(fuzz_canopen_master_seed_writer PRIVATE -O1)
  retro_fuzz_target(fuzz_ball_packet SOURCES "${RETRO_ROOT}/hal/src/udp_ball_sensor.cpp")
  retro_fuzz_target(fuzz_candump_line SOURCES "${RETRO_ROOT}/host_tools/src/common/candump_log.cpp")
  # The scenario parser, instrumented once for both YAML targets.
  add_library(fuzz_scenario_parser OBJECT "${RETRO_ROOT}/sim_hal/src/scenario.cpp")
  target_link_libraries(fuzz_scenario_parser PRIVATE fuzz_instrumented)
  retro_fuzz_target(fuzz_scenario SOURCES $<TARGET_OBJECTS:fuzz_scenario_parser> LIBS fuzz_sim_deps yaml-cpp)
  if(RETRO_FUZZ_CATCH_CONFIG)
    # The parser under test is catch_config.cpp, instrumented like every other target's code.
    retro_fuzz_target(fuzz_catch_config
      SOURCES "${RETRO_ROOT}/host_tools/src/common/catch_config.cpp" $<TARGET_OBJECTS:fuzz_scenario_parser>
      LIBS fuzz_sim_deps yaml-cpp)
  endif()
  return()
endif()

# ---- inside the main tree: corpus replay with the tree's own compiler ----------------------------------
# retro_fuzz_replay(<target> [SOURCES <extra sources>] [LIBS <libs>])
function(retro_fuzz_replay name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name}_replay ${name}.cpp replay_main.cpp ${ARG_SOURCES})
  target_include_directories(${name}_replay PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(${name}_replay PRIVATE retro::firmware_core retro::hal ${ARG_LIBS})
  retro_target_warnings(${name}_replay)
  add_test(NAME ${name}_corpus COMMAND ${name}_replay "${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}")
  set_tests_properties(${name}_corpus PROPERTIES LABELS fuzz TIMEOUT 300)
endfunction()

retro_fuzz_replay(fuzz_canopen_codec)
retro_fuzz_replay(fuzz_ball_packet LIBS retro::hal_linux)
# The candump log-line parser alone (not the whole tool library, which the sanitizer tree does not build).
retro_fuzz_replay(fuzz_candump_line SOURCES "${PROJECT_SOURCE_DIR}/host_tools/src/common/candump_log.cpp")
target_include_directories(fuzz_candump_line_replay PRIVATE "${PROJECT_SOURCE_DIR}/host_tools/include")
if(TARGET sim_drives)
  retro_fuzz_replay(fuzz_canopen_master LIBS retro::sim_drives)
endif()
if(TARGET sim_hal)
  retro_fuzz_replay(fuzz_scenario LIBS retro::sim_hal)
endif()
if(TARGET retro_tools_common AND TARGET sim_hal)
  # parse_catch_config is in the retro tool's shared library (host_tools/src/common/catch_config.cpp).
  retro_fuzz_replay(fuzz_catch_config LIBS retro_tools_common)
endif()

