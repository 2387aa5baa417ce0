# A project outside retro, as a user would write it.
cmake_minimum_required(VERSION 3.25)
project(retro_consumer LANGUAGES CXX)
find_package(retro CONFIG REQUIRED)
add_executable(retro_consumer main.cpp)
target_link_libraries(retro_consumer PRIVATE retro::firmware_core retro::hal)
target_compile_options(retro_consumer PRIVATE -fno-exceptions -fno-rtti -Wall -Werror)
