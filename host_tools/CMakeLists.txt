# host_tools: the `retro` command. One subcommand per file in src/commands/ (registered with
# RETRO_TOOL_COMMAND); shared helpers in src/common/. Heap, exceptions and I/O are fine here.
find_package(CLI11 CONFIG QUIET)
if(NOT CLI11_FOUND)
  # Debian's libcli11-dev ships the header only at /usr/include/CLI/CLI.hpp.
  find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
  add_library(CLI11::CLI11 INTERFACE IMPORTED)
  target_include_directories(CLI11::CLI11 INTERFACE "${CLI11_INCLUDE_DIR}")
endif()
find_package(nlohmann_json 3.10 REQUIRED)
find_package(yaml-cpp REQUIRED)

# The shared part (src/common: the catch run, traces, sweeps, timing harness, plots) is a library, so that
# tests (the catch over CAN, the config fuzz replay) link the one compiled copy instead of compiling the
# controller's heaviest translation unit again.
file(GLOB RETRO_TOOL_COMMON_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/common/*.cpp")
add_library(retro_tools_common STATIC ${RETRO_TOOL_COMMON_SOURCES})
add_library(retro::tools_common ALIAS retro_tools_common)
target_include_directories(retro_tools_common PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(retro_tools_common PUBLIC retro::firmware_core retro::hal nlohmann_json::nlohmann_json yaml-cpp)
# Optional areas link in when they exist (each area's helper adds its target here).
foreach(opt sim_hal hal_linux sim_drives)  # sim_drives: `retro sim --over-can`
  if(TARGET ${opt})
    target_link_libraries(retro_tools_common PUBLIC ${opt})
  endif()
endforeach()
retro_target_warnings(retro_tools_common)

# `retro view`: the replay page's own script, style and body (host_tools/viewer/) become string constants
# of view_page.cpp; three.js itself is read when the page is written, from Debian's libjs-three (a run-time
# dependency of `retro view` only: without it the command says which package to install).
set(RETRO_VIEWER_HEADER "// Generated from host_tools/viewer/ by host_tools/CMakeLists.txt.\n#pragma once\n")
foreach(part IN ITEMS "kViewerScript;replay.js" "kViewerStyle;page.css" "kViewerBody;page.html")
  list(GET part 0 name)
  list(GET part 1 file)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/viewer/${file}")
  file(READ "${CMAKE_CURRENT_SOURCE_DIR}/viewer/${file}" text)
  string(APPEND RETRO_VIEWER_HEADER "inline constexpr const char* ${name} = R\"retro_viewer(${text})retro_viewer\";\n")
endforeach()
file(CONFIGURE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/generated/viewer_script.hpp" CONTENT "${RETRO_VIEWER_HEADER}" @ONLY)
target_include_directories(retro_tools_common PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/generated")
find_path(RETRO_THREE_JS_DIR three.min.js PATHS /usr/share/javascript/three NO_DEFAULT_PATH
          DOC "Directory of three.min.js and examples/js/controls/OrbitControls.js (Debian: libjs-three)")
if(NOT RETRO_THREE_JS_DIR)
  message(STATUS "retro view: three.js not found (Debian package libjs-three: apt-get install libjs-three); "
                 "the command will say so when run")
  set(retro_three_dir /usr/share/javascript/three)
else()
  set(retro_three_dir "${RETRO_THREE_JS_DIR}")
endif()
set_property(SOURCE "${CMAKE_CURRENT_SOURCE_DIR}/src/common/view_page.cpp" APPEND PROPERTY COMPILE_DEFINITIONS
             RETRO_THREE_JS_DIR="${retro_three_dir}")

file(GLOB RETRO_TOOL_SOURCES CONFIGURE_DEPENDS
     "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp"
     "${CMAKE_CURRENT_SOURCE_DIR}/src/commands/*.cpp")
add_executable(retro ${RETRO_TOOL_SOURCES})
target_link_libraries(retro PRIVATE retro_tools_common CLI11::CLI11)
# `retro tune` searches with NLopt (Debian: libnlopt-dev); without it the command says so and exits 2.
find_package(NLopt CONFIG QUIET)
if(TARGET NLopt::nlopt)
  target_link_libraries(retro PRIVATE NLopt::nlopt)
  target_compile_definitions(retro PRIVATE RETRO_HAVE_NLOPT=1)
else()
  target_compile_definitions(retro PRIVATE RETRO_HAVE_NLOPT=0)
endif()
target_compile_definitions(retro PRIVATE RETRO_VERSION_STRING="${PROJECT_VERSION}")
retro_target_warnings(retro)
