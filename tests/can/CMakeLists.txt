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
# `retro candump` on logs written in can-utils' `candump -L` format, byte strings from CiA 301/402.
if(TARGET retro)
  set(candump_expect
    "NMT reset_communication node=all"
    "HEARTBEAT node=3 state=boot_up"
    "SDO-rx node=3 upload-initiate 0x1008:00 \\(device_name\\)"
    "SDO-tx node=3 upload-initiate 0x1008:00 \\(device_name\\) segmented size=18"
    "SDO-tx node=3 upload-segment toggle=0 last=0 data=726574726F2073 \"retro s\""
    "SDO-rx node=3 download-initiate 0x1017:00 \\(heartbeat_producer_ms\\) expedited 2 bytes = 0x000A \\(10\\)"
    "SDO-tx node=3 abort 0x2000:00 code=0x06020000 \\(object does not exist\\)"
    "RPDO1 node=3 controlword=0x000F \\(enable_operation\\) mode=8 target_position=-2"
    "SYNC"
    "TPDO1 node=3 statusword=0x0637 \\(operation_enabled\\) mode_display=8 position_actual=10"
    "TPDO2 node=3 velocity_actual=1000 torque_actual=-12"
    "TPDO1 node=3 LENGTH MISMATCH len=2 expected=7"
    "EMCY node=3 code=0x2310 register=0x03 vendor=0102030405"
    "HEARTBEAT node=3 state=operational"
    "ERROR class=0x040 bus_off"
    "UNKNOWN id=0x7E5 len=2 data=0102"
    "RPDO3 node=86 data=000102030405060708090A0B \\(no mapping configured\\) \\[FD BRS\\]")
  add_test(NAME candump_decodes_canopen_log
           COMMAND ${CMAKE_COMMAND} -DRETRO=$<TARGET_FILE:retro> -DLOG=${CMAKE_CURRENT_SOURCE_DIR}/data/canopen_sample.log
                   -DEXPECT_RC=0 "-DEXPECT=${candump_expect}" -P ${CMAKE_CURRENT_SOURCE_DIR}/check_candump.cmake)
  add_test(NAME candump_reports_bad_lines
           COMMAND ${CMAKE_COMMAND} -DRETRO=$<TARGET_FILE:retro> -DLOG=${CMAKE_CURRENT_SOURCE_DIR}/data/bad.log
                   -DEXPECT_RC=1 "-DEXPECT=bad.log:2: expected;bad.log:3: identifier '9999';bad.log:4: odd number;3 bad lines"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_candump.cmake)
  set_tests_properties(candump_decodes_canopen_log candump_reports_bad_lines PROPERTIES LABELS "can;tools")
endif()
# The full simulated catch over CAN: the catching controller of `retro sim` through the master,
# the in-memory bus and seven simulated drives on the plant, against the direct run (CSP and CST). It
# links the tool's catch code (retro_tools_common); label long: CVODE runs, Release only.
if(TARGET retro_tools_common AND TARGET sim_drives)
  retro_add_test(test_catch_over_can SOURCES test_catch_over_can.cpp LIBS retro_tools_common retro::sim_drives
                 LABELS can long)
endif()
