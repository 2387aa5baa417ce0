# The Python module `retro` (docs/howto-python.md): a pybind11 extension (_retro) over the host-tools
# library plus a small pure-Python package (retro/__init__.py: numpy arrays, pandas when importable).
# Needs Debian's pybind11-dev and python3-dev; without them the tree configures without the module and
# says so in one line. The interpreter is Debian's /usr/bin/python3 unless Python_EXECUTABLE is given
# (a pyenv or venv python on PATH usually lacks numpy and the Debian packages).
if(CMAKE_BUILD_TYPE STREQUAL "Sanitize")
  # an ASan-instrumented extension cannot be loaded into an uninstrumented interpreter
  message(STATUS "retro: the Python module is not built in a Sanitize tree")
  return()
endif()
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for and tested with")
endif()
find_package(Python 3.9 COMPONENTS Interpreter Development.Module QUIET)
if(Python_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  if(RETRO_BUILD_TESTS)  # the test command requires it (RETRO_REQUIRE_TEST_PACKAGES)
    include(RetroTestPackages)
    retro_missing_test_package("pybind11-dev python3-dev" "the Python module retro (python/)")
  else()
    message(STATUS "retro: the Python module left out: needs the Debian packages pybind11-dev python3-dev "
                   "(sudo apt-get install pybind11-dev python3-dev)")
  endif()
  return()
endif()

# The extension is a shared object, so the static libraries it links are compiled position independent.
foreach(lib retro_tools_common hal hal_linux sim_hal sim_drives)
  if(TARGET ${lib})
    set_target_properties(${lib} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  endif()
endforeach()

set(RETRO_PYTHON_BUILD_DIR "${CMAKE_CURRENT_BINARY_DIR}/retro")  # PYTHONPATH=<build>/python imports it
# NO_EXTRAS: no LTO and no hidden visibility, so the template code the module shares with the library
# (Eigen, the model) is compiled exactly as there and a run gives the same bits as the `retro` command.
pybind11_add_module(_retro MODULE NO_EXTRAS src/retro_module.cpp)
target_link_libraries(_retro PRIVATE retro_tools_common)
set_target_properties(_retro PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${RETRO_PYTHON_BUILD_DIR}")
retro_target_warnings(_retro)
add_custom_command(TARGET _retro POST_BUILD
                   COMMAND "${CMAKE_COMMAND}" -E copy_if_different "${CMAKE_CURRENT_SOURCE_DIR}/retro/__init__.py"
                           "${RETRO_PYTHON_BUILD_DIR}/__init__.py")

# cmake --install: <prefix>/lib/python3.X/dist-packages/retro (on Debian's sys.path for /usr/local;
# for another prefix put that directory's parent on PYTHONPATH).
set(RETRO_PYTHON_INSTALL_DIR "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where cmake --install puts the retro package, relative to the prefix")
install(TARGETS _retro LIBRARY DESTINATION "${RETRO_PYTHON_INSTALL_DIR}/retro")
install(FILES retro/__init__.py DESTINATION "${RETRO_PYTHON_INSTALL_DIR}/retro")

# The tests (python/tests, pytest) are registered in tests/python/CMakeLists.txt.
