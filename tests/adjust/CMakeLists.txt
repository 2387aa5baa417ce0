retro_add_test(test_adjust SOURCES test_adjust.cpp strict_instantiation.cpp LABELS adjust)
# The adjustment headers are templates: the header check cannot see their bodies, so one translation
# unit instantiates all of them with the strict firmware warnings.
set_source_files_properties(strict_instantiation.cpp PROPERTIES COMPILE_OPTIONS "-Wshadow;-Wconversion;-Wsign-conversion")
