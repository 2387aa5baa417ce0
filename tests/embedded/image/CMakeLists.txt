# The bare-metal test image: a standalone project, cross-compiled with cmake/toolchains/arm-none-eabi.cmake.
# Built by the ctest test `embedded_qemu_matches_host` (tests/embedded/run_embedded_test.cmake), or by hand:
#   cmake -S tests/embedded/image -B build-arm -G Ninja -DCMAKE_TOOLCHAIN_FILE=$PWD/cmake/toolchains/arm-none-eabi.cmake
#   cmake --build build-arm
#   qemu-system-arm -M mps2-an500 -nographic -monitor none -semihosting-config enable=on,target=native \
#                   -kernel build-arm/retro_image_double.elf
# Two images, one translation unit of firmware code each: retro_image_double (fpv5-d16, double precision)
# and retro_image_float (fpv5-sp-d16, single-precision FPU, the program instantiated with float).
cmake_minimum_required(VERSION 3.25)
project(retro_embedded_image LANGUAGES CXX)

if(NOT CMAKE_CROSSCOMPILING)
  message(FATAL_ERROR "Configure this project with -DCMAKE_TOOLCHAIN_FILE=<retro>/cmake/toolchains/arm-none-eabi.cmake")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# Assertions stay ON in the image (no -DNDEBUG): Eigen's checks, and EIGEN_NO_MALLOC with them, are live;
# a failure prints over semihosting and makes QEMU exit with status 1 (startup.cpp, __assert_func).
set(CMAKE_CXX_FLAGS_RELEASE "-O2" CACHE STRING "" FORCE)

get_filename_component(RETRO_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../.." ABSOLUTE)
set(RETRO_IMAGE_LINKER_SCRIPT "${CMAKE_CURRENT_SOURCE_DIR}/mps2_an500.ld")

function(retro_add_image name scalar fpu)
  add_executable(${name} image_main.cpp startup.cpp)
  set_target_properties(${name} PROPERTIES SUFFIX ".elf")
  target_include_directories(${name} SYSTEM PRIVATE "${RETRO_EIGEN_INCLUDE_DIR}")
  target_include_directories(${name} PRIVATE "${RETRO_SOURCE_DIR}/firmware_core/include" "${CMAKE_CURRENT_SOURCE_DIR}")
  target_compile_definitions(${name} PRIVATE RETRO_IMAGE_SCALAR=${scalar} RETRO_IMAGE_SCALAR_NAME="${scalar}")
  target_compile_options(${name} PRIVATE -mfpu=${fpu}
    -Wall -Wextra -Wpedantic -Werror -Wshadow -Wdouble-promotion
    -fcallgraph-info=su)
  target_link_options(${name} PRIVATE -mfpu=${fpu} -T${RETRO_IMAGE_LINKER_SCRIPT}
    -Wl,-Map=$<TARGET_FILE_DIR:${name}>/${name}.map -Wl,--print-memory-usage)
  set_property(TARGET ${name} APPEND PROPERTY LINK_DEPENDS "${RETRO_IMAGE_LINKER_SCRIPT}")
endfunction()

retro_add_image(retro_image_double double fpv5-d16)
retro_add_image(retro_image_float float fpv5-sp-d16)
