# Test support: heap-allocation counter (interposes malloc/free and global operator new/delete) and a
# bit-exact hash for determinism checks. Linked into every test executable by retro_add_test().
add_library(test_support STATIC allocation_counter.cpp bit_hash.cpp)
add_library(retro::test_support ALIAS test_support)
target_include_directories(test_support PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(test_support PUBLIC Eigen3::Eigen)
retro_target_warnings(test_support)
