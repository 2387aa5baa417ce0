# The Python module's tests (python/tests, pytest with Debian's interpreter): every function against the
# `retro` command of the same build (RETRO_CLI) and against numpy (docs/howto-python.md).
if(NOT TARGET _retro)
  return()  # python/CMakeLists.txt said why the module is left out
endif()
execute_process(COMMAND "${Python_EXECUTABLE}" -c "import pytest, numpy" RESULT_VARIABLE retro_pytest_missing
                OUTPUT_QUIET ERROR_QUIET)
if(retro_pytest_missing)
  retro_missing_test_package("python3-pytest python3-numpy" "python_module (the Python module's tests)")
  return()
endif()
add_test(NAME python_module
         COMMAND "${Python_EXECUTABLE}" -m pytest -q -p no:cacheprovider "${PROJECT_SOURCE_DIR}/python/tests"
         WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
set_tests_properties(python_module PROPERTIES LABELS "python;tools" TIMEOUT 300
  ENVIRONMENT "PYTHONPATH=$<TARGET_FILE_DIR:_retro>/..;RETRO_CLI=$<TARGET_FILE:retro>;RETRO_BUILD_DIR=${PROJECT_BINARY_DIR};MPLBACKEND=Agg")
