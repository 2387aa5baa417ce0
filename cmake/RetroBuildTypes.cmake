# The Sanitize build type: AddressSanitizer + UndefinedBehaviorSanitizer, any finding is fatal.
# -O1 keeps the sanitizer suite fast enough for CI while leaving stack traces readable.
# -g1 (line tables, no variable info) is all the sanitizers' symbolised stack traces need, and it
# compiles markedly faster than -g.
# -Wno-maybe-uninitialized: GCC documents that the sanitizers' instrumentation makes this
# flow-sensitive warning report false positives; at -O1 + ASan GCC 12 flags Eigen's own
# product evaluators (AssignEvaluator.h:951, srcEvaluator). The Release build keeps the warning,
# and the sanitizers themselves catch real uninitialised-pointer use at run time.
set(_retro_sanitize_flags "-O1 -g1 -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer")
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  string(APPEND _retro_sanitize_flags " -Wno-maybe-uninitialized")
endif()
set(CMAKE_CXX_FLAGS_SANITIZE "${_retro_sanitize_flags}" CACHE STRING "Flags for the Sanitize build type" FORCE)
set(CMAKE_EXE_LINKER_FLAGS_SANITIZE "-fsanitize=address,undefined" CACHE STRING "" FORCE)
set(CMAKE_SHARED_LINKER_FLAGS_SANITIZE "-fsanitize=address,undefined" CACHE STRING "" FORCE)
mark_as_advanced(CMAKE_CXX_FLAGS_SANITIZE CMAKE_EXE_LINKER_FLAGS_SANITIZE CMAKE_SHARED_LINKER_FLAGS_SANITIZE)
# Release: -O2 and assertions off; Eigen's own run-time checks off too.
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG" CACHE STRING "Flags for the Release build type" FORCE)
