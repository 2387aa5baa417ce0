# sim_hal tests: the CVODE plant against closed forms and independent integrations (test_plant_physics),
# sensors, HAL contract, lockstep runner, determinism, throws and scenario files (test_sim_runner).
retro_add_test(sim_plant_test SOURCES test_plant_physics.cpp LIBS retro::sim_hal LABELS sim)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_sim_runner.cpp)
  retro_add_test(sim_runner_test SOURCES test_sim_runner.cpp LIBS retro::sim_hal LABELS sim)
endif()
# The fault campaign on the plant (docs/faults.md): one injected fault per case, the reaction asserted.
retro_add_test(sim_fault_test SOURCES test_fault_injection.cpp LIBS retro::sim_hal LABELS sim faults)
target_compile_definitions(sim_fault_test PRIVATE
  $<$<CONFIG:Release>:RETRO_PINNED_BUILD_RELEASE> $<$<CONFIG:Sanitize>:RETRO_PINNED_BUILD_SANITIZE>)
