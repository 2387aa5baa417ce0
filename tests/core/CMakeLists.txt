retro_add_test(test_support_selftest SOURCES test_allocation_counter.cpp test_bit_hash.cpp LABELS core)
retro_add_test(test_core_basics SOURCES test_core_basics.cpp LABELS core)
