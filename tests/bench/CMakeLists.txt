# Benchmarks: one folder per area (tests/bench/<area>/CMakeLists.txt using retro_add_benchmark()).
file(GLOB children LIST_DIRECTORIES true CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*")
list(SORT children)
foreach(child IN LISTS children)
  if(IS_DIRECTORY "${child}" AND EXISTS "${child}/CMakeLists.txt")
    add_subdirectory("${child}")
  endif()
endforeach()
