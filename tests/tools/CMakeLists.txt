# End-to-end tests of the host tools `retro sim` (the README's main job), `retro sweep`, `retro plot`,
# `retro replay` and `retro tune`: one executable (few translation units). They run the `retro` binary on small cases (needs sim_hal and
# gnuplot for the plots). Label long: the CVODE runs are slow under the sanitizers (they run in Release).
find_package(nlohmann_json 3.10 QUIET)
if(TARGET retro AND TARGET sim_hal AND TARGET nlohmann_json::nlohmann_json)
  retro_add_test(test_tools_commands
                 SOURCES test_sim_command.cpp test_sweep_command.cpp test_plot_command.cpp test_replay_command.cpp
                         test_tune_command.cpp
                 LIBS nlohmann_json::nlohmann_json LABELS tools long)
endif()
if(TARGET test_tools_commands)  # not in a Sanitize tree (label long)
  target_compile_definitions(test_tools_commands PRIVATE RETRO_BIN="$<TARGET_FILE:retro>"
                             RETRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_tools_commands retro)
endif()
# The shared helpers (atomic writes, the progress line, failed runs as rows): fast, label tools.
if(TARGET retro_tools_common)
  retro_add_test(test_tools_common SOURCES test_tools_common.cpp LIBS retro_tools_common LABELS tools)
endif()
# The generated reference pages match the code: docs/reference-cli.md (every command and option) and
# docs/reference-config.md (every config key with unit, range and default).
if(TARGET retro)
  foreach(page cli config)
    add_test(NAME tools.reference_${page}_page_is_generated
             COMMAND ${CMAKE_COMMAND} -DRETRO=$<TARGET_FILE:retro> -DPAGE=${page}
                     -DDOC=${PROJECT_SOURCE_DIR}/docs/reference-${page}.md
                     -DOUT=${CMAKE_CURRENT_BINARY_DIR}/reference-${page}.md
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/check_reference_page.cmake)
    set_tests_properties(tools.reference_${page}_page_is_generated PROPERTIES LABELS tools)
  endforeach()
endif()
