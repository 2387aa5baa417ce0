# firmware_core: the deterministic, allocation-free controller core. Header-only; depends on Eigen alone.
add_library(firmware_core INTERFACE)
add_library(retro::firmware_core ALIAS firmware_core)
target_include_directories(firmware_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(firmware_core INTERFACE Eigen3::Eigen)
target_compile_features(firmware_core INTERFACE cxx_std_20)

# Header check: every header compiles alone, with -fno-exceptions -fno-rtti and the strict warnings.
# It proves each header includes what it uses and never needs exceptions or RTTI.
if(RETRO_HEADER_CHECK)
  file(GLOB_RECURSE RETRO_CORE_HEADERS CONFIGURE_DEPENDS
       RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}/include" "${CMAKE_CURRENT_SOURCE_DIR}/include/*.hpp")
  set(check_sources "")
  foreach(header IN LISTS RETRO_CORE_HEADERS)
    string(MAKE_C_IDENTIFIER "${header}" id)
    set(src "${CMAKE_CURRENT_BINARY_DIR}/header_check/${id}.cpp")
    file(CONFIGURE OUTPUT "${src}" CONTENT "#include <${header}>\n#include <${header}>  // include guard check\n")
    list(APPEND check_sources "${src}")
  endforeach()
  add_library(firmware_core_header_check OBJECT ${check_sources})
  target_link_libraries(firmware_core_header_check PRIVATE firmware_core)
  target_compile_options(firmware_core_header_check PRIVATE -fno-exceptions -fno-rtti -O0)
  retro_target_warnings_strict(firmware_core_header_check)
endif()
