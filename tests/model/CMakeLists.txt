# Arm model tests: against Orocos KDL (independent reference, test-only dependency) and properties
# (ABA inverts RNEA, SPD mass matrix, derivatives vs finite differences, energy conservation,
# allocation-free, bit-identical), plus the `retro model` command end to end.
find_package(orocos_kdl CONFIG QUIET)
if(NOT orocos_kdl_FOUND)
  retro_missing_test_package(liborocos-kdl-dev "test_model (the arm model against KDL)")
  return()
endif()
find_package(nlohmann_json 3.10 REQUIRED)

retro_add_test(test_model
  SOURCES test_model_kdl.cpp test_model_properties.cpp model_strict_instantiation.cpp
  LIBS ${orocos_kdl_LIBRARIES} nlohmann_json::nlohmann_json
  LABELS model)
target_include_directories(test_model SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
if(TARGET retro)
  add_dependencies(test_model retro)
  target_compile_definitions(test_model PRIVATE RETRO_TOOL_PATH="$<TARGET_FILE:retro>")
endif()
# The firmware flags on the one TU that instantiates the whole model (see model_strict_instantiation.cpp).
set_source_files_properties(model_strict_instantiation.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-exceptions;-fno-rtti;-Wshadow;-Wconversion;-Wsign-conversion")
