# sim_hal: the HAL contracts backed by a SUNDIALS CVODE arm-and-ball plant, simulated sensors, randomized
# throws, scenario files and a lockstep runner (docs/plant.md, docs/scenarios.md). Host-side code:
# exceptions are allowed inside, but every public entry point reports failures as statuses/messages.
find_package(SUNDIALS REQUIRED)
find_package(yaml-cpp REQUIRED)

add_library(sim_hal STATIC
  src/arm_dynamics.cpp
  src/plant.cpp
  src/sim_random.cpp
  src/sim_arm.cpp
  src/sim_ball_sensor.cpp
  src/lockstep_clock.cpp
  src/lockstep_runner.cpp
  src/ball_throw.cpp
  src/scenario.cpp
  src/fault_injection.cpp)
add_library(retro::sim_hal ALIAS sim_hal)
target_include_directories(sim_hal PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(sim_hal
  PUBLIC retro::firmware_core retro::hal
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunlinsoldense SUNDIALS::sunmatrixdense
          yaml-cpp)
target_compile_features(sim_hal PUBLIC cxx_std_20)
retro_target_warnings(sim_hal)
# The plant's own calls of the arm model (ABA and its derivatives for CVODE) are compiled without GCC's
# basic-block (SLP) vectorizer: one SLP vectorization of a Vector3 construction inside
# model::aba<double> in this translation unit makes the Release (-O2) command stream differ from the
# sanitizer build's (-O1, where SLP does not run); with it off here both builds give the same bits, so one
# pinned hash serves both (docs/conventions.md). The controller's own code keeps SLP: it does not change
# a bit of the reference run.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/arm_dynamics.cpp PROPERTIES COMPILE_OPTIONS "-fno-tree-slp-vectorize")
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/drives/CMakeLists.txt)
  add_subdirectory(drives)
endif()
