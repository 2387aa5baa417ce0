# Cross toolchain for a Cortex-M7 microcontroller (Debian 12: gcc-arm-none-eabi 12.2, newlib,
# libstdc++-arm-none-eabi-newlib). Used by the bare-metal test image (tests/embedded/image) and by any
# firmware that embeds firmware_core.
#
#   cmake -S tests/embedded/image -B build-arm -G Ninja \
#         -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/arm-none-eabi.cmake [-DRETRO_ARM_FPU=fpv5-sp-d16]
#
# Why these flags:
#   -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard  double-precision FPU in hardware (STM32H7 class);
#                       RETRO_ARM_FPU=fpv5-sp-d16 selects the single-precision FPU (the float build).
#   -fno-exceptions -fno-rtti   firmware_core never throws and never asks for a type at run time.
#   -fno-threadsafe-statics     no __cxa_guard_* (there are no threads and no local statics to guard).
#   -fno-use-cxa-atexit         no atexit list, which newlib may grow with malloc.
#   -fstack-usage               one .su file per object: the static stack frame of every function;
#   -fcallgraph-info=su         plus the call graph (.ci), from which the worst static stack depth follows.
#   -ffp-contract=off           as on the host (docs/conventions.md): no silent FMA contraction.
#   EIGEN_NO_MALLOC             any Eigen heap allocation becomes an assertion failure (firmware_core uses
#                               fixed-size objects only, so Eigen never needs the heap).
#   EIGEN_DONT_VECTORIZE        Cortex-M has no NEON; say so explicitly so Eigen takes the scalar paths.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_AR arm-none-eabi-ar CACHE FILEPATH "")
set(CMAKE_RANLIB arm-none-eabi-ranlib CACHE FILEPATH "")
set(CMAKE_NM arm-none-eabi-nm CACHE FILEPATH "")
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "arm-none-eabi-size, for the flash/RAM report")
# A bare-metal compiler cannot link an executable without a linker script: test-compile a library.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(RETRO_ARM_FPU "fpv5-d16" CACHE STRING "Cortex-M7 FPU: fpv5-d16 (double precision) or fpv5-sp-d16 (single)")
set_property(CACHE RETRO_ARM_FPU PROPERTY STRINGS fpv5-d16 fpv5-sp-d16)
set(RETRO_ARM_CPU_FLAGS "-mcpu=cortex-m7 -mthumb -mfpu=${RETRO_ARM_FPU} -mfloat-abi=hard")

set(CMAKE_C_FLAGS_INIT "${RETRO_ARM_CPU_FLAGS} -ffunction-sections -fdata-sections -ffp-contract=off")
set(CMAKE_CXX_FLAGS_INIT
    "${RETRO_ARM_CPU_FLAGS} -ffunction-sections -fdata-sections -ffp-contract=off \
-fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit -fstack-usage \
-DEIGEN_NO_MALLOC -DEIGEN_DONT_VECTORIZE")
set(CMAKE_ASM_FLAGS_INIT "${RETRO_ARM_CPU_FLAGS}")
# nano.specs: newlib-nano (small libc). Deliberately NOT nosys.specs: without its _sbrk stub, anything
# that reaches malloc fails to link instead of silently getting a heap.
set(CMAKE_EXE_LINKER_FLAGS_INIT "${RETRO_ARM_CPU_FLAGS} --specs=nano.specs -nostartfiles -Wl,--gc-sections")

# Eigen is header-only and architecture-independent: use the host's Debian package.
set(RETRO_EIGEN_INCLUDE_DIR "/usr/include/eigen3" CACHE PATH "Eigen 3.4 headers")

set(CMAKE_FIND_ROOT_PATH /usr/lib/arm-none-eabi)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
