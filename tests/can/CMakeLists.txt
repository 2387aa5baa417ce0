# CAN / CANopen / CiA 402 tests. The codec and master tests need no kernel (in-memory bus); the
# SocketCAN tests (test_can_socket) need vcan and run inside the QEMU VM (tests/vm), skipping elsewhere.
if(NOT TARGET sim_drives)
  # sim_hal/CMakeLists.txt normally adds the drives; build them here when it does not.
  add_subdirectory("${PROJECT_SOURCE_DIR}/sim_hal/drives" "${PROJECT_BINARY_DIR}/sim_hal_drives")
endif()
retro_add_test(test_can_codec SOURCES test_canopen_codec.cpp LIBS retro::hal LABELS can)
retro_add_test(test_can_master SOURCES test_canopen_master.cpp LIBS retro::sim_drives LABELS can)
retro_add_test(test_hal_linux SOURCES test_hal_linux.cpp LIBS retro::hal_linux LABELS can)
retro_add_test(test_can_socket SOURCES test_can_socket.cpp LIBS retro::sim_drives LABELS can)
