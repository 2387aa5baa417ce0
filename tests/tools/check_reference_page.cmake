# Fails when a committed reference page differs from what `retro reference <page>` prints now, so that the
# page cannot drift from the parser. -DRETRO=<retro binary> -DPAGE=cli|config -DDOC=<committed page>
# -DOUT=<where the generated page goes when they differ>.
execute_process(COMMAND "${RETRO}" reference "${PAGE}" OUTPUT_VARIABLE generated RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "`retro reference ${PAGE}` exited with ${rc}")
endif()
file(READ "${DOC}" committed)
if(NOT generated STREQUAL committed)
  file(WRITE "${OUT}" "${generated}")
  message(FATAL_ERROR "${DOC} differs from `retro reference ${PAGE}` (the generated page is ${OUT}; "
                      "diff them to see what changed). Regenerate it with:\n"
                      "  ${RETRO} reference ${PAGE} > ${DOC}")
endif()
