# hal_linux: the Linux deployment backend (SocketCAN, CANopen CiA 402 master, real-time loop, clock,
# UDP ball input). Host-side C++; no allocation after open/start on the cyclic paths.
add_library(hal_linux STATIC
  socketcan.cpp
  canopen_master.cpp
  realtime_loop.cpp
  udp_ball_sensor.cpp)
add_library(retro::hal_linux ALIAS hal_linux)
target_link_libraries(hal_linux PUBLIC retro::hal)
target_compile_features(hal_linux PUBLIC cxx_std_20)
retro_target_warnings(hal_linux)
