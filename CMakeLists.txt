# retro: reactive trajectory optimisation for catching a thrown ball with a 7-DoF arm.
# Top-level build. Each area owns its own CMakeLists.txt; this file only wires them together.
cmake_minimum_required(VERSION 3.25)
project(retro VERSION 0.1.0 DESCRIPTION "Reactive trajectory optimisation (RETRO) for catching" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Release (default), Debug, RelWithDebInfo or Sanitize" FORCE)
endif()

option(RETRO_BUILD_TESTS "Build the unit, integration and property tests" ON)
option(RETRO_BUILD_BENCHMARKS "Build the Google Benchmark binaries under tests/bench" ON)
option(RETRO_BUILD_HOST_TOOLS "Build the retro command-line tool" ON)
option(RETRO_HEADER_CHECK "Compile every firmware_core header alone with -fno-exceptions -fno-rtti" ON)
# Why AVX2+FMA and not -march=native: faster for Eigen at sizes 7..20 (the benchmark: docs/peers.md),
# and it keeps one binary valid on every x86-64-v3 machine so that command streams stay bit-identical.
set(RETRO_ARCH_FLAGS "-mavx2;-mfma" CACHE STRING "Architecture flags for every target (empty for generic x86-64)")

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(RetroBuildTypes)
include(RetroWarnings)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_subdirectory(firmware_core)
add_subdirectory(hal)
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/sim_hal/CMakeLists.txt")
  add_subdirectory(sim_hal)
endif()
if(RETRO_BUILD_HOST_TOOLS)
  add_subdirectory(host_tools)
  option(RETRO_BUILD_PYTHON "Build the Python module retro (needs pybind11-dev, python3-dev)" ON)
  if(RETRO_BUILD_PYTHON)
    add_subdirectory(python)
  endif()
endif()
if(RETRO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(RetroInstall)
