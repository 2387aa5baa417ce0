# hal: the hardware abstraction contracts (header-only, portable: standard library + Eigen) and,
# in hal/src, the Linux deployment backend (real-time loop, SocketCAN, CANopen CiA 402, UDP ball input).
add_library(hal INTERFACE)
add_library(retro::hal ALIAS hal)
target_include_directories(hal INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(hal INTERFACE Eigen3::Eigen)
target_compile_features(hal INTERFACE cxx_std_20)

# The Linux deployment backend lives in hal/src/CMakeLists.txt (target retro::hal_linux).
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/src/CMakeLists.txt")
  add_subdirectory(src)
endif()
