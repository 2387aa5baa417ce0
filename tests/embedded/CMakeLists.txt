# The embedded test: firmware_core cross-compiled for a Cortex-M7 (cmake/toolchains/arm-none-eabi.cmake),
# run under qemu-system-arm (mps2-an500), its output compared with the same program built for the host.
# docs/embedded.md explains the pieces and the figures.
#
# retro_embedded_host: the host build of the image's program (image/program.hpp) plus the comparison
# and the stack report. Assertions stay on (as in the image) so EIGEN_NO_MALLOC is checked here too.
add_executable(retro_embedded_host host_main.cpp)
target_include_directories(retro_embedded_host PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/image")
target_link_libraries(retro_embedded_host PRIVATE retro::firmware_core)
target_compile_definitions(retro_embedded_host PRIVATE EIGEN_NO_MALLOC)
target_compile_options(retro_embedded_host PRIVATE -UNDEBUG)
retro_target_warnings(retro_embedded_host)

find_program(RETRO_QEMU_SYSTEM_ARM qemu-system-arm)
find_program(RETRO_ARM_NONE_EABI_GXX arm-none-eabi-g++)
if(NOT RETRO_QEMU_SYSTEM_ARM OR NOT RETRO_ARM_NONE_EABI_GXX)
  # The test itself still runs and fails with the same message: a missing cross tool never passes silently.
  retro_missing_test_package("qemu-system-arm gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib"
                             "embedded_qemu_matches_host (the Cortex-M7 image)")
endif()

# One test: cross-build both images (incremental after the first run), run each under QEMU, check the
# symbols, report size and stack, and compare with the host. Missing tools fail it with a message
# (host_tools/setup/packages-test.txt lists them), they never skip it silently.
add_test(NAME embedded_qemu_matches_host
  COMMAND ${CMAKE_COMMAND}
    -DRETRO_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/arm
    -DHOST_EXE=$<TARGET_FILE:retro_embedded_host>
    -DQEMU=${RETRO_QEMU_SYSTEM_ARM}
    -DCROSS_GXX=${RETRO_ARM_NONE_EABI_GXX}
    -DGENERATOR=${CMAKE_GENERATOR}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_embedded_test.cmake)
# COST: ctest -j starts the costliest tests first; this one is about 110 s (the cross build and two QEMU
# runs) of a 130 s suite, so it starts at once and the other tests share the second core beside it.
set_tests_properties(embedded_qemu_matches_host PROPERTIES LABELS "embedded" TIMEOUT 900 COST 1000)
