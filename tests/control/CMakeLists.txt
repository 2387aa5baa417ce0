# Controller tests: command limits, plan interpolation and tracking laws, the state machine.
# (The end-to-end test of `retro sim` on the plant lives with the other tool tests in tests/tools.)
retro_add_test(test_control_limits SOURCES test_command_limits.cpp LABELS control)
retro_add_test(test_control_joint_request SOURCES test_joint_request.cpp LABELS control)
retro_add_test(test_control_controller SOURCES test_controller.cpp LABELS control)
retro_add_test(test_control_event_log SOURCES test_event_log.cpp LABELS control)
retro_add_test(test_control_catch_problem SOURCES test_catch_problem.cpp LABELS control)
retro_add_test(test_control_catch_planner_adjust SOURCES test_catch_planner_adjust.cpp LABELS control)
