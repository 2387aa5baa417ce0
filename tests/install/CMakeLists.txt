# Install + find_package + pkg-config: install this build into a scratch prefix, then configure, build and
# run a tiny outside project that links every exported target (retro::firmware_core, retro::hal,
# retro::hal_linux, retro::sim_hal, retro::sim_drives) through find_package(retro), and build two of its
# programs again from `pkg-config --cflags --libs` alone.
add_test(NAME install.find_package_consumer
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work
    -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX=${CMAKE_CXX_COMPILER}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(install.find_package_consumer PROPERTIES LABELS "install" TIMEOUT 600)
