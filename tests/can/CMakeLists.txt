# CAN / CANopen / CiA 402 tests. The codec tests need no kernel; the SocketCAN tests run where vcan
# exists (inside the QEMU VM, tests/vm) and skip elsewhere.
retro_add_test(test_can_codec SOURCES test_canopen_codec.cpp LIBS retro::hal LABELS can)
