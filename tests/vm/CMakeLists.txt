# The SocketCAN tests on a real kernel CAN stack: boot Debian's kernel (downloaded once with apt-get
# download, cached in ~/.cache/retro/vm, never installed) under QEMU TCG with vcan0 and run
# test_can_socket inside, and the full catch over vcan0 (test_catch_over_can: CatchOverSocketCan, CSP and
# CST) when the tool code is built. Label vm: Release suite only. Exit 77 = skipped (no qemu/busybox).
if(TARGET test_can_socket)
  find_program(RETRO_QEMU_SYSTEM_X86 qemu-system-x86_64)
  find_program(RETRO_CPIO cpio)
  find_program(RETRO_CANSEND cansend)
  if(NOT RETRO_QEMU_SYSTEM_X86 OR NOT RETRO_CPIO OR NOT RETRO_CANSEND OR NOT EXISTS /bin/busybox)
    retro_missing_test_package("qemu-system-x86 busybox-static can-utils cpio" "vm_socketcan (SocketCAN in a QEMU VM)")
  endif()
  set(vm_tests $<TARGET_FILE:test_can_socket>)
  if(TARGET test_catch_over_can)
    # Only the vcan cases: the in-memory ones run natively, and TCG runs this code ~200x slower.
    list(APPEND vm_tests "$<TARGET_FILE:test_catch_over_can>=CatchOverSocketCan.*")
  endif()
  add_test(NAME vm_socketcan
           COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/run_vm.sh" "${CMAKE_CURRENT_BINARY_DIR}" ${vm_tests})
  # realtime_cpu: not beside `retro timing --rt` (a SCHED_FIFO thread), which starves the guest's timers.
  set_tests_properties(vm_socketcan PROPERTIES LABELS "vm;can" TIMEOUT 900 SKIP_RETURN_CODE 77 COST 100
                       RESOURCE_LOCK realtime_cpu)
endif()
