# ctest driver for embedded_qemu_matches_host (see tests/embedded/CMakeLists.txt and docs/embedded.md).
# Inputs: RETRO_SOURCE_DIR WORK_DIR HOST_EXE QEMU CROSS_GXX GENERATOR.
cmake_minimum_required(VERSION 3.25)

# Tolerances (docs/embedded.md, "Why not bit-exact"): scaled difference |image - host| / max(1, |host|).
set(DOUBLE_TOLERANCE 1e-12)
# The float image runs the program in single precision; it is compared with the host's DOUBLE answer,
# so this bounds the single-precision error of the whole chain (float epsilon is 1.2e-7).
set(FLOAT_TOLERANCE 1e-4)
# The closed-loop sections: the Panda DDP (reference problem 1), the DDP-to-RETRO adapter on its plan,
# and the catching controller.
set(ISSUE11_KEYS "ddp_panda.,panda_adjust.,controller.")
# The catching controller, double image: the plan starts after 9 planning ticks of a time-sliced DDP
# (18 iterations, not converged), whose line-search and regularisation chain amplifies the last-bit
# differences of newlib's and glibc's sin/cos (1e-16 in the TCP Jacobian) into the plan and the commands,
# to about 1e-9 (the catch problem's terminal derivative is closed-form; a difference quotient would
# amplify them further). So controller.* values are
# checked to 1e-8 (its states, statuses and counts exactly); every other key, the Panda DDP and the
# adapter included, to DOUBLE_TOLERANCE. docs/embedded.md, "Why not bit-exact".
set(DOUBLE_CONTROLLER_TOLERANCE 1e-8)
# The float image's issue-11 sections are not compared value by value: in single precision the Panda DDP
# takes another path (52 iterations on the image, 54 on the host float run, 69 in double; the adapter
# reports ddp_regularised in float, ok in double), and the unconverged time-sliced catch plan amplifies
# float rounding (plan values differed by O(1) between the image and the host's float run, measured with
# the former finite-difference derivative; not re-measured). What must agree exactly with the host's float run
# is the behaviour: these status, state and count keys.
set(FLOAT_ISSUE11_EXACT_KEYS "ddp_panda.gravity_status,ddp_panda.valid,ddp_panda.status,panda_adjust.adapter_status,panda_adjust.coupling_status,panda_adjust.prepare_status,panda_adjust.sensitivity_status,controller.configure,controller.state,controller.final_state,controller.fault,controller.stats_,controller.has_intercept,controller.solver_status,controller.adjust_status,controller.plan_valid")
set(QEMU_TIMEOUT_S 60)
set(STACK_BYTES 65536)  # __stack_size in image/mps2_an500.ld

foreach(tool QEMU CROSS_GXX)
  if(NOT ${tool} OR NOT EXISTS "${${tool}}")
    message(FATAL_ERROR "embedded test: ${tool} not found; install qemu-system-arm gcc-arm-none-eabi "
                        "libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib (host_tools/setup/packages-test.txt)")
  endif()
endforeach()
get_filename_component(cross_bin "${CROSS_GXX}" DIRECTORY)
set(NM "${cross_bin}/arm-none-eabi-nm")
set(SIZE "${cross_bin}/arm-none-eabi-size")

function(run_checked what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "embedded test: ${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

# 1. Cross build (configure once; later runs are incremental).
if(NOT EXISTS "${WORK_DIR}/CMakeCache.txt")
  run_checked("configuring the cross build" ${CMAKE_COMMAND} -S "${RETRO_SOURCE_DIR}/tests/embedded/image"
    -B "${WORK_DIR}" -G "${GENERATOR}" -DCMAKE_BUILD_TYPE=Release
    "-DCMAKE_TOOLCHAIN_FILE=${RETRO_SOURCE_DIR}/cmake/toolchains/arm-none-eabi.cmake")
endif()
run_checked("cross-building the image" ${CMAKE_COMMAND} --build "${WORK_DIR}")

set(failures "")
foreach(variant double float)
  set(elf "${WORK_DIR}/retro_image_${variant}.elf")

  # 2. No heap, no exceptions: forbidden symbols in the linked image.
  run_checked("nm ${elf}" "${NM}" "${elf}")
  set(forbidden "")
  string(REPLACE "\n" ";" symbols "${run_output}")
  foreach(line IN LISTS symbols)
    if(line MATCHES " ([A-Za-z]) ([^ ]+)$")
      set(name "${CMAKE_MATCH_2}")
      if(name MATCHES "^(_?malloc|_?free|_?calloc|_?realloc|_malloc_r|_free_r|_calloc_r|_realloc_r|_sbrk|_sbrk_r|memalign|aligned_alloc|posix_memalign)$"
         OR name MATCHES "^_Zn[wa]"           # operator new, operator new[]
         OR name MATCHES "^_Zd[la]"           # operator delete, operator delete[]
         OR name MATCHES "^__cxa_(throw|allocate_exception|begin_catch|end_catch|rethrow|guard_acquire|atexit)"
         OR name MATCHES "^__gxx_personality"
         OR name MATCHES "^_Unwind_"
         OR name MATCHES "^__aeabi_unwind_cpp_pr"
         OR name MATCHES "^_ZTI|^_ZTS|^__dynamic_cast")   # RTTI
        list(APPEND forbidden "${name}")
      endif()
    endif()
  endforeach()
  if(forbidden)
    list(APPEND failures "${variant}: forbidden symbols in the image: ${forbidden}")
  else()
    message(STATUS "${variant}: symbol check passed (no malloc/free/new/delete/exception/unwind/RTTI symbols)")
  endif()
  if(variant STREQUAL "float")
    # Information: double-precision arithmetic left in a float build becomes software floating point
    # on a single-precision FPU (__aeabi_d* helpers).
    set(soft_double "")
    foreach(line IN LISTS symbols)
      if(line MATCHES " [Tt] (__aeabi_d[a-z0-9]+|__aeabi_[fil]2d|__aeabi_d2[filu]+[a-z]*)$")
        list(APPEND soft_double "${CMAKE_MATCH_1}")
      endif()
    endforeach()
    if(soft_double)
      message(STATUS "float: double-precision software helpers linked (some double arithmetic remains): ${soft_double}")
    else()
      message(STATUS "float: no double-precision software floating point linked")
    endif()
  endif()

  # 3. Flash and RAM.
  run_checked("size ${elf}" "${SIZE}" -A "${elf}")
  message(STATUS "${variant}: arm-none-eabi-size -A:\n${run_output}")
  run_checked("size ${elf}" "${SIZE}" -B "${elf}")
  message(STATUS "${variant}: arm-none-eabi-size -B (flash = text + data, RAM = data + bss incl. 64 KiB stack):\n${run_output}")

  # 4. Worst static stack depth from the call graph GCC wrote (-fcallgraph-info=su).
  file(GLOB ci_files "${WORK_DIR}/CMakeFiles/retro_image_${variant}.dir/*.ci")
  run_checked("stack report" "${HOST_EXE}" stack "retro_image_${variant}" ${ci_files})
  message(STATUS "${run_output}")
  # The worst static path must fit the stack the linker script reserves (mps2_an500.ld, __stack_size).
  string(REGEX MATCH "worst static stack depth from reset \\(retro_start\\) = ([0-9]+) bytes" depth_line "${run_output}")
  if(NOT depth_line OR CMAKE_MATCH_1 GREATER STACK_BYTES)
    list(APPEND failures "${variant}: worst static stack depth '${CMAKE_MATCH_1}' exceeds the ${STACK_BYTES} B stack")
  endif()

  # 5. Run under QEMU (Cortex-M7). The semihosting console goes to a file chardev: without one, QEMU
  #    sends it to stdout or stderr depending on what they are connected to.
  set(out_file "${WORK_DIR}/retro_image_${variant}.out")
  file(REMOVE "${out_file}")
  execute_process(
    COMMAND "${QEMU}" -machine mps2-an500 -cpu cortex-m7 -nographic -monitor none -serial null
            -chardev "file,id=semihost,path=${out_file}"
            -semihosting-config enable=on,target=native,chardev=semihost -kernel "${elf}"
    TIMEOUT ${QEMU_TIMEOUT_S} RESULT_VARIABLE qemu_rc OUTPUT_VARIABLE qemu_out ERROR_VARIABLE qemu_err)
  set(image_output "")
  if(EXISTS "${out_file}")
    file(READ "${out_file}" image_output)
  endif()
  if(NOT qemu_rc EQUAL 0)
    list(APPEND failures "${variant}: qemu-system-arm exited with '${qemu_rc}' (timeout ${QEMU_TIMEOUT_S} s):\n${image_output}\n${qemu_out}\n${qemu_err}")
    continue()
  endif()
  string(REGEX MATCH "# stack_high_water_bytes [0-9]+" high_water "${image_output}")
  message(STATUS "${variant}: image ran under QEMU; measured ${high_water} (painted stack, 64 KiB reserved)")

  # 6. Compare with the host: each check is "<host exe> <reference scalar> <tolerance> [filter]".
  if(variant STREQUAL "double")
    set(checks
      "${HOST_EXE}|double|${DOUBLE_TOLERANCE}|skip=controller."
      "${HOST_EXE}|double|${DOUBLE_CONTROLLER_TOLERANCE}|only=controller.")
  else()
    set(checks
      "${HOST_EXE}|double|${FLOAT_TOLERANCE}|skip=${ISSUE11_KEYS}"
      "${HOST_EXE}|float|0|only=${FLOAT_ISSUE11_EXACT_KEYS}")
  endif()
  foreach(check IN LISTS checks)
    string(REPLACE "|" ";" fields "${check}")
    list(GET fields 0 exe)
    list(GET fields 1 reference)
    list(GET fields 2 tolerance)
    list(GET fields 3 filter)
    get_filename_component(exe_name "${exe}" NAME)
    execute_process(COMMAND "${exe}" compare "${out_file}" ${variant} ${reference} ${tolerance} ${filter}
                    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    message(STATUS "${exe_name}: ${out}${err}")
    if(NOT rc EQUAL 0)
      list(APPEND failures "${variant}: the image's output differs from ${exe_name} (${reference}, ${filter}) (above)")
    endif()
  endforeach()
  if(variant STREQUAL "float")
    # Information: float on the target against the host's float run (the sections compared by value),
    # and the issue-11 sections' values against the host's double run (no bound: see above).
    execute_process(COMMAND "${HOST_EXE}" compare "${out_file}" float float ${FLOAT_TOLERANCE} skip=${ISSUE11_KEYS}
                    OUTPUT_VARIABLE out ERROR_VARIABLE err)
    message(STATUS "(information) ${out}")
    execute_process(COMMAND "${HOST_EXE}" compare "${out_file}" float double inf only=${ISSUE11_KEYS}
                    OUTPUT_VARIABLE out ERROR_VARIABLE err)
    message(STATUS "(information, issue-11 sections against the host's double run) ${out}")
  else()
    # Information: every key, one figure.
    execute_process(COMMAND "${HOST_EXE}" compare "${out_file}" double double ${DOUBLE_CONTROLLER_TOLERANCE}
                    OUTPUT_VARIABLE out ERROR_VARIABLE err)
    message(STATUS "(information, all keys) ${out}")
  endif()
endforeach()

if(failures)
  string(REPLACE ";" "\n" failures "${failures}")
  message(FATAL_ERROR "embedded test FAILED:\n${failures}")
endif()
message(STATUS "embedded test passed")
