# The 3D replay page in a real browser: headless Chromium loads the page of `retro sim --view` / `retro
# view` with no JavaScript errors, and screenshots at two replay times show the ball and the arm (TCP)
# at the pixels where the trace's positions project through the page's camera. Needs Debian's chromium,
# libjs-three, python3-numpy, python3-pil and python3-pytest (packages-test.txt). Release trees only.
if(CMAKE_BUILD_TYPE STREQUAL "Sanitize" OR NOT TARGET retro)
  return()
endif()
include(RetroTestPackages)
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_program(RETRO_CHROMIUM NAMES chromium chromium-browser)
set(retro_viewer_missing "")
if(NOT RETRO_CHROMIUM)
  list(APPEND retro_viewer_missing chromium)
endif()
if(NOT RETRO_THREE_JS_DIR)
  list(APPEND retro_viewer_missing libjs-three)
endif()
execute_process(COMMAND "${Python_EXECUTABLE}" -c "import pytest, numpy, PIL" RESULT_VARIABLE retro_viewer_py
                OUTPUT_QUIET ERROR_QUIET)
if(retro_viewer_py)
  list(APPEND retro_viewer_missing python3-pytest python3-numpy python3-pil)
endif()
if(retro_viewer_missing)
  list(JOIN retro_viewer_missing " " retro_viewer_missing)
  retro_missing_test_package("${retro_viewer_missing}" "viewer_browser (the 3D replay in headless Chromium)")
  return()
endif()
add_test(NAME viewer_browser
         COMMAND "${Python_EXECUTABLE}" -m pytest -q -p no:cacheprovider "${CMAKE_CURRENT_SOURCE_DIR}/test_viewer_browser.py"
         WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
set_tests_properties(viewer_browser PROPERTIES LABELS "browser;tools" TIMEOUT 300
  ENVIRONMENT "RETRO_CLI=$<TARGET_FILE:retro>;RETRO_CHROMIUM=${RETRO_CHROMIUM};RETRO_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
