# Install + find_package: install this build into a scratch prefix, then configure, build and run a tiny
# outside project that links retro::firmware_core and retro::hal through find_package(retro).
add_test(NAME install.find_package_consumer
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work
    -DGENERATOR=${CMAKE_GENERATOR}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(install.find_package_consumer PROPERTIES LABELS "install" TIMEOUT 600)
