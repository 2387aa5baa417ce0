# Controller tests: command limits, plan interpolation and tracking laws, the state machine.
retro_add_test(test_control_limits SOURCES test_command_limits.cpp LABELS control)
retro_add_test(test_control_controller SOURCES test_controller.cpp LABELS control)
# End-to-end: the `retro sim` command on the plant (needs the tool and sim_hal). Label long: the full
# CVODE runs are too slow under the sanitizers (it still runs in Release).
find_package(nlohmann_json 3.10 QUIET)
if(TARGET retro AND TARGET sim_hal AND TARGET nlohmann_json::nlohmann_json)
  retro_add_test(test_control_sim_command SOURCES test_sim_command.cpp LIBS nlohmann_json::nlohmann_json
                 LABELS control long)
  target_compile_definitions(test_control_sim_command PRIVATE RETRO_BIN="$<TARGET_FILE:retro>"
                             RETRO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_control_sim_command retro)
endif()
