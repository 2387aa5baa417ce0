# Simulated CiA 402 drives (CANopen slaves over any CanTransport: SocketCAN/vcan or the in-memory bus).
# The joints behind them: independent joints (always), or the CVODE arm plant (retro::sim::PlantJoints,
# built when sim_hal is part of the build), and the hardware-in-the-loop arm for the lockstep runner
# (retro::sim::CanLockstepArm: master + in-memory bus or SocketCAN link + drives on the runner's plant).
add_library(sim_drives STATIC src/sim_drive.cpp src/socketcan_lockstep_link.cpp)
add_library(retro::sim_drives ALIAS sim_drives)
target_include_directories(sim_drives PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(sim_drives PUBLIC retro::hal_linux)
target_compile_features(sim_drives PUBLIC cxx_std_20)
retro_target_warnings(sim_drives)
if(TARGET sim_hal)
  target_sources(sim_drives PRIVATE src/plant_joints.cpp src/can_lockstep_arm.cpp)
  target_link_libraries(sim_drives PUBLIC retro::sim_hal)
  target_compile_definitions(sim_drives PUBLIC RETRO_SIM_DRIVES_HAVE_PLANT=1)
endif()
