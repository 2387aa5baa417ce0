# Controller tests: command limits, plan interpolation and tracking laws, the state machine.
retro_add_test(test_control_limits SOURCES test_command_limits.cpp LABELS control)
