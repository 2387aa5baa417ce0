# cmake --install: headers, libraries, retroConfig.cmake and pkg-config files, so that an outside project can
#   find_package(retro CONFIG REQUIRED)  and link  retro::firmware_core, retro::hal, retro::hal_linux,
#   retro::sim_hal and retro::sim_drives  (or use `pkg-config --cflags --libs retro retro-sim`).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# What the pinned determinism needs in a consumer's build (docs/conventions.md): no FMA contraction and
# the same architecture flags as the installed libraries. The flags are an ABI matter too: with -mavx2
# Eigen aligns fixed-size objects to 32 bytes, so a consumer compiled without them would lay out the
# libraries' Eigen members differently. The exported targets carry them (install interface only: the
# build tree's own targets get them from retro_warnings), and retro.pc lists them in Cflags.
set(RETRO_CONSUMER_COMPILE_OPTIONS -ffp-contract=off ${RETRO_ARCH_FLAGS})
target_compile_options(firmware_core INTERFACE "$<INSTALL_INTERFACE:${RETRO_CONSUMER_COMPILE_OPTIONS}>")
target_compile_options(hal INTERFACE "$<INSTALL_INTERFACE:${RETRO_CONSUMER_COMPILE_OPTIONS}>")

install(DIRECTORY firmware_core/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY hal/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS firmware_core hal EXPORT retroTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(RETRO_PC_LIBS "")
if(TARGET hal_linux)  # Linux deployment backend (hal/src)
  install(TARGETS hal_linux EXPORT retroTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  set(RETRO_PC_LIBS "-lhal_linux")
endif()
set(RETRO_PC_SIM_LIBS "")
if(TARGET sim_hal)
  install(DIRECTORY sim_hal/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS sim_hal EXPORT retroTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  set(RETRO_CONFIG_HAS_SIM_HAL ON)
  set(RETRO_PC_SIM_LIBS "-lsim_hal")
else()
  set(RETRO_CONFIG_HAS_SIM_HAL OFF)
endif()
if(TARGET sim_drives)  # simulated CiA 402 drives (sim_hal/drives), on the plant when sim_hal is built
  install(DIRECTORY sim_hal/drives/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS sim_drives EXPORT retroTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  set(RETRO_PC_SIM_LIBS "-lsim_drives ${RETRO_PC_SIM_LIBS}")
endif()
if(TARGET retro)
  install(TARGETS retro RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

install(EXPORT retroTargets NAMESPACE retro:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/retro)
configure_package_config_file(cmake/retroConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/retroConfig.cmake"
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/retro)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/retroConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/retroConfig.cmake" "${CMAKE_CURRENT_BINARY_DIR}/retroConfigVersion.cmake"
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/retro)

# pkg-config: retro (firmware_core, hal, hal_linux) and retro-sim (sim_hal, sim_drives and what they link).
# prefix relative to the .pc file, so the installed tree can move
file(RELATIVE_PATH RETRO_PC_UP "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
string(REPLACE ";" " " RETRO_PC_CFLAGS "-std=c++20 ${RETRO_CONSUMER_COMPILE_OPTIONS}")
configure_file(cmake/retro.pc.in "${CMAKE_CURRENT_BINARY_DIR}/retro.pc" @ONLY)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/retro.pc" DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
if(TARGET sim_hal)
  configure_file(cmake/retro-sim.pc.in "${CMAKE_CURRENT_BINARY_DIR}/retro-sim.pc" @ONLY)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/retro-sim.pc" DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endif()
