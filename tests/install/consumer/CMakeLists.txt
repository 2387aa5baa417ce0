# A project outside retro, as a user would write it: one program per exported library.
cmake_minimum_required(VERSION 3.25)
project(retro_consumer LANGUAGES CXX)
find_package(retro CONFIG REQUIRED)
# the core and the HAL contracts (header-only), as firmware would use them
add_executable(retro_consumer main.cpp)
target_link_libraries(retro_consumer PRIVATE retro::firmware_core retro::hal)
target_compile_options(retro_consumer PRIVATE -fno-exceptions -fno-rtti -Wall -Werror)
# the Linux backend
add_executable(retro_consumer_linux main_linux.cpp)
target_link_libraries(retro_consumer_linux PRIVATE retro::hal_linux)
target_compile_options(retro_consumer_linux PRIVATE -Wall -Werror)
# the simulation: plant (SUNDIALS, through the exported link interface) and simulated drives
add_executable(retro_consumer_sim main_sim.cpp)
target_link_libraries(retro_consumer_sim PRIVATE retro::sim_hal retro::sim_drives)
target_compile_options(retro_consumer_sim PRIVATE -Wall -Werror)
# the exported targets carry the determinism flags (docs/conventions.md)
get_target_property(opts retro::firmware_core INTERFACE_COMPILE_OPTIONS)
if(NOT "-ffp-contract=off" IN_LIST opts)
  message(FATAL_ERROR "retro::firmware_core does not carry -ffp-contract=off (INTERFACE_COMPILE_OPTIONS: ${opts})")
endif()
