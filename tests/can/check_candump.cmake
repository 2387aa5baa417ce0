# Runs `retro candump` on a log and checks the exit status and the decoded lines.
#   cmake -DRETRO=<exe> -DLOG=<file> -DEXPECT_RC=<n> -DEXPECT=<regex;regex...> -P check_candump.cmake
execute_process(COMMAND "${RETRO}" candump "${LOG}" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("${out}${err}")
if(NOT rc EQUAL EXPECT_RC)
  message(FATAL_ERROR "exit status ${rc}, expected ${EXPECT_RC}")
endif()
foreach(re IN LISTS EXPECT)
  if(NOT "${out}${err}" MATCHES "${re}")
    message(FATAL_ERROR "missing: ${re}")
  endif()
endforeach()
