# cmake --install: headers, libraries and retroConfig.cmake so that an outside project can
#   find_package(retro CONFIG REQUIRED)  and link  retro::firmware_core  (and retro::hal, retro::sim_hal).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

install(DIRECTORY firmware_core/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY hal/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS firmware_core hal EXPORT retroTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
if(TARGET hal_linux)  # Linux deployment backend (hal/src)
  install(TARGETS hal_linux EXPORT retroTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
endif()
if(TARGET sim_hal)
  install(DIRECTORY sim_hal/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS sim_hal EXPORT retroTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  set(RETRO_CONFIG_HAS_SIM_HAL ON)
else()
  set(RETRO_CONFIG_HAS_SIM_HAL OFF)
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
